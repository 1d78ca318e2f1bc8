"""The self-contained HTML report: sections, embedded images, no external asset, thumbnails, CLI."""

from __future__ import annotations

import base64
import re

import numpy as np

from nighttrack.cli import main
from nighttrack.reports import report
from nighttrack.reports.html import (
    auto_comparisons,
    first_valid_frame,
    recompute_thumbnails,
    render_html,
    split_run_name,
    stage_pairs,
)
from nighttrack.stage_tiles import LABEL_HEIGHT

from .html_fixture import SEQUENCES, build


def test_run_name_pairs():
    assert split_run_name("siamrpnpp-alex+dce+cgd_bgr") == ("siamrpnpp-alex", ["dce", "cgd"], "_bgr")
    assert split_run_name("t_bf16") == ("t", [], "_bf16")
    names = ["t", "t+dce", "t+dce+cgd", "t+cgd", "u+dce", "t_bgr", "t+dce_bgr"]
    assert stage_pairs(names) == {"t": ["t+dce", "t+cgd"], "t+dce": ["t+dce+cgd"], "t+cgd": ["t+dce+cgd"],
                                  "t_bgr": ["t+dce_bgr"]}  # fmt: skip


def test_first_valid_frame():
    gt = np.array([[np.nan] * 4, [1, 2, 0, 3], [1, 2, 3, 4.0]])
    assert first_valid_frame(gt) == 2 and first_valid_frame(gt[:2]) is None


def test_html_has_every_section_and_no_external_asset(tmp_path):
    bench, results = build(tmp_path)
    rep = report(results, bench, attributes=True)
    thumbs = recompute_thumbnails(results, bench, rep.evals)
    assert list(thumbs) == list(SEQUENCES)
    strip = thumbs["a"][0]
    assert strip.title == "t+gamma"
    assert strip.image.shape == (LABEL_HEIGHT + 96, 2 * 96 + 2, 3)  # raw | gamma, equal tiles
    raw, gamma = strip.image[LABEL_HEIGHT:, :96], strip.image[LABEL_HEIGHT:, 98:]
    assert gamma.mean() > raw.mean() + 10  # the gamma stage brightens the dark crop

    page = render_html(rep, bench, auto_comparisons(rep), thumbs)
    assert page.startswith("<!DOCTYPE html>") and page.rstrip().endswith("</html>")
    for needle in ('id="overall"', 'id="sequences"', "Per attribute", "With and without a stage",
                   "Search crops", 'class="sortable"', "(+", "%)"):  # fmt: skip
        assert needle in page, needle
    # overall + 2 shown attributes (IV, FM; not the empty ones) x 3 plots, and one comparison x 3
    pngs = re.findall(r'src="data:image/png;base64,([A-Za-z0-9+/=]+)"', page)
    assert len(pngs) == 3 * len(rep.shown_attributes()) + 3 + 3
    assert all(base64.b64decode(p)[:8] == b"\x89PNG\r\n\x1a\n" for p in pngs)
    assert len(re.findall(r'src="data:image/jpeg;base64,', page)) == len(SEQUENCES)
    assert not re.search(r"""(src|href)=["'](https?:|//)""", page) and "<link" not in page
    assert "0.5" not in re.findall(r"<td[^>]*>([^<]*)</td>", page)  # 3 decimals in every cell
    assert all(re.fullmatch(r"-|\d+\.\d{3}|\d+(\.\d)?|[\w+ ]*", c)
               for c in re.findall(r"<td[^>]*>([^<]*)</td>", page))  # fmt: skip


def test_report_command_writes_html_by_default_and_on_request(tmp_path, capsys):
    bench, results = build(tmp_path)
    out = tmp_path / "rep"
    assert main(["report", "--results", str(results), "--benchmark", str(bench.root), "--out", str(out)]) == 0
    assert f"html report: {out / 'report.html'}" in capsys.readouterr().out
    page = (out / "report.html").read_text()
    assert "data:image/png" in page and "data:image/jpeg" in page
    out2 = tmp_path / "rep2"
    args = ["report", "--results", str(results), "--benchmark", str(bench.root), "--out", str(out2)]
    assert main([*args, "--no-plots"]) == 0 and not (out2 / "report.html").exists()
    assert main([*args, "--no-plots", "--html", "--no-thumbnails", "--base", "t", "--stage", "t+gamma"]) == 0
    page = (out2 / "report.html").read_text()
    assert "data:image" not in page and "With and without a stage" in page
    assert re.search(r"\([+-]\d+\.\d{2}% \[[+-]\d+\.\d, [+-]\d+\.\d\]\)", page)  # the gain's 95 % interval

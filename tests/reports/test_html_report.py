"""The self-contained HTML report: sections, embedded images, no external asset, thumbnails, CLI."""

from __future__ import annotations

import base64
import re

import numpy as np
import pytest

from nighttrack.cli import main
from nighttrack.reports import report
from nighttrack.reports.html import (
    THUMB_SIDE,
    auto_comparisons,
    brighten_for_display,
    display_tiles,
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
    (strip,) = thumbs["a"]  # one strip per sequence: raw, then each run's stages
    side = THUMB_SIDE
    assert strip.title == "raw and after each run's stages"
    assert strip.image.shape == (LABEL_HEIGHT + side, 2 * side + 2, 3)  # raw | +gamma, equal tiles
    raw, gamma = strip.image[LABEL_HEIGHT:, :side], strip.image[LABEL_HEIGHT:, side + 2 :]
    assert gamma.mean() > raw.mean() + 10  # the gamma stage brightens the dark crop

    page = render_html(rep, bench, auto_comparisons(rep), thumbs)
    assert page.startswith("<!DOCTYPE html>") and page.rstrip().endswith("</html>")
    for needle in ('id="overall"', 'id="sequences"', "Per attribute", "With and without a stage",
                   "Search crops", 'class="sortable"', "(+", "%)"):  # fmt: skip
        assert needle in page, needle
    # attribute codes spelled out once, from datasets.json: headings, the table's hover titles and key
    assert "<h3>Illumination variation (IV)</h3>" in page and '<abbr title="Fast motion">FM</abbr>' in page
    assert "<b>VC</b> Viewpoint change" in page
    # the per-sequence table: each run's name once over its columns, in a box that scrolls, unfolded
    assert '<th colspan="3" class="group">t+\u200bgamma</th>' in page and '<div class="wide"><table' in page
    assert "<details open><summary>3 sequences x 3 runs" in page
    # overall + 2 shown attributes (IV, FM; not the empty ones) x 3 plots, and one comparison x 3
    pngs = re.findall(r'src="data:image/png;base64,([A-Za-z0-9+/=]+)"', page)
    assert len(pngs) == 3 * len(rep.shown_attributes()) + 3 + 3
    assert all(base64.b64decode(p)[:8] == b"\x89PNG\r\n\x1a\n" for p in pngs)
    assert len(re.findall(r'src="data:image/jpeg;base64,', page)) == len(SEQUENCES)
    assert not re.search(r"""(src|href)=["'](https?:|//)""", page) and "<link" not in page
    assert "0.5" not in re.findall(r"<td[^>]*>([^<]*)</td>", page)  # 3 decimals in every cell
    assert all(re.fullmatch(r"-|\d+\.\d{3}|\d+(\.\d)?|[\w+ ]*", c)
               for c in re.findall(r"<td[^>]*>([^<]*)</td>", page))  # fmt: skip


def test_dark_tiles_are_brightened_for_display_and_labelled():
    dark = np.full((255, 255, 3), 10, np.uint8)
    dark[100:150, 100:150] = 30
    shown, gain = brighten_for_display(dark)
    assert gain == pytest.approx(220 / 30) and shown[120, 120, 0] == 220 and dark[120, 120, 0] == 30
    bright = np.full((8, 8, 3), 200, np.uint8)
    assert brighten_for_display(bright)[1] == 1.0 and brighten_for_display(bright)[0] is bright
    black = np.zeros((8, 8, 3), np.uint8)
    assert brighten_for_display(black)[1] == 12.0  # capped
    tiles = display_tiles(dark, (90.0, 90.0, 40.0, 40.0), {})
    assert [label for label, _ in tiles] == ["raw", "raw x7.3"]
    raw = tiles[0][1]  # the target outlined in green where the tracker sees it, the crop itself untouched
    assert (raw[..., 1] == 200).any() and (dark[..., 1] != 200).all()


def test_plot_legends_sit_under_the_axes_in_legible_type(tmp_path):
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    from nighttrack.reports.plots import LEGEND_PT, curves_figure, scatter_figure

    bench, results = build(tmp_path)
    rep = report(results, bench)
    for fig in (curves_figure(rep.evals, "success", "x"), scatter_figure(rep.evals, "x")):
        FigureCanvasAgg(fig).draw()
        ax = fig.axes[0]
        legend = ax.get_legend()
        renderer = fig.canvas.get_renderer()
        assert legend.get_window_extent(renderer).y1 < ax.get_window_extent(renderer).y0  # below, no overlap
        assert all(t.get_fontsize() >= LEGEND_PT for t in legend.get_texts())
        assert len(legend.get_texts()) == len(rep.evals)


def test_report_command_writes_html_by_default_and_on_request(tmp_path, capsys):
    bench, results = build(tmp_path)
    out = tmp_path / "rep"
    assert main(["report", "--results", str(results), "--benchmark", str(bench.root), "--out", str(out)]) == 0
    assert f"; open {out / 'report.html'}" in capsys.readouterr().out
    page = (out / "report.html").read_text()
    assert "data:image/png" in page and "data:image/jpeg" in page
    # the comparisons found from the run names carry their intervals too (--bootstrap, default 10,000)
    assert re.search(r"\([+-]\d+\.\d{2}% \[[+-]\d+\.\d, [+-]\d+\.\d\]\)", page)
    out2 = tmp_path / "rep2"
    args = ["report", "--results", str(results), "--benchmark", str(bench.root), "--out", str(out2)]
    assert main([*args, "--no-plots"]) == 0 and not (out2 / "report.html").exists()
    assert main([*args, "--no-plots", "--html", "--no-thumbnails", "--base", "t", "--stage", "t+gamma"]) == 0
    page = (out2 / "report.html").read_text()
    assert "data:image" not in page and "With and without a stage" in page
    assert re.search(r"\([+-]\d+\.\d{2}% \[[+-]\d+\.\d, [+-]\d+\.\d\]\)", page)  # the gain's 95 % interval

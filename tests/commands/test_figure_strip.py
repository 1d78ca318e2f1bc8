"""``nighttrack figure strip``: the trackers over a tiny frame folder, one strip per chain and the boxes,
nothing written into the source; bad options are one line."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from nighttrack.cli import main
from nighttrack.commands.figure_strip import COLUMNS, chain_parts, display_lut, strip_picks
from nighttrack.errors import InputContractError, UnknownNameError
from tests.core.runner_fixtures import W, render, square_box

pytest.importorskip("nighttrack.trackers")
N = 9
SPEED = 2.0


def _folder(path, n=N):
    path.mkdir()
    for i in range(n):
        cv2.imwrite(str(path / f"{i:04d}.png"), render(i, SPEED))
    return path


def _init() -> str:
    return ",".join(f"{v:g}" for v in square_box(0, SPEED))


def test_strip_writes_one_strip_per_chain_and_each_runs_boxes(tmp_path, capsys):
    src = _folder(tmp_path / "frames")
    before = sorted(p.name for p in src.iterdir())
    out = tmp_path / "strips"
    argv = ["figure", "strip", str(src), "--init", _init(), "--out", str(out), "--trackers", "csrt,kcf",
            "--chains", "raw", "gamma", "--every", "3", "--width", "96"]  # fmt: skip
    assert main(argv) == 0
    text = capsys.readouterr().out
    assert (
        "csrt raw: 9 frames" in text and "ms per frame" in text and f"wrote {out / 'strip_gamma.jpg'}" in text
    )
    assert sorted(p.name for p in out.iterdir()) == sorted(
        [f"boxes_{t}_{c}.txt" for t in ("csrt", "kcf") for c in ("raw", "gamma")]
        + ["strip_raw.jpg", "strip_gamma.jpg"]
    )
    assert sorted(p.name for p in src.iterdir()) == before  # nothing written into the source
    boxes = np.loadtxt(out / "boxes_csrt_raw.txt", delimiter=",")
    assert boxes.shape == (N, 4)
    np.testing.assert_allclose(boxes[0], square_box(0, SPEED))
    # the square moved 16 px right; CSRT follows it (a box left at the start would be 16 px off)
    assert abs(boxes[-1, 0] - square_box(N - 1, SPEED)[0]) < 6
    strip = cv2.imread(str(out / "strip_raw.jpg"))
    tile_h = round(render(0, SPEED).shape[0] * 96 / W)
    assert strip.shape[1] == COLUMNS * 96 and strip.shape[0] == 34 + tile_h  # 0, 3, 6, 8: one row
    assert (strip[34:, :96].mean()) > render(0, SPEED).mean()  # brightened for display


def test_strip_picks_every_nth_and_the_last():
    assert strip_picks(9, 3) == [0, 3, 6, 8] and strip_picks(7, 3) == [0, 3, 6] and strip_picks(1, 5) == [0]
    lut = display_lut(0.45)
    assert lut[0] == 0 and lut[255] == 255 and lut[40] > 40


def test_chain_parts_reads_enhancer_and_denoiser():
    assert chain_parts("raw") == ("none", "none")
    assert chain_parts("dce") == ("dce", "none")
    assert chain_parts("cgd") == ("none", "cgd")
    assert chain_parts("dce+cgd") == ("dce", "cgd")
    with pytest.raises(UnknownNameError, match="did you mean 'dce'"):
        chain_parts("dcee")
    with pytest.raises(InputContractError, match="ENHANCER\\+DENOISER"):
        chain_parts("dce+gamma+cgd")


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--trackers", "csrtt"], "unknown tracker (--trackers) 'csrtt'"),
        (["--chains", "raw", "nosuch"], "unknown enhancer or denoiser (--chains) 'nosuch'"),
        (["--every", "0"], "--every: expected an integer >= 1"),
        (["--init", "0,0,0,5"], "--init: width and height must be > 0"),
    ],
)
def test_strip_misuse_is_one_line(tmp_path, capsys, extra, message):
    src = _folder(tmp_path / "frames", 3)
    argv = ["figure", "strip", str(src), "--init", _init(), "--out", str(tmp_path / "o"), "--trackers", "kcf"]
    assert main([*argv, *extra]) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1
    assert not (tmp_path / "o").exists()


def test_strip_never_writes_into_its_source(tmp_path, capsys):
    src = _folder(tmp_path / "frames", 3)
    argv = ["figure", "strip", str(src), "--init", _init(), "--out", str(src / "strips"), "--trackers", "kcf"]
    assert main(argv) == 2
    assert "inputs are never overwritten" in capsys.readouterr().err
    assert not (src / "strips").exists()

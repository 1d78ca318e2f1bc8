"""``nighttrack track`` on a video file and an image folder: box file, annotated output, bad frames."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from nighttrack.cli import main
from nighttrack.commands.frame_sources import open_source, parse_init, source_kind
from nighttrack.errors import InputContractError, MissingDataError
from nighttrack.stage_tiles import GAP, LABEL_HEIGHT, MIN_TILE
from tests.core.runner_fixtures import render, square_box

pytest.importorskip("nighttrack.trackers")
N = 12


def _video(path, n=N):
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"mp4v"), 30, (64, 48))
    assert writer.isOpened()
    for i in range(n):
        writer.write(render(i, 1.0))
    writer.release()
    return path


def _folder(path, n=N):
    path.mkdir()
    for i in range(n):
        cv2.imwrite(str(path / f"{i:04d}.png"), render(i, 1.0))
    return path


def _frames(video):
    cap = cv2.VideoCapture(str(video))
    out = []
    while True:
        ok, frame = cap.read()
        if not ok:
            return out
        out.append(frame)


def _boxes(path):
    return np.array([[float(v) for v in line.split(",")] for line in path.read_text().splitlines()])


def test_track_video_identity_writes_boxes_and_annotated_video(tmp_path, capsys):
    video = _video(tmp_path / "in.mp4")
    out, boxes = tmp_path / "out.mp4", tmp_path / "b.txt"
    rc = main(
        [
            "track",
            str(video),
            "--init",
            "4,6,10,10",
            "--tracker",
            "identity",
            "--out",
            str(out),
            "--boxes",
            str(boxes),
        ]
    )
    assert rc == 0, capsys.readouterr().err
    assert f"tracked {N} frames" in capsys.readouterr().out
    rows = _boxes(boxes)
    assert rows.shape == (N, 4) and (rows == [4, 6, 10, 10]).all()
    frames = _frames(out)
    assert len(frames) == N and frames[0].shape == (48, 64, 3)
    assert frames[0][6, 4:14, 1].mean() > 150  # the green box edge is drawn
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no temporary file left


def test_track_folder_with_unreadable_frame_and_stage_strip(tmp_path, capsys):
    folder = _folder(tmp_path / "frames")
    (folder / "0005.png").write_bytes(b"not an image")
    init = tmp_path / "init.txt"
    init.write_text("4,6,10,10\n5,7,10,10\n")
    out, boxes = tmp_path / "annotated", tmp_path / "b.txt"
    rc = main([
        "track", str(folder), "--init", str(init), "--tracker", "siamrpnpp", "--variant", "alex-narrow",
         "--enhancer", "gamma", "--show-stages", "--out", str(out),
        "--boxes", str(boxes),
    ])  # fmt: skip
    captured = capsys.readouterr()
    assert rc == 0, captured.err
    assert "1 unreadable" in captured.out
    rows = _boxes(boxes)
    assert rows.shape == (N, 4)
    assert np.isnan(rows[5]).all() and np.isfinite(np.delete(rows, 5, axis=0)).all()
    jpgs = sorted(out.glob("*.jpg"))
    assert len(jpgs) == N - 1
    first = cv2.imread(str(jpgs[0]))
    # the frame at its size, one row of two MIN_TILE tiles (raw | gamma) under it; the canvas widens
    assert first.shape == (48 + LABEL_HEIGHT + MIN_TILE, 2 * MIN_TILE + GAP, 3)


def test_stage_strip_layout_on_a_1080p_frame():
    """Equal tiles of the tracker's actual crop, raw at the stages' scale, under an unscaled frame."""
    from nighttrack.commands.track import annotate, stage_strip
    from nighttrack.pipeline import RunSpec
    from nighttrack.stage_tiles import compose_strip, search_crop, stage_crops, strip_tile_side

    assert strip_tile_side(1920, 1080, 3) == 255  # the crop's own size: never upscaled
    assert strip_tile_side(640, 360, 3) == 180 - LABEL_HEIGHT  # no taller than half the frame
    assert strip_tile_side(300, 1000, 4) == (300 - 3 * GAP) // 4  # no wider than the frame
    frame = np.random.default_rng(0).integers(0, 40, (1080, 1920, 3), dtype=np.uint8)
    box = (900.0, 500.0, 60.0, 40.0)
    chain = RunSpec(tracker="identity", enhancer="gamma").build_chain()
    strip = stage_strip(frame, box, chain)
    assert strip.shape == (LABEL_HEIGHT + 255, 2 * 255 + GAP, 3)
    crops = stage_crops(search_crop(frame, box), chain)
    assert [label for label, _ in crops] == ["raw", "gamma"] and all(
        c.shape == (255, 255, 3) for _, c in crops
    )
    assert np.array_equal(strip[LABEL_HEIGHT:, :255], crops[0][1])  # the raw tile is the crop itself
    assert np.array_equal(strip, compose_strip(crops, 255))
    out = annotate(frame, box, 0.9, 30.0, strip)
    assert out.shape == (1080 + LABEL_HEIGHT + 255, 1920, 3) and strip.shape[0] < 1080 / 2
    assert np.array_equal(out[1080:, : strip.shape[1]], strip)


def test_track_max_frames_and_bad_input(tmp_path, capsys):
    video = _video(tmp_path / "in.mp4")
    boxes = tmp_path / "b.txt"
    assert (
        main(
            [
                "track",
                str(video),
                "--init",
                "4,6,10,10",
                "--tracker",
                "identity",
                "--max-frames",
                "5",
                "--boxes",
                str(boxes),
            ]
        )
        == 0
    )
    assert len(boxes.read_text().splitlines()) == 5
    capsys.readouterr()
    assert main(["track", str(tmp_path / "missing.mp4"), "--init", "1,2,3,4", "--tracker", "identity"]) == 2
    assert "no such video file" in capsys.readouterr().err
    assert main(["track", str(video), "--init", "1,2,3", "--tracker", "identity"]) == 2
    assert "--init: expected x,y,w,h" in capsys.readouterr().err
    assert (
        main(["track", str(video), "--init", "100,100,5,5", "--tracker", "identity", "--boxes", str(boxes)])
        == 2
    )
    assert "outside the 64x48 frame" in capsys.readouterr().err


def test_sources_and_init_parsing(tmp_path):
    assert source_kind("0") == "camera" and source_kind("rtsp://host/stream") == "stream"
    assert source_kind(str(_folder(tmp_path / "f", n=3))) == "folder"
    with pytest.raises(MissingDataError):
        source_kind(str(tmp_path / "nothing"))
    frames = list(open_source(tmp_path / "f"))
    assert [i for i, _, _ in frames] == [0, 1, 2] and frames[1][1].shape == (48, 64, 3)
    assert parse_init(" 1, 2.5, 3, 4 ") == (1.0, 2.5, 3.0, 4.0)
    assert parse_init("1 2 3 4") == (1.0, 2.0, 3.0, 4.0)
    with pytest.raises(InputContractError):
        parse_init("a,b,c,d")
    assert square_box(0, 1.0) == parse_init("4,6,10,10")


def test_unopenable_camera_and_stream_are_one_line_errors(capsys):
    assert main(["track", "7", "--init", "1,2,3,4", "--tracker", "identity"]) == 2
    assert "7: OpenCV cannot open this camera" in capsys.readouterr().err
    assert main(["track", "rtsp://127.0.0.1:9/none", "--init", "1,2,3,4", "--tracker", "identity"]) == 2
    assert "cannot open this stream" in capsys.readouterr().err


def test_stage_strip_handles_nchw_contiguous_stage_outputs():

    from nighttrack.chain import StageChain
    from nighttrack.commands.track import stage_strip
    from nighttrack.stage import Stage

    class Half(Stage):
        name = "half"

        def process(self, x):
            return (x * 0.5).contiguous()  # standard NCHW layout, as most networks return

    frame = render(3, 1.0)
    strip = stage_strip(frame, square_box(3, 1.0), StageChain([Half()]))
    side = MIN_TILE  # a 64 x 48 frame: the smallest tiles
    assert strip.shape == (LABEL_HEIGHT + side, 2 * side + GAP, 3) and strip.dtype == np.uint8
    raw = strip[LABEL_HEIGHT:, :side].astype(float)  # below the labels
    half = strip[LABEL_HEIGHT:, side + GAP :].astype(float)
    assert abs(half.mean() - raw.mean() / 2) < 3


def test_track_out_never_writes_into_its_input(tmp_path, capsys):
    folder = _folder(tmp_path / "frames", n=3)
    video = _video(tmp_path / "in.mp4", n=3)
    before = {p.name: p.read_bytes() for p in folder.iterdir()}
    for source, out in ((folder, folder), (folder, folder / "annotated"), (video, video)):
        argv = ["track", str(source), "--init", "4,6,10,10", "--tracker", "identity", "--out", str(out)]
        assert main([*argv, "--boxes", str(tmp_path / "b.txt")]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "--out" in err[0] and "inputs are never overwritten" in err[0]
    assert {p.name: p.read_bytes() for p in folder.iterdir()} == before and len(_frames(video)) == 3

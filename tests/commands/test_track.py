"""``nighttrack track`` on a video file and an image folder: box file, annotated output, bad frames."""

from __future__ import annotations

import os

import cv2
import numpy as np
import pytest

from nighttrack.cli import main
from nighttrack.commands.frame_sources import open_source, parse_init, source_kind
from nighttrack.errors import DataFormatError, InputContractError, MissingDataError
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


def test_stage_strip_fills_the_width_with_legible_labels_and_the_box_in_each_tile():
    """The tracker's actual crop, raw and after each stage, tiles filling the 1080p frame's width."""
    from nighttrack.commands.track import BOX_COLOUR, STRIP_HEIGHT_SHARE, annotate, stage_strip
    from nighttrack.pipeline import RunSpec
    from nighttrack.stage_tiles import label_height, stage_crops, tracker_region

    frame = np.random.default_rng(0).integers(0, 40, (1080, 1920, 3), dtype=np.uint8)
    box = (900.0, 500.0, 60.0, 40.0)
    spec = RunSpec(tracker="identity", enhancer="gamma", denoiser="bilateral")
    strip = stage_strip(frame, box, spec.build_chain())
    crop, (ox, oy, scale) = tracker_region(frame, box)
    assert crop.shape == (255, 255, 3)  # pysot's search crop: the frame maps into it by (p - o) * scale
    assert [label for label, _ in stage_crops(crop, spec.build_chain())] == ["raw", "gamma", "bilateral"]
    side = (1920 - 2 * GAP) // 3
    lh = label_height(side)
    assert lh >= 40 and strip.shape == (lh + side, 1920, 3)  # 3 tiles fill the width
    assert strip.shape[0] <= 1080 * STRIP_HEIGHT_SHARE
    # the box is drawn in every tile where the frame's box falls in the crop
    x = round((box[0] - ox) * scale * side / 255)
    y = round((box[1] - oy) * scale * side / 255)
    for i in range(3):
        left = i * (side + GAP) + x
        edge = strip[lh + y + 10 : lh + y + 20, left - 1 : left + 2]
        assert (edge == BOX_COLOUR).all(axis=-1).any(), f"no box edge in tile {i}"
    out = annotate(frame, box, 0.9, 30.0, strip, name="csrt+gamma")
    assert out.shape == (1080 + strip.shape[0], 1920, 3)
    assert np.array_equal(out[1080:], strip)


def test_stage_strip_of_a_frame_level_tracker_shows_its_window():
    from nighttrack.commands.track import stage_strip
    from nighttrack.pipeline import RunSpec
    from nighttrack.stage_tiles import tracker_region

    tracker = RunSpec(tracker="csrt", enhancer="gamma").build_tracker()
    frame = np.random.default_rng(1).integers(0, 40, (360, 640, 3), dtype=np.uint8)
    box = (300.0, 100.0, 20.0, 80.0)
    crop, (ox, oy, scale) = tracker_region(frame, box, tracker)
    x0, y0, x1, y1 = tracker.region(frame.shape, box)
    assert (ox, oy) == (x0, y0) and max(crop.shape[:2]) == tracker.options.stage_size
    assert crop.shape[0] > crop.shape[1]  # the tall target's window keeps its aspect
    strip = stage_strip(frame, box, tracker.preprocess, tracker)
    assert strip.shape[1] == 640 and strip.shape[0] <= 240


def test_enhanced_main_view_and_the_name_and_score_on_the_box():
    from nighttrack.commands.track import annotate, enhanced_view
    from nighttrack.pipeline import RunSpec

    frame = np.full((90, 160, 3), 20, np.uint8)
    chain = RunSpec(tracker="identity", enhancer="gamma").build_chain()
    view = enhanced_view(frame, chain, size=64)
    assert view.shape == frame.shape and view.mean() > frame.mean() + 20
    assert enhanced_view(frame, None) is frame
    plain = annotate(frame, (40, 40, 30, 30), 0.5, 10.0)
    named = annotate(frame, (40, 40, 30, 30), 0.5, 10.0, name="csrt+dce")
    # the label sits above the box: more drawn pixels there with the name than with the score alone
    assert (named[20:40, 40:160] != 20).sum() > (plain[20:40, 40:160] != 20).sum()


def test_low_score_warning_is_given_once():
    from nighttrack.commands.track import LowScoreWatch

    watch = LowScoreWatch(threshold=0.3, frames=3)
    said = [watch.update(i, s) for i, s in enumerate([0.1, 0.2, 0.9, 0.1, 0.1, 0.1, 0.1, 0.0, 0.1])]
    assert [i for i, m in enumerate(said) if m] == [5]
    assert "frames 3-5" in said[5] and "probably lost" in said[5]
    assert not any(LowScoreWatch(0.3, 0).update(i, 0.0) for i in range(50))


def test_track_warns_once_shows_progress_and_puts_boxes_beside_out(tmp_path, capsys, caplog):
    video = _video(tmp_path / "in.mp4")
    out = tmp_path / "run" / "annotated.mp4"
    argv = ["track", str(video), "--init", "4,6,10,10", "--tracker", "identity", "--out", str(out),
            "--low-score", "1.5", "--low-score-frames", "4"]  # fmt: skip
    with caplog.at_level("WARNING"):
        assert main(argv) == 0
    captured = capsys.readouterr()
    assert (tmp_path / "run" / "annotated_boxes.txt").is_file()
    assert f"{N}/{N}" in captured.err and "frame" in captured.err  # the progress bar, with the total
    warnings = [r.getMessage() for r in caplog.records if "probably lost" in r.getMessage()]
    assert len(warnings) == 1 and "identity" in warnings[0]
    assert main(argv + ["--no-progress", "--low-score-frames", "0"]) == 0
    assert f"{N}/{N}" not in capsys.readouterr().err


def test_track_boxes_never_go_into_the_source(tmp_path, capsys, monkeypatch):
    from nighttrack.commands.track import default_boxes_path

    folder = _folder(tmp_path / "frames")
    before = sorted(p.name for p in folder.iterdir())
    monkeypatch.chdir(tmp_path)
    argv = ["track", str(folder), "--init", "4,6,10,10", "--tracker", "identity", "--max-frames", "3"]
    assert main(argv) == 0
    assert (tmp_path / "results" / "track" / "frames_boxes.txt").is_file()
    assert main(argv + ["--out", str(tmp_path / "ann"), "--results", str(tmp_path / "r2")]) == 0
    assert (tmp_path / "ann" / "boxes.txt").is_file() and not (tmp_path / "r2").exists()
    assert sorted(p.name for p in folder.iterdir()) == before
    assert default_boxes_path(tmp_path / "a.avi", tmp_path, "x") == tmp_path / "a_boxes.txt"
    capsys.readouterr()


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
    os.mkfifo(tmp_path / "pipe")  # would block OpenCV: refused as a FIFO, named
    with pytest.raises(DataFormatError, match=r"pipe: video source is a FIFO"):
        source_kind(str(tmp_path / "pipe"))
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


def test_show_stages_video_of_a_frame_level_tracker_keeps_one_frame_size(tmp_path, capsys):
    """A CF tracker's window changes shape with its box: the strip's tiles keep the first frame's size,
    so every frame of the video is written (a video needs one size)."""
    if not hasattr(cv2, "TrackerCSRT_Params"):
        pytest.skip("OpenCV without the contrib tracking module")
    from nighttrack.commands.track import stage_strip
    from nighttrack.pipeline import RunSpec

    tracker = RunSpec(tracker="csrt", enhancer="gamma").build_tracker()
    frame = np.random.default_rng(2).integers(0, 60, (120, 160, 3), dtype=np.uint8)
    layout: dict = {}
    tall = stage_strip(frame, (60, 20, 10, 60), tracker.preprocess, tracker, layout=layout)
    wide = stage_strip(frame, (20, 50, 90, 10), tracker.preprocess, tracker, layout=layout)
    assert tall.shape == wide.shape and layout["tile"][1] > layout["tile"][0]
    video = _video(tmp_path / "in.mp4")
    out = tmp_path / "out.mp4"
    argv = ["track", str(video), "--init", "4,6,10,10", "--tracker", "csrt", "--enhancer", "gamma",
            "--show-stages", "--out", str(out), "--no-progress"]  # fmt: skip
    assert main(argv) == 0, capsys.readouterr().err
    frames = _frames(out)
    assert len(frames) == N and len({f.shape for f in frames}) == 1 and frames[0].shape[0] > 48

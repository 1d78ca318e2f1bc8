"""Hostile input files, frames, checkpoints and options: one-line errors naming what is wrong, no hang."""

from __future__ import annotations

import logging
import os
import threading

import cv2
import numpy as np
import pytest
import torch

from nighttrack import io as nio
from nighttrack.config import from_mapping, in_range
from nighttrack.errors import (
    CheckpointError,
    ConfigError,
    DataFormatError,
    MissingDataError,
    quote,
    shorten_message,
)
from nighttrack.io import read_image, read_input_bytes, read_input_text, truncation

needs_fifo = pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="no FIFOs here")
needs_dev_zero = pytest.mark.skipif(not os.path.exists("/dev/zero"), reason="no /dev/zero")


def _never_blocks(fn, *args):
    """Run ``fn(*args)`` in a thread; a call still blocked after 20 s fails the test (no hung suite)."""
    box: dict = {}

    def target():
        try:
            box["value"] = fn(*args)
        except BaseException as exc:  # noqa: BLE001 - handed to the test
            box["error"] = exc

    thread = threading.Thread(target=target, daemon=True)
    thread.start()
    thread.join(20)
    assert not thread.is_alive(), f"{fn.__name__} blocked"
    if "error" in box:
        raise box["error"]
    return box.get("value")


def _release(fifo):  # unblock a reader stuck on the FIFO (only when the code under test blocked)
    try:
        os.close(os.open(fifo, os.O_WRONLY | os.O_NONBLOCK))
    except OSError:
        pass


# --------------------------------------------------------------------------------------------------------
# Every input file is a regular file of a sane size before it is read.


@needs_fifo
def test_fifo_input_is_refused_without_blocking(tmp_path):
    fifo = tmp_path / "gt.txt"
    os.mkfifo(fifo)
    try:
        with pytest.raises(DataFormatError, match=r"gt\.txt: annotation file is a FIFO"):
            _never_blocks(read_input_text, fifo, "annotation file")
        with pytest.raises(DataFormatError, match="FIFO"):
            _never_blocks(read_image, fifo)
    finally:
        _release(fifo)


@needs_dev_zero
def test_link_to_dev_zero_is_refused_before_reading(tmp_path):
    link = tmp_path / "gt.txt"
    link.symlink_to("/dev/zero")
    with pytest.raises(DataFormatError, match=r"gt\.txt: annotation file is a character device"):
        _never_blocks(read_input_text, link, "annotation file")
    frame = tmp_path / "00001.jpg"
    frame.symlink_to("/dev/zero")
    with pytest.raises(DataFormatError, match=r"00001\.jpg: frame is a character device"):
        _never_blocks(read_image, frame)


def test_size_cap_folder_and_missing(tmp_path, monkeypatch):
    big = tmp_path / "big.txt"
    big.write_bytes(b"1,2,3,4\n" * 100)
    with pytest.raises(DataFormatError, match=r"big\.txt: annotation is 800 bytes, larger than the 100 b"):
        read_input_bytes(big, "annotation", max_bytes=100)
    assert read_input_bytes(big, "annotation", max_bytes=800) == b"1,2,3,4\n" * 100
    with pytest.raises(DataFormatError, match="is a folder"):
        read_input_bytes(tmp_path, "annotation")
    with pytest.raises(MissingDataError, match="not found"):
        read_input_bytes(tmp_path / "nope.txt", "annotation")
    (tmp_path / "latin.txt").write_bytes(b"caf\xe9\n")
    with pytest.raises(DataFormatError, match=r"latin\.txt: notes is not UTF-8 text \(byte 3"):
        read_input_text(tmp_path / "latin.txt", "notes")


# --------------------------------------------------------------------------------------------------------
# Frames decoded strictly.


def _gradient(h: int = 48, w: int = 64) -> np.ndarray:
    y, x = np.mgrid[0:h, 0:w]
    return np.dstack([x * 4 % 256, y * 5 % 256, (x + y) * 2 % 256]).astype(np.uint8)


@pytest.mark.parametrize("ext", [".jpg", ".png"])
def test_truncated_frame_is_an_error_naming_it(tmp_path, ext, caplog):
    whole = tmp_path / f"whole{ext}"
    assert cv2.imwrite(str(whole), _gradient(240, 320))  # large enough that half is past the headers
    data = whole.read_bytes()
    assert truncation(data) is None
    cut = tmp_path / f"00007{ext}"
    cut.write_bytes(data[: len(data) // 2])
    with pytest.raises(DataFormatError, match=rf"00007\{ext}: truncated (JPEG|PNG).*--skip-bad"):
        read_image(cut)
    if ext == ".jpg":  # libjpeg decodes what there is: the lenient read warns, naming the file
        with caplog.at_level(logging.WARNING, logger="nighttrack.io"):
            image = read_image(cut, lenient=True)
        assert image.shape == (240, 320, 3)
        assert any("00007.jpg: truncated JPEG" in r.getMessage() for r in caplog.records)
    assert read_image(whole).shape == (240, 320, 3)


def test_skip_bad_benchmark_reads_truncated_frames_leniently(tmp_path):
    pytest.importorskip("nighttrack.benchmarks")
    from nighttrack.benchmarks import load_benchmark

    from tests.benchmarks.helpers import make_data_seq

    make_data_seq(tmp_path / "B", {"s": 3})
    assert load_benchmark(tmp_path / "B").sequences[0].loader is None
    assert load_benchmark(tmp_path / "B", skip_bad=True).sequences[0].loader is nio.read_image_lenient


def test_exif_orientation_applied_as_cv2_imread_does(tmp_path):
    pil = pytest.importorskip("PIL.Image")
    image = _gradient(32, 80)
    exif = pil.Exif()
    exif[0x0112] = 6  # rotate 90 degrees clockwise to display
    path = tmp_path / "exif.jpg"
    pil.fromarray(image[:, :, ::-1]).save(path, exif=exif, quality=95)
    ours, theirs = read_image(path), cv2.imread(str(path))
    assert ours.shape == theirs.shape == (80, 32, 3)
    assert np.array_equal(ours, theirs)


def test_float_frames_scaled_by_their_range(tmp_path):
    image = _gradient().astype(np.float32)
    cv2.imwrite(str(tmp_path / "f255.tif"), image)
    assert np.array_equal(read_image(tmp_path / "f255.tif"), image.astype(np.uint8))  # 0-255, not white
    cv2.imwrite(str(tmp_path / "f01.tif"), image / 255.0)
    assert np.abs(read_image(tmp_path / "f01.tif").astype(int) - image).max() <= 1
    cv2.imwrite(str(tmp_path / "f1000.tif"), image * 4)
    with pytest.raises(DataFormatError, match=r"f1000\.tif: float pixels in \[0, \d+\], neither 0-1 nor"):
        read_image(tmp_path / "f1000.tif")
    nan = image.copy()
    nan[0, 0, 0] = np.nan
    cv2.imwrite(str(tmp_path / "fnan.tif"), nan)
    with pytest.raises(DataFormatError, match=r"fnan\.tif: NaN or infinite"):
        read_image(tmp_path / "fnan.tif")


def test_16_bit_frames_scaled_by_full_range(tmp_path):
    image = _gradient().astype(np.uint16) * 257
    for ext in (".png", ".tif"):
        cv2.imwrite(str(tmp_path / f"u16{ext}"), image)
        assert np.array_equal(read_image(tmp_path / f"u16{ext}"), _gradient())


# --------------------------------------------------------------------------------------------------------
# NaN in checkpoints and options; documented ranges.


def test_nan_checkpoint_is_an_error_naming_file_and_key(tmp_path):
    pytest.importorskip("nighttrack.enhancers")
    from nighttrack.enhancers import build_enhancer

    state = build_enhancer("dce", weights="random").net.state_dict()
    key = next(k for k, v in state.items() if v.is_floating_point())
    bad = {k: (torch.full_like(v, float("nan")) if v.is_floating_point() else v) for k, v in state.items()}
    path = tmp_path / "nan.pth"
    torch.save(bad, path)
    with pytest.raises(CheckpointError, match=rf"nan\.pth: NaN values in '{key}' \(and \d+ more tensors\)"):
        build_enhancer("dce", weights=str(path))
    one_inf = dict(state)
    one_inf[key] = state[key].clone().fill_(float("inf"))
    torch.save(one_inf, tmp_path / "inf.pth")
    with pytest.raises(CheckpointError, match=rf"inf\.pth: infinite values in '{key}';"):
        build_enhancer("dce", weights=str(tmp_path / "inf.pth"))


def test_weights_path_that_is_a_folder_says_so(tmp_path):
    pytest.importorskip("nighttrack.enhancers")
    from nighttrack.enhancers import build_enhancer

    folder = tmp_path / "x.pth"
    folder.mkdir()
    with pytest.raises(DataFormatError, match=r"x\.pth: enhancer dce weights file is a folder"):
        build_enhancer("dce", weights=str(folder))


def test_nan_and_inf_options_are_errors_naming_the_option():
    pytest.importorskip("nighttrack.enhancers")
    from nighttrack.enhancers import build_enhancer

    with pytest.raises(ConfigError, match="enhancer gamma options: option gamma must be a finite number"):
        build_enhancer("gamma", mode="fixed", gamma=float("nan"))
    with pytest.raises(ConfigError, match="option gamma must be a finite number, got inf"):
        build_enhancer("gamma", gamma=float("inf"))


def test_tracker_options_nan_and_documented_ranges():
    pytest.importorskip("nighttrack.trackers")
    from nighttrack.trackers import build_tracker

    for options, message in (
        ({"lr": float("nan")}, "lr must be a finite number, got nan"),
        ({"window_influence": 7}, r"window_influence must be in \[0, 1\], got 7"),
        ({"lr": -3}, r"lr must be in \[0, 1\], got -3"),
        ({"penalty_k": -0.5}, "penalty_k must be >= 0, got -0.5"),
    ):
        with pytest.raises(ConfigError, match=message):
            build_tracker("siamrpnpp", weights="random", **options)


def test_range_metadata_bounds():
    from dataclasses import dataclass, field

    @dataclass(frozen=True)
    class Opts:
        unit: float = field(default=0.5, metadata=in_range(0, 1))
        positive: float = field(default=1.0, metadata=in_range(0, None, open_lo=True))
        pair: tuple[float, ...] = field(default=(0.1, 0.2), metadata=in_range(0, 1))
        count: int = field(default=3, metadata=in_range(1, 10))

    assert from_mapping(Opts, {"unit": 0, "positive": 1e-9, "pair": [0, 1], "count": 10}, "o").unit == 0.0
    for bad, message in (
        ({"unit": 1.5}, r"o: key unit must be in \[0, 1\], got 1.5"),
        ({"positive": 0}, "positive must be > 0, got 0"),
        ({"pair": [0.5, 2]}, r"pair must be in \[0, 1\], got 2"),
        ({"count": 0}, r"count must be in \[1, 10\], got 0"),
        ({"pair": [0.5, float("nan")]}, "pair must be a finite number, got nan"),
    ):
        with pytest.raises(ConfigError, match=message):
            from_mapping(Opts, bad, "o")


def test_every_documented_range_holds_its_default():
    """Each options class of the plug-ins: every field with a range has a default inside it."""
    import dataclasses

    from nighttrack.config import RANGE, _check_number
    from nighttrack.registry import resolve

    checked = 0
    for module in ("nighttrack.trackers.family:TRACKERS", "nighttrack.enhancers.family:ENHANCERS",
                   "nighttrack.denoisers.family:DENOISERS"):  # fmt: skip
        try:
            table = resolve(module)
        except ImportError:
            continue
        for entry in table.entries():
            if entry.options is None:
                continue
            cls = resolve(entry.options)
            for f in dataclasses.fields(cls):
                if RANGE in f.metadata and f.default is not dataclasses.MISSING:
                    _check_number(f, f.default, cls.__name__, "default")
                    checked += 1
    assert checked >= 10


# --------------------------------------------------------------------------------------------------------
# Messages stay one short line.


def test_quote_and_shorten_message():
    assert quote("abc") == "'abc'"
    long = quote("x" * 6_000_000)
    assert long.endswith("... (6000000 characters)") and len(long) < 100
    text = shorten_message("a.txt:1: bad " + "y" * 100_000 + " ; do this")
    assert len(text) < 700 and text.startswith("a.txt:1: bad") and text.endswith("; do this")
    assert "\n" not in shorten_message("one\ntwo")


def test_bad_6mb_line_gives_a_short_error(tmp_path):
    from nighttrack.boxfile import read_box_file

    path = tmp_path / "gt.txt"
    path.write_text("1,2,3,4\n" + "9" * 6_000_000 + ",x\n")
    with pytest.raises(DataFormatError) as info:
        read_box_file(path)
    message = str(info.value)
    assert len(message) < 300 and "gt.txt:2:" in message and "(6000002 characters)" in message


def test_inf_in_annotation_is_an_error_naming_file_and_line(tmp_path):
    from nighttrack.boxfile import read_box_file

    path = tmp_path / "gt.txt"
    path.write_text("1,2,3,4\nnan,nan,nan,nan\n5,6,inf,8\n")
    with pytest.raises(DataFormatError, match=r"gt\.txt:3: infinite value"):
        read_box_file(path)
    assert len(read_box_file(path, what="results")) == 3  # a tracker's infinite box scores as a miss

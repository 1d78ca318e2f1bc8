"""Realism statistics on constructed images with known answers, folder sampling, the report and the CLI."""

from __future__ import annotations

import json
import math
from pathlib import Path

import cv2
import numpy as np
import pytest
from nighttrack.benchmarks import realism as R
from skimage.restoration import estimate_sigma

from nighttrack.cli import main
from nighttrack.errors import DataFormatError, InputContractError, MissingDataError

REAL_NIGHT = Path(__file__).resolve().parents[2].parent / "shared" / "real-night"
SIDE = 192


def _grid(side: int = SIDE) -> tuple[np.ndarray, np.ndarray]:
    yy, xx = np.mgrid[0:side, 0:side].astype(np.float64)
    return yy, xx


def _smooth_grey(side: int = SIDE) -> np.ndarray:
    """A smooth luminance field (a ramp plus a slow wave), 60..190 DN, no clipping."""
    yy, xx = _grid(side)
    return 60 + 100 * xx / side + 30 * np.sin(yy / 40)


def _smooth_colour(side: int = SIDE) -> np.ndarray:
    """A smooth field with different gradients per B, G, R channel (so there is chroma structure)."""
    yy, xx = _grid(side)
    return np.stack([60 + 80 * xx / side, 90 + 40 * np.sin(yy / 25), 120 - 70 * yy / side], axis=2)


def _to_bgr(y: np.ndarray) -> np.ndarray:
    """Round a float image to uint8; an H x W plane is replicated to grey BGR."""
    out = np.clip(np.round(y), 0, 255).astype(np.uint8)
    return np.repeat(out[:, :, None], 3, axis=2) if out.ndim == 2 else out


def _jpeg(frame: np.ndarray, quality: int, sampling: int | None = None) -> np.ndarray:
    params = [cv2.IMWRITE_JPEG_QUALITY, quality]
    if sampling is not None:
        params += [cv2.IMWRITE_JPEG_SAMPLING_FACTOR, sampling]
    ok, data = cv2.imencode(".jpg", frame, params)
    assert ok
    return cv2.imdecode(data, cv2.IMREAD_COLOR)


def _noisy_colour(seed: int = 0, sigma: float = 2.0, side: int = SIDE) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return _to_bgr(_smooth_colour(side) + rng.normal(0, sigma, (side, side, 3)))


# ----------------------------------------------------------------------------------------------- frames


def test_luma_stats_known_values():
    frame = np.zeros((100, 100, 3), np.uint8)
    frame[:50] = 5
    frame[50:] = 100
    stats = R.luma_stats(frame)
    assert stats["luma_median"] == pytest.approx(52.5)
    assert stats["luma_p10"] == pytest.approx(5, abs=1e-4) and stats["luma_p90"] == pytest.approx(
        100, abs=1e-4
    )
    assert stats["luma_frac_below_10"] == pytest.approx(0.5)
    blue = np.zeros((8, 8, 3), np.uint8)
    blue[:, :, 0] = 100  # channel 0 is blue in BGR: BT.601 weight 0.114
    assert R.luma_stats(blue)["luma_median"] == pytest.approx(11.4, abs=1e-4)


@pytest.mark.parametrize("sigma", [1.0, 3.0, 8.0])
def test_noise_sigma_recovers_gaussian_noise(sigma):
    rng = np.random.default_rng(int(sigma))
    frame = _to_bgr(_smooth_grey() + rng.normal(0, sigma, (SIDE, SIDE)))
    assert R.noise_sigma(frame) == pytest.approx(sigma, rel=0.15)
    assert R.noise_sigma(frame, skip_flat=True) == pytest.approx(sigma, rel=0.15)


def test_noise_sigma_matches_skimage_and_skip_flat_ignores_flat_regions():
    rng = np.random.default_rng(5)
    frame = _to_bgr(_smooth_grey() + rng.normal(0, 2.0, (SIDE, SIDE)))
    y = R.luminance(frame)
    assert R.noise_sigma(frame) == pytest.approx(estimate_sigma(y.astype(np.float64)), rel=1e-9)
    # Most of a dark JPEG is flat at the black level: skimage's estimate collapses, skip_flat does not.
    dark = np.full((SIDE, SIDE), 7.0)
    dark[: SIDE // 4] += rng.normal(0, 2.0, (SIDE // 4, SIDE))
    dark_frame = _to_bgr(dark)
    assert R.noise_sigma(dark_frame) < 0.5
    assert R.noise_sigma(dark_frame, skip_flat=True) == pytest.approx(2.0, rel=0.2)
    flat = np.full((SIDE, SIDE, 3), 7, np.uint8)
    assert R.noise_sigma(flat) < 1e-9 and math.isnan(R.noise_sigma(flat, skip_flat=True))


def test_noise_slope_signal_dependent_and_constant():
    rng = np.random.default_rng(1)
    _, xx = _grid()
    mean = 20 + 200 * xx / SIDE
    gain = 0.5  # variance = gain * mean (DN^2), as for shot noise
    shot = _to_bgr(mean + rng.normal(0, 1, mean.shape) * np.sqrt(gain * mean))
    assert R.noise_slope(shot)["noise_slope"] == pytest.approx(gain, rel=0.3)
    const = R.noise_slope(_to_bgr(mean + rng.normal(0, 3.0, mean.shape)))
    assert abs(const["noise_slope"]) < 0.05
    assert const["noise_intercept"] == pytest.approx(9.0, rel=0.3)
    means, variances, counts = R.noise_curve(shot)
    assert len(means) == len(variances) == len(counts) >= R.NOISE_MIN_BINS
    # one brightness only: a single bin, no line to fit
    flat = R.noise_slope(_to_bgr(np.full((SIDE, SIDE), 100.0) + rng.normal(0, 3, (SIDE, SIDE))))
    assert math.isnan(flat["noise_slope"]) and math.isnan(flat["noise_intercept"])


def test_blockiness_orders_jpeg_quality():
    raw = _noisy_colour()
    q30, q95 = R.blockiness(_jpeg(raw, 30)), R.blockiness(_jpeg(raw, 95))
    plain = R.blockiness(raw)
    for key in ("blockiness_luma", "blockiness_chroma", "blockiness_chroma16"):
        assert plain[key] == pytest.approx(1.0, abs=0.05), key
        assert q30[key] > q95[key] > plain[key] + 0.1, key


def test_blockiness_chroma16_sees_420_subsampling():
    # Strong compression leaves little but the DC of each chroma block, as in dark real footage.
    raw = _noisy_colour(seed=2)
    sub420 = R.blockiness(_jpeg(raw, 30))  # OpenCV's default: 4:2:0, chroma DCT blocks of 16 px
    full444 = R.blockiness(_jpeg(raw, 30, cv2.IMWRITE_JPEG_SAMPLING_FACTOR_444))
    assert sub420["blockiness_chroma16"] > 1.1 * sub420["blockiness_chroma"]
    assert full444["blockiness_chroma16"] == pytest.approx(full444["blockiness_chroma"], rel=0.1)
    assert math.isnan(R.plane_blockiness(np.full((32, 32), 5.0)))


def test_chroma_luma_noise_of_independent_channel_noise():
    rng = np.random.default_rng(3)
    frame = _to_bgr(_smooth_colour() + rng.normal(0, 4.0, (SIDE, SIDE, 3)))
    # i.i.d. noise of sigma s per channel: each plane's sigma is s * the norm of its weights over R, G, B.
    wr, wg, wb = R.LUMA_WEIGHTS_RGB
    y_norm = math.hypot(wr, wg, wb)
    cr_norm = R.CR_SCALE * math.hypot(1 - wr, wg, wb)
    cb_norm = R.CB_SCALE * math.hypot(wr, wg, 1 - wb)
    expected = (cr_norm + cb_norm) / 2 / y_norm
    assert R.chroma_luma_noise(frame) == pytest.approx(expected, rel=0.05)


def test_colour_cast_of_tinted_grey_and_dark_frames():
    gains_bgr = np.array([0.8, 1.0, 1.25])
    tinted = _to_bgr(np.full((64, 64, 3), 100.0) * gains_bgr)
    cast = R.colour_cast(tinted)
    assert cast["cast_rg"] == pytest.approx(1.25, abs=0.01) and cast["cast_bg"] == pytest.approx(
        0.8, abs=0.01
    )
    assert cast["midtone_fraction"] == 1.0
    # a night frame: black but for a dim orange light, no mid-tones at all -> the brightest-quarter fallback
    dark = np.zeros((64, 64, 3), np.uint8)
    dark[10:40, 10:40] = (4, 10, 20)
    cast = R.colour_cast(dark)
    assert cast["midtone_fraction"] == 0.0
    assert cast["cast_rg"] == pytest.approx(2.0) and cast["cast_bg"] == pytest.approx(0.4)
    black = R.colour_cast(np.zeros((16, 16, 3), np.uint8))
    assert math.isnan(black["cast_rg"]) and math.isnan(black["cast_bg"])


def test_frame_stats_keys_and_input_contract():
    stats = R.frame_stats(_noisy_colour(side=64))
    assert tuple(stats) == R.STAT_KEYS and all(isinstance(v, float) for v in stats.values())
    with pytest.raises(InputContractError, match="uint8"):
        R.frame_stats(np.zeros((8, 8, 3), np.float32))
    with pytest.raises(InputContractError, match="H x W x 3"):
        R.frame_stats(np.zeros((8, 8), np.uint8))


# ----------------------------------------------------------------------------------------------- folders


def _write_frames(folder: Path, count: int, side: int = 96, seed: int = 0, brightness: float = 1.0) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    for i in range(count):
        frame = _to_bgr(
            _smooth_colour(side) * brightness
            + np.random.default_rng(seed + i).normal(0, 2, (side,) * 2 + (3,))
        )
        assert cv2.imwrite(str(folder / f"{i + 1:05d}.jpg"), frame, [cv2.IMWRITE_JPEG_QUALITY, 75])


def test_folder_stats_on_a_folder_of_frames(tmp_path):
    _write_frames(tmp_path / "f", 4)
    (tmp_path / "f" / "00009.jpg").write_bytes(b"not a jpeg")  # left out, named in skipped
    (tmp_path / "f" / "notes.txt").write_text("not a frame")
    summary = R.folder_stats(tmp_path / "f", resize=(48, 48))
    assert summary.frames == 4 and summary.layout == "frames" and summary.name == "f"
    assert summary.skipped == [str(tmp_path / "f" / "00009.jpg")]
    median = summary.stats["luma_median"]
    assert median.p10 <= median.median <= median.p90 and median.n == 4
    values = summary.values["luma_median"]
    assert median.median == pytest.approx(np.percentile(values, 50))
    assert summary.stats["blockiness_luma"].median > 1.2  # JPEG at quality 75
    assert R.resized_key("noise_sigma", (48, 48)) in summary.stats
    first = cv2.resize(cv2.imread(str(tmp_path / "f" / "00001.jpg")), (48, 48), interpolation=cv2.INTER_AREA)
    assert summary.values["noise_sigma@48x48"][0] == pytest.approx(R.frame_stats(first)["noise_sigma"])
    data = summary.to_dict()
    assert data["frames"] == 4 and data["resize"] == [48, 48] and "median" in data["stats"]["cast_rg"]
    two = R.folder_stats(tmp_path / "f", max_frames=2)  # the first and the last file: 00009 is junk
    assert (two.frames, len(two.skipped)) == (1, 1)


def test_sample_frames_benchmark_root_spreads_over_sequences(tmp_path):
    root = tmp_path / "bench"
    for name, n in {"a": 5, "b": 2, "c": 8}.items():
        for i in range(n):
            path = root / "data_seq" / name / f"{i + 1:05d}.jpg"
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_bytes(b"")
    (root / "anno").mkdir()
    paths, layout = R.sample_frames(root, max_frames=9)
    assert layout == "data_seq"
    per_seq = {s: [p.name for p in paths if p.parent.name == s] for s in "abc"}
    assert [len(v) for v in per_seq.values()] == [4, 2, 3]
    assert per_seq["c"] == ["00001.jpg", "00005.jpg", "00008.jpg"]  # evenly over the sequence
    assert R.sample_frames(root, max_frames=9) == (paths, layout)  # deterministic
    assert len(R.sample_frames(root)[0]) == 15 and len(R.sample_frames(root, stride=2)[0]) == 3 + 1 + 4
    assert [p.parent.name for p in R.sample_frames(root, max_frames=2)[0]] == ["a", "c"]


def test_folder_stats_on_a_benchmark_root(tmp_path):
    root = tmp_path / "bench"
    _write_frames(root / "data_seq" / "dark", 3, side=64, brightness=0.1)
    _write_frames(root / "data_seq" / "bright", 3, side=64, seed=5)
    summary = R.folder_stats(root, max_frames=4)
    assert summary.frames == 4 and summary.layout == "data_seq" and summary.name == "bench"
    luma = summary.stats["luma_median"]
    assert luma.p10 < 20 < luma.p90  # two sequences of different brightness, both sampled


def test_folder_errors(tmp_path):
    with pytest.raises(MissingDataError, match="not found"):
        R.folder_stats(tmp_path / "missing")
    (tmp_path / "empty").mkdir()
    with pytest.raises(DataFormatError, match="no images"):
        R.folder_stats(tmp_path / "empty")
    (tmp_path / "bad").mkdir()
    (tmp_path / "bad" / "1.jpg").write_bytes(b"junk")
    with pytest.raises(DataFormatError, match="could be decoded"):
        R.folder_stats(tmp_path / "bad")
    with pytest.raises(InputContractError, match="resize"):
        R.folder_stats(tmp_path / "bad", resize=(8, 8))


def _summary(folder: str, median: float, p10: float, p90: float) -> R.RealismSummary:
    return R.RealismSummary(folder, 5, {"luma_median": R.Spread(median, p10, p90, 5)})


def test_compare_and_table():
    ref = _summary("real", 8.0, 6.0, 10.0)
    inside, outside = _summary("synth-a", 9.0, 1.0, 30.0), _summary("synth-b", 20.0, 18.0, 22.0)
    undefined = R.RealismSummary("synth-c", 5, {"luma_median": R.Spread(*(float("nan"),) * 3, 0)})
    comparison = R.compare([inside, outside, undefined], ref)
    assert comparison.inside == {"luma_median": {"synth-a": True, "synth-b": False, "synth-c": None}}
    assert comparison.count("synth-a") == (1, 1) and comparison.count("synth-c") == (0, 0)
    text = R.realism_table([inside, outside], ref)
    assert "9.000 [1.000, 30.000] in" in text and "20.000 [18.000, 22.000] OUT" in text
    assert "ref: real" in text and "inside reference" in text
    plain = R.realism_table([inside])
    assert " in " not in plain and "OUT" not in plain and "| frames" in plain
    data = R.realism_json([inside], ref)
    assert data["inside"] == {"luma_median": {"synth-a": True}} and data["reference"]["folder"] == "real"


# ----------------------------------------------------------------------------------------------- CLI


def test_realism_command(tmp_path, capsys):
    _write_frames(tmp_path / "synth", 2, side=64)
    _write_frames(tmp_path / "real", 3, side=64, seed=7)
    out = tmp_path / "r.json"
    argv = ["data", "realism", str(tmp_path / "synth"), "--reference", str(tmp_path / "real")]
    assert main([*argv, "--resize", "32x32", "--json", str(out), "--max-frames", "2"]) == 0
    printed = capsys.readouterr().out
    assert "| luma_median" in printed and "ref: real" in printed and "noise_sigma@32x32" in printed
    data = json.loads(out.read_text())
    assert data["folders"][0]["frames"] == 2 and data["reference"]["frames"] == 2
    assert set(data["inside"]) >= set(R.STAT_KEYS)


@pytest.mark.parametrize(
    ("extra", "expected"),
    [
        (["MISSING"], "not found"),
        (["EMPTY"], "no images"),
        (["BAD"], "could be decoded"),
        (["EMPTY", "--resize", "big"], "--resize: expected WIDTHxHEIGHT"),
        (["EMPTY", "--max-frames", "0"], "--max-frames"),
    ],
)
def test_realism_command_errors_are_one_line(tmp_path, capsys, extra, expected):
    (tmp_path / "EMPTY").mkdir()
    (tmp_path / "BAD").mkdir()
    (tmp_path / "BAD" / "1.png").write_bytes(b"junk")
    args = [str(tmp_path / a) if a in ("MISSING", "EMPTY", "BAD") else a for a in extra]
    assert main(["data", "realism", *args]) == 2
    err = capsys.readouterr().err
    errors = [line for line in err.splitlines() if line.startswith("nighttrack: error")]
    assert len(errors) == 1 and expected in errors[0] and "Traceback" not in err


# ----------------------------------------------------------------------------------------------- real frames


def test_real_night_frames_statistics():
    folder = REAL_NIGHT / "person11"
    if not folder.is_dir():
        pytest.skip(f"{folder} not on this machine (real night frames are never part of the project)")
    summary = R.folder_stats(folder, max_frames=6)  # native 1920 x 1080: blockiness needs the JPEG grid
    stats = summary.stats
    # Measured on 30 frames (p10-p90): median luma 6.2-8.1 DN, 55-71 % below 10 DN, chroma blockiness 4.9-6.3.
    assert summary.frames == 6
    assert stats["luma_median"].median < 12
    assert stats["luma_frac_below_10"].median > 0.4
    assert stats["blockiness_luma"].median > 1.5
    assert stats["blockiness_chroma"].median > 2
    assert stats["blockiness_chroma16"].median > stats["blockiness_chroma"].median
    assert 0.1 < stats["noise_sigma"].median < 0.5
    assert stats["cast_rg"].median > 1.2  # sodium street light: orange


def test_the_frame_check_is_the_kernels_one_and_imports_no_torch():
    import subprocess
    import sys

    from nighttrack.checks import check_frame

    assert R.check_frame is check_frame
    code = "import sys; import nighttrack.benchmarks.realism; print('torch' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False", out.stderr
    with pytest.raises(InputContractError, match="frame: expected uint8 pixels, got float32"):
        R.luminance(np.zeros((4, 4, 3), np.float32))

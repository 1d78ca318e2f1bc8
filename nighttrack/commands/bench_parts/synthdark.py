"""SynthDark's vectorised camera against a reference written the direct way, on one 640 x 360 frame, and
the generator's throughput.

1. Camera: one 640 x 360 frame through unprocess -> expose -> noise -> process, ours (lookup tables,
   cv2.transform, OpenCV demosaic) against :func:`reference_night` (the same formulas evaluated in
   float64 numpy, matrices by einsum, a bilinear demosaic by normalised convolution), for Poisson and
   Gaussian shot noise. Both are timed in this process, interleaved round by round: medians in ms of
   wall time and the median per-round ratio reference / ours. The two agree when the mean brightness of
   their outputs on the same noise seed differs by at most ``--tolerance`` grey levels.
2. Generator throughput: frames per second of ``max(2, --workers)`` sequences of ``--frames`` frames
   rendered and written (night + day JPEG), and the CPU time of this process and its workers per frame.
3. With ``--mini``: the wall and CPU time of the whole ``mini`` preset (the embedded default benchmark).

Usage: nighttrack bench --part synthdark [--repeats 7] [--mini] [--workers 2] [--frames 30]
"""

from __future__ import annotations

import argparse
import os
from typing import Any

from . import add_common_arguments

HELP = "SynthDark camera vs a direct float64 reference on 640x360; generator frames/s; --mini"
SMOKE = ["--repeats", "1", "--warmup", "0", "--workers", "1", "--frames", "2"]

#: Frame size of the camera timing (height, width px).
FRAME = (360, 640)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_common_arguments(parser, repeats=7, warmup=1)
    parser.add_argument("--mini", action="store_true", help="also time the whole mini preset")
    parser.add_argument("--workers", type=int, default=2, help="processes for the generator runs (default 2)")
    parser.add_argument(
        "--frames", type=int, default=30, help="frames per sequence for the throughput run (default 30)"
    )
    parser.add_argument(
        "--generator-repeats",
        type=int,
        default=1,
        help="timed generator runs, of the throughput and of --mini each (default 1)",
    )
    parser.add_argument(
        "--tolerance",
        type=float,
        default=1.0,
        help="largest difference of mean brightness (grey levels) for camera and reference to agree "
        "(default 1.0)",
    )


def reference_night(image_bgr, params, rng):
    """The camera written directly: per-pixel formulas in float64, no tables, no OpenCV colour ops.

    Args:
        image_bgr: H x W x 3 uint8 BGR day frame (H, W even).
        params: the frame's ``CameraParams``.
        rng: numpy Generator of the shot and read noise.

    Returns:
        H x W x 3 uint8 BGR night frame.
    """
    import cv2
    import numpy as np

    from nighttrack.synthdark.noise_params import default_camera_config

    cfg = default_camera_config()
    rgb = image_bgr[:, :, ::-1].astype(np.float64) / 255.0
    lin = np.maximum(0.5 - np.sin(np.arcsin(1.0 - 2.0 * rgb) / 3.0), 1e-8) ** cfg.gamma
    m = np.asarray(params.rgb2cam)
    cam = np.einsum("ij,hwj->hwi", m, lin)
    gains = np.array(
        [
            1 / (params.red_gain * params.rgb_gain),
            1 / params.rgb_gain,
            1 / (params.blue_gain * params.rgb_gain),
        ]
    )
    gray = cam.mean(axis=2, keepdims=True)
    mask = (np.maximum(gray - cfg.highlight_inflection, 0) / (1 - cfg.highlight_inflection)) ** 2
    cam = np.clip(cam * np.maximum(mask + (1 - mask) * gains, gains), 0, 1)
    h, w = cam.shape[:2]
    sites = np.zeros((h, w, 3), bool)
    sites[0::2, 0::2, 0] = sites[0::2, 1::2, 1] = sites[1::2, 0::2, 1] = sites[1::2, 1::2, 2] = True
    bayer = (cam * sites).sum(axis=2) * params.light * params.gain
    noisy = params.shot * rng.poisson(np.maximum(bayer, 0) / params.shot) + rng.normal(
        0, np.sqrt(params.read), (h, w)
    )
    noisy += rng.normal(0, params.row, (h, 1))
    levels = 2**params.bits - 1
    noisy = np.clip(np.round(noisy * levels) / levels, 0, 1)
    wb = np.array([params.red_gain, 1.0, params.blue_gain]) * params.rgb_gain
    planes = noisy[:, :, None] * sites * wb
    k = np.array([[0.25, 0.5, 0.25], [0.5, 1.0, 0.5], [0.25, 0.5, 0.25]])
    out = np.zeros_like(planes)
    for c in range(3):  # bilinear demosaic: normalised convolution of each colour's samples
        num = cv2.filter2D(planes[:, :, c], -1, k, borderType=cv2.BORDER_REFLECT)
        den = cv2.filter2D(sites[:, :, c].astype(np.float64), -1, k, borderType=cv2.BORDER_REFLECT)
        out[:, :, c] = num / den
    rgb = np.clip(np.einsum("ij,hwj->hwi", np.linalg.inv(m), np.clip(out, 0, 1)), 0, 1)
    rgb = rgb ** (1 / cfg.gamma)
    rgb = 3 * rgb**2 - 2 * rgb**3
    return (rgb[:, :, ::-1] * 255 + 0.5).astype(np.uint8)


def cpu_seconds() -> float:
    """CPU seconds of this process and its finished children (the generator's worker processes)."""
    import resource

    me, kids = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return me.ru_utime + me.ru_stime + kids.ru_utime + kids.ru_stime


def camera_rows(repeats: int, warmup: int, tolerance: float) -> dict[str, dict[str, Any]]:
    """Per shot-noise model: ours / reference median ms, their ratio, the mean brightness of each on the
    same noise seed and whether they agree within ``tolerance`` grey levels."""
    import numpy as np

    from nighttrack.synthdark.camera import CameraModel, add_noise
    from nighttrack.synthdark.noise_params import sample_camera_params
    from nighttrack.synthdark.scenes import make_background
    from nighttrack.timing import interleaved_rounds_ms, median_ratio

    rng = np.random.default_rng(0)
    frame = make_background(rng, *FRAME)
    rows = {}
    for model in ("poisson", "gaussian"):
        params = sample_camera_params(np.random.default_rng(1), 0.02, shot_model=model)
        cam = CameraModel(params)

        def ours_once(cam=cam, params=params, noise=rng):
            return cam.process(add_noise(cam.expose(cam.unprocess(frame)), params, noise))

        def reference_once(params=params, noise=rng):
            return reference_night(frame, params, noise)

        rounds = interleaved_rounds_ms({"ours": ours_once, "reference": reference_once}, repeats, warmup)
        ours_ms = float(np.median([r[0] for r in rounds["ours"]]))
        ref_ms = float(np.median([r[0] for r in rounds["reference"]]))
        a = ours_once(noise=np.random.default_rng(2))
        b = reference_once(noise=np.random.default_rng(2))
        rows[model] = {
            "ours_ms": ours_ms,
            "reference_ms": ref_ms,
            "ratio": median_ratio(rounds["reference"], rounds["ours"]),
            "ours_mean": float(a.mean()),
            "reference_mean": float(b.mean()),
            "agree": bool(abs(float(a.mean()) - float(b.mean())) <= tolerance),
        }
    return rows


def generator_ms(out, repeats: int, **kwargs: Any) -> tuple[float, float, int]:
    """Median wall and CPU ms (this process and its workers) of ``generate_benchmark(**kwargs)``, each
    run into a fresh folder under ``out``, and the JPEG frames the last run wrote."""
    import time

    from nighttrack.synthdark.generate import generate_benchmark
    from nighttrack.timing import interleaved_clocks_ms

    runs: list = []

    def once() -> None:
        runs.append(generate_benchmark(out / f"run{len(runs)}", **kwargs))

    (wall, cpu) = interleaved_clocks_ms({"generator": once}, repeats, 0, (time.perf_counter, cpu_seconds))[
        "generator"
    ]
    return wall, cpu, sum(1 for _ in (runs[-1] / "data_seq").rglob("*.jpg"))


def run(args: argparse.Namespace) -> dict[str, Any]:
    import shutil
    import tempfile
    from pathlib import Path

    from nighttrack.errors import InputContractError

    from . import check_positive

    check_positive(args, "workers", "generator_repeats")
    if args.frames < 2:
        raise InputContractError(f"bench --part synthdark: --frames must be at least 2, got {args.frames}")
    result: dict[str, Any] = {"repeats": args.repeats, "warmup": args.warmup, "tolerance": args.tolerance}
    result["camera"] = camera_rows(args.repeats, args.warmup, args.tolerance)
    for model, row in result["camera"].items():
        print(
            f"camera {FRAME[1]}x{FRAME[0]} ({model} shot noise): ours {row['ours_ms']:.1f} ms, reference "
            f"{row['reference_ms']:.1f} ms, speed-up x{row['ratio']:.2f}; mean brightness "
            f"{row['ours_mean']:.2f} vs {row['reference_mean']:.2f} (agree: {row['agree']})"
        )
    tmp = Path(tempfile.mkdtemp(prefix="nighttrack-bench-synthdark."))
    try:
        n_seq = max(2, args.workers)
        wall, cpu, _ = generator_ms(
            tmp / "throughput",
            args.generator_repeats,
            preset="mini",
            sequences=n_seq,
            frames=args.frames,
            workers=args.workers,
        )
        n = n_seq * args.frames
        print(
            f"generator: {n_seq} sequences x {args.frames} frames of {FRAME[1]}x{FRAME[0]} in "
            f"{wall / 1e3:.1f} s with {args.workers} worker(s): {n / wall * 1e3:.1f} frames/s (night + day "
            f"JPEG written); CPU {cpu / 1e3:.1f} s = {cpu / n:.1f} ms per frame"
        )
        result["generator"] = {
            "sequences": n_seq,
            "frames": args.frames,
            "workers": args.workers,
            "wall_s": wall / 1e3,
            "cpu_s": cpu / 1e3,
            "frames_per_s": n / wall * 1e3,
            "cpu_ms_per_frame": cpu / n,
        }
        if args.mini:
            wall, cpu, n = generator_ms(
                tmp / "mini", args.generator_repeats, preset="mini", workers=args.workers
            )
            print(
                f"mini preset: {n} frames in {wall / 1e3:.1f} s, {args.workers} worker(s) "
                f"({n / wall * 1e3:.1f} frames/s); CPU {cpu / 1e3:.1f} s (about "
                f"{cpu / 1e3 / args.workers:.1f} s on {args.workers} idle cores)"
            )
            result["mini"] = {
                "frames": n,
                "workers": args.workers,
                "wall_s": wall / 1e3,
                "cpu_s": cpu / 1e3,
                "frames_per_s": n / wall * 1e3,
            }
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    result["load_average"] = os.getloadavg()[0]
    print(f"load average during the run: {result['load_average']:.1f} on {os.cpu_count()} cores")
    return result

"""Time SynthDark: the vectorised camera against a straightforward reference, and the generator.

1. Camera: one 640 x 360 frame through unprocess -> expose -> noise -> process, ours (lookup tables,
   cv2.transform, OpenCV demosaic) against a reference written the direct way (the formulas evaluated in
   float64 numpy, matrices by einsum, a bilinear demosaic by convolution). Both run in this process; the
   script prints medians of several runs and the ratio, and checks the two agree on average.
2. Generator throughput: frames per second of sequences rendered and written (night + day JPEG).
3. With ``--mini``: the wall time of the whole ``mini`` preset (the embedded default benchmark).

Usage: .venv/bin/python scripts/bench_synthdark.py [--runs 7] [--mini] [--workers 2]
"""

from __future__ import annotations

import argparse
import os
import shutil
import tempfile
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")

import cv2  # noqa: E402
import numpy as np  # noqa: E402
import torch  # noqa: E402
from nighttrack.synthdark.camera import CameraModel, add_noise  # noqa: E402
from nighttrack.synthdark.generate import generate_benchmark  # noqa: E402
from nighttrack.synthdark.noise_params import default_camera_config, sample_camera_params  # noqa: E402
from nighttrack.synthdark.scenes import make_background  # noqa: E402

from nighttrack.timing import median_ms  # noqa: E402


def reference_night(image_bgr: np.ndarray, params, rng: np.random.Generator) -> np.ndarray:
    """The same camera written directly: per-pixel formulas in float64, no tables, no OpenCV colour ops."""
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
    bayer = np.zeros((h, w))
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


def _cpu_seconds() -> float:
    """CPU time of this process and its finished children (the generator's worker processes)."""
    import resource

    me, kids = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return me.ru_utime + me.ru_stime + kids.ru_utime + kids.ru_stime


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=7)
    ap.add_argument("--mini", action="store_true", help="also time the whole mini preset")
    ap.add_argument("--workers", type=int, default=2, help="processes for the generator runs")
    ap.add_argument("--frames", type=int, default=30, help="frames per sequence for the throughput run")
    args = ap.parse_args()
    torch.set_num_threads(1)
    cv2.setNumThreads(1)
    from nighttrack.precision import cpu_info

    print(cpu_info().header(1))

    rng = np.random.default_rng(0)
    frame = make_background(rng, 360, 640)
    for model in ("poisson", "gaussian"):
        params = sample_camera_params(np.random.default_rng(1), 0.02, shot_model=model)
        cam = CameraModel(params)

        def ours_once(cam=cam, params=params):
            return cam.process(add_noise(cam.expose(cam.unprocess(frame)), params, rng))

        def reference_once(params=params):
            return reference_night(frame, params, rng)

        ours = median_ms(ours_once, args.runs)
        ref = median_ms(reference_once, args.runs)
        a = cam.process(add_noise(cam.expose(cam.unprocess(frame)), params, np.random.default_rng(2)))
        b = reference_night(frame, params, np.random.default_rng(2))
        print(
            f"camera 640x360 ({model} shot noise): ours {ours:.1f} ms, reference {ref:.1f} ms, "
            f"speed-up x{ref / ours:.2f}; mean brightness {a.mean():.2f} vs {b.mean():.2f}"
        )

    tmp = Path(tempfile.mkdtemp(prefix="bench_synthdark."))
    try:
        n_seq = max(2, args.workers)
        t, cpu = time.perf_counter(), _cpu_seconds()
        generate_benchmark(tmp / "run", "mini", sequences=n_seq, frames=args.frames, workers=args.workers)
        wall, cpu = time.perf_counter() - t, _cpu_seconds() - cpu
        n = n_seq * args.frames
        print(
            f"generator: {n_seq} sequences x {args.frames} frames of 640x360 in {wall:.1f} s with "
            f"{args.workers} worker(s): {n / wall:.1f} frames/s (night + day JPEG written); "
            f"CPU {cpu:.1f} s = {cpu / n * 1e3:.1f} ms per frame"
        )
        if args.mini:
            t, cpu = time.perf_counter(), _cpu_seconds()
            generate_benchmark(tmp / "mini", "mini", workers=args.workers)
            wall, cpu = time.perf_counter() - t, _cpu_seconds() - cpu
            n = sum(1 for _ in (tmp / "mini" / "data_seq").rglob("*.jpg"))
            rate = n / wall
            print(
                f"mini preset: {n} frames in {wall:.1f} s, {args.workers} worker(s) ({rate:.1f} frames/s); "
                f"CPU {cpu:.1f} s (about {cpu / args.workers:.1f} s on {args.workers} idle cores)"
            )
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    print(f"load average during the run: {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")


if __name__ == "__main__":
    main()

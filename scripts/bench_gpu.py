"""The chain on CUDA: CGD official at 256 x 256, the tracker step and the whole chain, per precision.

In one process on one GPU, medians of ``--runs`` timed calls after ``--warmup`` (CUDA events around each
network call; the tracker step is timed on the host: it ends with a device-to-host copy of the scores,
which synchronises):

1. ``CGD official 256``: the official-size network (exact architecture; random weights unless
   ``--cgd-weights``: speed does not depend on them) on 1 x 3 x 256 x 256, as ``eager`` (our stage's
   network, channels-last), ``compile`` (``torch.compile``, default mode) and ``graphs``
   (``torch.compile(mode="reduce-overhead")``: CUDA graphs, which remove the launch overhead of the many
   small kernels), in fp32, bf16 and fp16 (autocast); ms, fps and the ratio to eager fp32 in the same
   process (the faithful reference). The paper reports 30 fps on an RTX 3060.
2. ``tracker step``: SiamRPN++ alex-narrow ``track()`` on synthetic 640 x 360 frames, per precision.
3. ``chain``: the same with DCE++ and CGD (the bundled CPU chain, ``small-fast`` at ``eighth``, and
   ``official``), per precision; the ratio chain / tracker.

A failing variant (no Triton for ``compile``, say) prints its one-line error and the rest goes on.
Usage: ``scripts/bench_gpu.sh [--runs 50] [--warmup 10] [--json gpu.json] [--quick]``.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from collections.abc import Callable
from typing import Any

import numpy as np
import torch

from nighttrack.precision import DTYPE_NAMES, autocast

#: The precisions that compute (``auto`` resolves to one of them), as nighttrack.precision defines them.
PRECISIONS = tuple(DTYPE_NAMES)


def sync(device: str) -> None:
    """Wait for the device's queued work (nothing to wait for on the CPU)."""
    if torch.device(device).type == "cuda":
        torch.cuda.synchronize(device)


def cuda_ms(fn: Callable[[], Any], runs: int, warmup: int, device: str = "cuda") -> float:
    """Median ms of ``fn()`` on the current CUDA stream (events around each call; on the CPU, for a
    smoke test of this script, the wall time)."""
    for _ in range(warmup):
        fn()
    sync(device)
    if torch.device(device).type != "cuda":
        return statistics.median(_wall_ms(fn) for _ in range(max(1, runs)))
    times = []
    for _ in range(max(1, runs)):
        start, end = torch.cuda.Event(enable_timing=True), torch.cuda.Event(enable_timing=True)
        start.record()
        fn()
        end.record()
        end.synchronize()
        times.append(start.elapsed_time(end))
    return statistics.median(times)


def _wall_ms(fn: Callable[[], Any]) -> float:
    tic = time.perf_counter()
    fn()
    return (time.perf_counter() - tic) * 1000.0


def bench_cgd(
    device: str, runs: int, warmup: int, weights: str | None, compiled: bool = True
) -> list[dict[str, Any]]:
    """CGD official at 256 x 256: eager / compile / graphs x fp32 / fp16 / bf16."""
    from nighttrack.denoisers import build_denoiser

    stage = build_denoiser("cgd", weights=weights or "random", config="official", precision="fp32")
    net = stage.net.to(device).eval()
    x = torch.rand(1, 3, 256, 256, device=device).contiguous(memory_format=torch.channels_last)
    variants: dict[str, Callable[[torch.Tensor], torch.Tensor]] = {"eager": net}
    if compiled:
        variants["compile"] = torch.compile(net)
    if compiled and torch.device(device).type == "cuda":  # CUDA graphs exist only there
        variants["graphs"] = torch.compile(net, mode="reduce-overhead")
    rows = []
    for mode, fn in variants.items():
        for precision in PRECISIONS:
            row: dict[str, Any] = {"part": "CGD official 256", "mode": mode, "precision": precision}
            try:
                with torch.inference_mode(), autocast(device, precision):
                    row["ms"] = cuda_ms(lambda f=fn: f(x), runs, warmup, device)
            except Exception as exc:  # noqa: BLE001 - a missing backend must not stop the table
                row["error"] = f"{type(exc).__name__}: {str(exc).splitlines()[0][:120]}"
            rows.append(row)
    return rows


def frames_and_box(n: int = 40) -> tuple[list[np.ndarray], tuple[float, float, float, float]]:
    """Synthetic dark 640 x 360 frames with a moving bright square, and the first box."""
    rng = np.random.default_rng(0)
    frames = []
    for i in range(n):
        f = rng.integers(0, 40, (360, 640, 3), dtype=np.uint8)
        x0 = 200 + 3 * i
        f[150:210, x0 : x0 + 60] = 180
        frames.append(f)
    return frames, (200.0, 150.0, 60.0, 60.0)


def step_ms(tracker: Any, frames: list[np.ndarray], box, warmup: int, device: str = "cuda") -> float:
    """Median host ms of ``track()`` (synchronising: the scores come back to the host)."""
    tracker.init(frames[0], box)
    times = []
    for i, frame in enumerate(frames[1:]):
        sync(device)
        tic = time.perf_counter()
        tracker.track(frame)
        sync(device)
        if i >= warmup:
            times.append((time.perf_counter() - tic) * 1000.0)
    return statistics.median(times)


def bench_chain(device: str, frames: int, warmup: int) -> list[dict[str, Any]]:
    """Tracker step alone and with the chains, per precision (bundled weights where they exist)."""
    from nighttrack.pipeline import RunSpec

    seq, box = frames_and_box(frames)
    chains = {
        "tracker step": {},
        "chain dce+cgd bundled (small-fast)": {"enhancer": "dce", "denoiser": "cgd"},
        "chain dce+cgd official": {
            "enhancer": "dce",
            "denoiser": "cgd",
            "denoiser_weights": "random",
            "denoiser_options": {"config": "official"},
        },
    }
    rows = []
    for precision in PRECISIONS:
        base = None
        for part, fields in chains.items():
            row: dict[str, Any] = {"part": part, "mode": "eager", "precision": precision}
            try:
                spec = RunSpec(tracker="siamrpnpp", variant="alex-narrow", device=device, precision=precision)
                tracker = spec.replace(**fields).build_tracker()
                row["ms"] = step_ms(tracker, seq, box, warmup, device)
                base = row["ms"] if part == "tracker step" else base
                if base and part != "tracker step":
                    row["vs_tracker"] = row["ms"] / base
            except Exception as exc:  # noqa: BLE001
                row["error"] = f"{type(exc).__name__}: {str(exc).splitlines()[0][:120]}"
            rows.append(row)
    return rows


def format_rows(rows: list[dict[str, Any]], reference: float | None) -> str:
    """The table: ms, fps, ratio to the eager fp32 CGD (for CGD rows) or to the tracker (chain rows)."""
    header = f"{'part':<30}{'mode':<10}{'precision':<11}{'ms':>9}{'fps':>9}{'ratio':>14}"
    lines = [header, "-" * len(header)]
    for r in rows:
        head = f"{r['part']:<30}{r['mode']:<10}{r['precision']:<11}"
        if "error" in r:
            lines.append(head + f"  failed: {r['error']}")
            continue
        if r["part"].startswith("CGD") and reference:
            ratio = f"{reference / r['ms']:>8.2f}x ref"
        elif "vs_tracker" in r:
            ratio = f"{r['vs_tracker']:>6.2f}x tracker"
        else:
            ratio = ""
        lines.append(head + f"{r['ms']:>9.3f}{1000.0 / r['ms']:>9.1f}{ratio:>14}")
    return "\n".join(lines)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--device", default="cuda")
    ap.add_argument("--runs", type=int, default=50)
    ap.add_argument("--warmup", type=int, default=10)
    ap.add_argument("--frames", type=int, default=60)
    ap.add_argument("--cgd-weights", default=None, help="official CGD weights (default: random)")
    ap.add_argument("--quick", action="store_true", help="few runs and frames (a smoke test)")
    ap.add_argument("--no-compile", action="store_true", help="eager rows only")
    ap.add_argument("--json", default=None)
    args = ap.parse_args()
    if torch.device(args.device).type == "cuda" and not torch.cuda.is_available():
        print("no CUDA device: this benchmark needs one (the CPU benchmark is `nighttrack bench`)")
        return 2
    if args.quick:
        args.runs, args.warmup, args.frames = 3, 2, 8
    from nighttrack.precision import cpu_info

    dev = torch.device(args.device)
    name = torch.cuda.get_device_name(dev) if dev.type == "cuda" else "none (CPU smoke run)"
    print(f"GPU: {name}; torch {torch.__version__}, CUDA {torch.version.cuda}")
    print(f"host CPU: {cpu_info().model}; medians of {args.runs} runs after {args.warmup}")
    rows = bench_cgd(args.device, args.runs, args.warmup, args.cgd_weights, not args.no_compile)
    ref = next((r.get("ms") for r in rows if r["mode"] == "eager" and r["precision"] == "fp32"), None)
    rows += bench_chain(args.device, args.frames, min(args.warmup, args.frames // 2))
    print(format_rows(rows, ref))
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"gpu": name, "rows": rows}, f, indent=2)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

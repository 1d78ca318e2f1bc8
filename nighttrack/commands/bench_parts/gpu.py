"""The chain on one CUDA device, per precision: the official CGD at 256 x 256 (eager, torch.compile,
CUDA graphs) against its eager fp32 network, and the SiamRPN++ tracker step with DCE++ and CGD against
the tracker step alone.

Times are host wall times with the device synchronised before and after each call (the timing helper
does so once CUDA is in use), medians of ``--repeats`` calls after ``--warmup`` untimed calls, the
variants of one table interleaved call by call:

* ``CGD official 256``: the official-size network (exact architecture; random weights unless
  ``--cgd-weights``: speed does not depend on them) on 1 x 3 x 256 x 256, channels-last, as ``eager``
  (the denoiser stage's network), ``compile`` (``torch.compile``, default mode) and ``graphs``
  (``torch.compile(mode="reduce-overhead")``: CUDA graphs, which remove the launch overhead of the
  many small kernels), in fp32, bf16 and fp16 (autocast); ms, fps and the median per-call ratio eager
  fp32 / variant (> 1: faster than the faithful reference). The paper reports 30 fps on an RTX 3060.
* ``tracker step``: SiamRPN++ alex-narrow ``track()`` on synthetic dark 640 x 360 frames with a moving
  bright square, ``--frames`` frames (one ``init``, then each frame once), per precision.
* ``chain dce+cgd``: the same with DCE++ and CGD (the bundled ``small-fast`` CGD, and the ``official``
  one with random weights), per precision; the ratio chain / tracker step.

A failing variant (no Triton for ``compile``, say) prints its one-line error in its row and the rest
goes on. It needs a CUDA device (the CPU's speeds: ``nighttrack bench`` and its other parts).

Usage::

    nighttrack bench --part gpu [--device cuda:0] [--repeats 50] [--warmup 10] [--frames 60] \\
        [--cgd-weights cgd.safetensors] [--no-compile] [--quick] [--json gpu.json]
"""

from __future__ import annotations

import argparse
import statistics
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

from nighttrack.errors import InputContractError

from . import add_common_arguments

if TYPE_CHECKING:
    import numpy as np

HELP = "CGD official 256 (eager, compile, CUDA graphs), the tracker step and the chain on CUDA, per precision"
#: None: the part needs a CUDA device, so the generic smoke test does not run it.
SMOKE = None

#: The rows' parts, in table order.
CGD_PART = "CGD official 256"
TRACKER_PART = "tracker step"
#: chain row -> the RunSpec fields added to the bare tracker's.
CHAINS: dict[str, dict[str, Any]] = {
    TRACKER_PART: {},
    "chain dce+cgd bundled (small-fast)": {"enhancer": "dce", "denoiser": "cgd"},
    "chain dce+cgd official": {
        "enhancer": "dce",
        "denoiser": "cgd",
        "denoiser_weights": "random",
        "denoiser_options": {"config": "official"},
    },
}
#: ``--quick``: repeats, warmup and frames of a smoke run.
QUICK = (3, 2, 8)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_common_arguments(parser, repeats=50, warmup=10, device="cuda")
    parser.add_argument(
        "--frames", type=int, default=60, help="frames of the tracker and chain rows (default 60)"
    )
    parser.add_argument("--cgd-weights", default=None, help="official CGD weights (default: random)")
    parser.add_argument("--no-compile", action="store_true", help="eager rows only")
    parser.add_argument(
        "--quick", action="store_true", help=f"a smoke run: --repeats {QUICK[0]} --warmup {QUICK[1]} "
        f"--frames {QUICK[2]}"
    )  # fmt: skip


def check_cuda(device: str) -> None:
    """A device that is not CUDA, or CUDA absent from this machine, is a one-line error."""
    import torch

    try:
        dev = torch.device(device)
    except (RuntimeError, TypeError) as exc:
        raise InputContractError(
            f"bench --part gpu: --device: expected cuda or cuda:N, got {device!r}"
        ) from exc
    if dev.type != "cuda" or not torch.cuda.is_available():
        raise InputContractError(
            f"bench --part gpu needs a CUDA device (--device {device}: "
            + ("CUDA is not available on this machine" if dev.type == "cuda" else "not a CUDA device")
            + "); the CPU's speeds: nighttrack bench, nighttrack bench --part NAME"
        )


def _error(exc: Exception) -> str:
    return f"{type(exc).__name__}: {(str(exc).splitlines() or [''])[0][:120]}"


def bench_cgd(
    device: str,
    repeats: int,
    warmup: int,
    weights: str | None = None,
    compiled: bool = True,
    size: int = 256,
    precisions: tuple[str, ...] | None = None,
) -> list[dict[str, Any]]:
    """CGD official on 1 x 3 x ``size`` x ``size``: eager / compile / graphs x each precision.

    Every variant is called once first (a failure becomes its row's ``error``); the others are timed
    interleaved. Rows: ``part``, ``mode``, ``precision``, ``ms`` (median) and ``vs_reference`` (median
    per-call ratio eager fp32 / this variant), or ``error``.
    """
    import torch

    from nighttrack.denoisers import build_denoiser
    from nighttrack.precision import DTYPE_NAMES, autocast
    from nighttrack.timing import interleaved_rounds_ms, median_ratio

    stage = build_denoiser("cgd", weights=weights or "random", config="official", precision="fp32")
    net = stage.net.to(device).eval()
    x = torch.rand(1, 3, size, size, device=device).contiguous(memory_format=torch.channels_last)
    variants: dict[str, Callable[[torch.Tensor], torch.Tensor]] = {"eager": net}
    if compiled:
        variants["compile"] = torch.compile(net)
    if compiled and torch.device(device).type == "cuda":  # CUDA graphs exist only there
        variants["graphs"] = torch.compile(net, mode="reduce-overhead")

    def call(fn: Callable[[torch.Tensor], torch.Tensor], precision: str) -> Callable[[], Any]:
        def run() -> Any:
            with torch.inference_mode(), autocast(device, precision):
                return fn(x)

        return run

    rows: dict[tuple[str, str], dict[str, Any]] = {}
    fns: dict[tuple[str, str], Callable[[], Any]] = {}
    for mode, net_fn in variants.items():
        for precision in precisions or tuple(DTYPE_NAMES):
            key = (mode, precision)
            rows[key] = {"part": CGD_PART, "mode": mode, "precision": precision}
            fn = call(net_fn, precision)
            try:
                fn()  # compiles a compiled variant; a missing backend fails here, not in the timing
            except Exception as exc:  # noqa: BLE001 - a missing backend must not stop the table
                rows[key]["error"] = _error(exc)
                continue
            fns[key] = fn
    rounds = interleaved_rounds_ms(fns, repeats, warmup)
    reference = rounds.get(("eager", "fp32"))
    for key, times in rounds.items():
        rows[key]["ms"] = statistics.median(t[0] for t in times)
        if reference is not None:
            rows[key]["vs_reference"] = median_ratio(reference, times)
    return list(rows.values())


def frames_and_box(n: int = 40) -> tuple[list[np.ndarray], tuple[float, float, float, float]]:
    """``n`` synthetic dark 640 x 360 BGR uint8 frames with a bright 60 x 60 square moving 3 px per frame
    to the right, and its first box (x, y, w, h pixels)."""
    import numpy as np

    rng = np.random.default_rng(0)
    frames = []
    for i in range(n):
        f = rng.integers(0, 40, (360, 640, 3), dtype=np.uint8)
        x0 = 200 + 3 * i
        f[150:210, x0 : x0 + 60] = 180
        frames.append(f)
    return frames, (200.0, 150.0, 60.0, 60.0)


def bench_chain(
    device: str,
    frames: int,
    warmup: int,
    precisions: tuple[str, ...] | None = None,
    chains: dict[str, dict[str, Any]] | None = None,
) -> list[dict[str, Any]]:
    """The tracker step alone and with the chains, per precision: one ``init`` on frame 0, then each of
    the next ``frames - 1`` frames tracked once, the first ``warmup`` untimed, the rows of one precision
    interleaved frame by frame. Rows: ``part``, ``mode``, ``precision``, ``ms`` (median ms per
    ``track``) and ``vs_tracker`` (median per-frame ratio chain / tracker step), or ``error``."""
    from nighttrack.pipeline import RunSpec
    from nighttrack.precision import DTYPE_NAMES
    from nighttrack.timing import interleaved_rounds_ms, median_ratio

    seq, box = frames_and_box(max(2, frames))
    warmup = min(warmup, (len(seq) - 1) // 2)
    repeats = max(1, len(seq) - 1 - warmup)
    rows = []
    for precision in precisions or tuple(DTYPE_NAMES):
        own: dict[str, dict[str, Any]] = {}
        fns: dict[str, Callable[[], Any]] = {}
        for part, fields in (chains or CHAINS).items():
            own[part] = {"part": part, "mode": "eager", "precision": precision}
            try:
                spec = RunSpec(tracker="siamrpnpp", variant="alex-narrow", device=device, precision=precision)
                tracker = spec.replace(**fields).build_tracker()
                tracker.init(seq[0], box)
            except Exception as exc:  # noqa: BLE001 - one failing row must not stop the table
                own[part]["error"] = _error(exc)
                continue
            frame_iter = iter(seq[1:])
            fns[part] = lambda t=tracker, it=frame_iter: t.track(next(it))
        rounds = interleaved_rounds_ms(fns, repeats, warmup)
        base = rounds.get(TRACKER_PART)
        for part, times in rounds.items():
            own[part]["ms"] = statistics.median(t[0] for t in times)
            if base is not None and part != TRACKER_PART:
                own[part]["vs_tracker"] = median_ratio(times, base)
        rows += own.values()
    return rows


def format_rows(rows: list[dict[str, Any]]) -> str:
    """The table: ms, fps and the ratio to the eager fp32 CGD (CGD rows) or to the tracker (chain rows)."""
    header = f"{'part':<36}{'mode':<10}{'precision':<11}{'ms':>9}{'fps':>9}{'ratio':>16}"
    lines = [header, "-" * len(header)]
    for r in rows:
        head = f"{r['part']:<36}{r['mode']:<10}{r['precision']:<11}"
        if "error" in r:
            lines.append(head + f"  failed: {r['error']}")
            continue
        if "vs_reference" in r:
            ratio = f"{r['vs_reference']:.2f}x ref"
        elif "vs_tracker" in r:
            ratio = f"{r['vs_tracker']:.2f}x tracker"
        else:
            ratio = ""
        lines.append(head + f"{r['ms']:>9.3f}{1000.0 / max(r['ms'], 1e-9):>9.1f}{ratio:>16}")
    return "\n".join(lines)


def run(args: argparse.Namespace) -> dict[str, Any]:
    import torch

    check_cuda(args.device)
    device = torch.device(args.device)
    if device.index is not None:  # the timing helper synchronises the current device
        torch.cuda.set_device(device)
    if args.quick:
        args.repeats, args.warmup, args.frames = QUICK
    print(
        f"torch {torch.__version__}, CUDA {torch.version.cuda}; medians of {args.repeats} calls after "
        f"{args.warmup}; host wall times, the device synchronised around each call"
    )
    rows = bench_cgd(args.device, args.repeats, args.warmup, args.cgd_weights, not args.no_compile)
    rows += bench_chain(args.device, args.frames, args.warmup)
    print(format_rows(rows))
    return {
        "gpu": torch.cuda.get_device_name(device),
        "torch": torch.__version__,
        "cuda": torch.version.cuda,
        "repeats": args.repeats,
        "warmup": args.warmup,
        "frames": args.frames,
        "rows": rows,
    }

"""The CGDenoiser stage against a faithful eager fp32 reference of the official pipeline, in one process.

For each crop size (127, 255, 287, 256 by default) it times, as medians over ``--repeats`` calls after
``--warmup`` calls (the calls of all pipelines interleaved, round by round), one 1 x 3 x S x S frame
through:

* ``reference``: the official pipeline done the plain way: pad to a multiple of 8, resize to 256,
  ``nighttrack.denoisers.eager.reference_forward`` (NCHW fp32, unfused attention, MKCR as 20 convs),
  resize back, clamp, crop; official configuration, no DPE (as the official inference);
* our stage (``build_denoiser('cgd', ...)``) for each configuration x resolution x precision asked for,
  with the same weights; with ``--compile`` / ``--compile-net`` also each with ``compile="kernels"``
  (``+kernels`` rows: LayerNorm and the attention map compiled) / ``compile="network"`` (``+network``
  rows: the whole network compiled with frozen weights); compilation happens in the warm-up;

and prints ms per frame and the ratio reference / ours (the median of the per-round ratios). Before the
table it gives the machine's measured GEMM rate (``torch.mm`` of two 1024 x 1024 matrices, median of 7, in
fp32 and, on CPUs with native bf16, bf16); at 256 x 256 each official-configuration row also gives the
GFLOP/s it reaches (the network's FLOPs counted by ``torch.utils.flop_counter`` on the reference, 60.6
GFLOP) and that as a fraction of the GEMM rate of its precision: the limit no mode of a network that is
mostly matrix products can pass. It also checks the outputs: max |ours fp32 - reference| (the parity
bound is 1e-5) and the PSNR of the bf16 output against the fp32 output (dB). With ``--data`` (a pairs
folder) it reports the PSNR against the clean images of fp32 and bf16 for the bundled small weights,
whose difference is the bf16 quality cost (and, with ``--compile``, of bf16 with compiled kernels).

With ``--onnx`` the official stage also runs with its network in ONNX Runtime: ``ort-fp32`` (the exported
file) and ``ort-int8`` (its static QDQ quantization, per-channel int8 weights, uint8 activations,
calibrated on ``--calib`` random crops); their rows give the PSNR against our fp32 output and, at 256, the
fraction of the fp32 GEMM rate (``ort-fp32``) or of the int8 GEMM rate (``ort-int8``: ORT's
``MatMulInteger``, uint8 x int8 -> int32, 1024 x 1024, counted as 2 n^3 integer ops).

JSON: ``gemm`` (rate per precision), ``network_gflop``, ``rows`` (size, stage, ms, ratio, and
``max_abs_diff`` / ``psnr_vs_fp32_db`` / ``gflops`` / ``gemm_fraction`` where the table gives them) and,
with ``--data``, ``quality``.

Usage: ``nighttrack bench --part denoisers [--repeats 5] [--sizes 127,255,287,256]
[--weights OFFICIAL.pth] [--data PAIRS] [--compile] [--compile-net] [--onnx] [--json out.json]``
"""

from __future__ import annotations

import argparse
from typing import Any

from . import add_common_arguments

HELP = "the CGD stage against the eager fp32 official pipeline, GEMM rates, --onnx int8, --data PSNR"
SMOKE = [
    "--sizes",
    "40",
    "--stages",
    "small:native",
    "--precisions",
    "fp32",
    "--repeats",
    "1",
    "--warmup",
    "0",
]
#: max |our official fp32 stage - the eager reference| allowed (outputs in [0, 1]; the parity tests' bound).
PARITY_BOUND = 1e-5


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_common_arguments(parser, repeats=5, warmup=1)
    parser.add_argument("--sizes", default="127,255,287,256", help="crop sizes, comma-separated")
    parser.add_argument(
        "--weights", default="random", help="official-configuration weights (default: random init)"
    )
    parser.add_argument(
        "--stages",
        default="official:official,official:native,small:native",
        help="configuration:resolution pairs, comma-separated",
    )
    parser.add_argument("--precisions", default="fp32,bf16", help="precisions, comma-separated")
    parser.add_argument(
        "--data", default=None, help="pairs folder for the bf16-vs-fp32 PSNR check (val split)"
    )
    parser.add_argument(
        "--compile", action="store_true", help="also time the stages with compiled block kernels"
    )
    parser.add_argument(
        "--compile-net",
        action="store_true",
        help="also time the stages with compile='network' (frozen whole network; ~45 s to build)",
    )
    parser.add_argument(
        "--onnx",
        action="store_true",
        help="also the official stage with its network in ONNX Runtime, fp32 and int8 (QDQ, per-channel; "
        "needs onnx and onnxruntime), and the int8 GEMM rate",
    )
    parser.add_argument("--calib", type=int, default=8, help="with --onnx: int8 calibration crops")
    parser.add_argument("--seed", type=int, default=0, help="seed of the random weights (default 0)")


def gemm_gflops(dtype: Any = None, n: int = 1024, repeats: int = 7) -> float:
    """The machine's matrix-product rate: ``2 n^3`` flop of ``torch.mm`` on two n x n matrices of ``dtype``
    (default fp32), per second, median of ``repeats`` after two warm-up calls (GFLOP/s, at the current
    torch thread count)."""
    import torch

    from nighttrack.timing import median_ms

    dtype = torch.float32 if dtype is None else dtype
    a = torch.rand(n, n).to(dtype)
    b = torch.rand(n, n).to(dtype)
    return 2 * n**3 / (median_ms(lambda: torch.mm(a, b), repeats, warmup=2) / 1e3) / 1e9


def int8_gemm_gops(n: int = 1024, repeats: int = 7) -> float:
    """The machine's int8 matrix-product rate: ``2 n^3`` integer ops of ONNX Runtime's ``MatMulInteger``
    (uint8 x int8 -> int32, the kernel of its QDQ convolutions and matrix products) on n x n matrices, per
    second, median of ``repeats`` after two warm-up calls (GOP/s, one ORT thread per torch thread)."""
    import tempfile
    from pathlib import Path

    import numpy as np
    import onnx
    import torch
    from onnx import TensorProto, helper

    from nighttrack.onnx_common import session
    from nighttrack.timing import median_ms

    graph = helper.make_graph(
        [helper.make_node("MatMulInteger", ["a", "b"], ["c"])],
        "int8_gemm",
        [
            helper.make_tensor_value_info("a", TensorProto.UINT8, [n, n]),
            helper.make_tensor_value_info("b", TensorProto.INT8, [n, n]),
        ],
        [helper.make_tensor_value_info("c", TensorProto.INT32, [n, n])],
    )
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 13)])
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "gemm.onnx"
        onnx.save(model, str(path))
        sess = session(path, torch.get_num_threads())
    rng = np.random.default_rng(0)
    feeds = {
        "a": rng.integers(0, 255, (n, n), dtype=np.uint8),
        "b": rng.integers(-127, 127, (n, n), dtype=np.int8),
    }
    return 2 * n**3 / (median_ms(lambda: sess.run(None, feeds), repeats, warmup=2) / 1e3) / 1e9


def onnx_stages(stage: Any, calib: int, seed: int, folder: Any) -> dict[str, Any]:
    """The official-resolution CGD stage with its network run by ONNX Runtime: ``ort-fp32`` (the exported
    file) and ``ort-int8`` (its QDQ per-channel copy, calibrated on ``calib`` random crops of night-like
    brightness): copies of ``stage``, the network at its fixed 256 x 256, the files in ``folder``."""
    import copy

    import torch

    from nighttrack.onnx_common import Network, to_numpy
    from nighttrack.onnx_export import export_network
    from nighttrack.onnx_quantize import quantize_file
    from nighttrack.ort_runtime import OrtNetwork, attach_stage

    gen = torch.Generator().manual_seed(seed)
    x = torch.rand(1, 3, 256, 256, generator=gen)
    net = Network("denoiser", "cgd", stage.net, "forward")
    net.calls.append((x,))
    entry = export_network(net, folder, 18, dynamic=False)
    f = entry["files"][0]
    samples = [[to_numpy(torch.rand(1, 3, 256, 256, generator=gen) * 0.5)] for _ in range(calib)]
    int8 = f["file"].replace(".onnx", ".int8.onnx")
    quantize_file(folder / f["file"], folder / int8, ["image"], samples)
    entry["int8"] = {"files": [{"file": int8, "source": f["file"]}]}
    out = {}
    for precision in ("fp32", "int8"):
        s = copy.deepcopy(stage)
        attach_stage(s, OrtNetwork(entry, folder, threads=torch.get_num_threads(), precision=precision))
        out[f"ort-{precision}"] = s
    return out


def _psnr(a: Any, b: Any) -> float:
    """PSNR in dB of two images in [0, 1] (inf when equal)."""
    import math

    mse = float(((a.float() - b.float()) ** 2).mean())
    return float("inf") if mse == 0 else 10 * math.log10(1.0 / mse)


def _int_list(text: str, option: str) -> list[int]:
    from nighttrack.errors import InputContractError

    try:
        values = [int(s) for s in text.split(",")]
    except ValueError:
        raise InputContractError(f"bench --part denoisers: {option} takes integers, got {text!r}") from None
    if any(v < 1 for v in values):
        raise InputContractError(f"bench --part denoisers: {option} must be positive, got {text!r}")
    return values


def run(args: argparse.Namespace) -> dict[str, Any]:
    import statistics
    import tempfile
    from pathlib import Path

    import torch
    from torch.utils.flop_counter import FlopCounterMode

    from nighttrack.denoisers import build_denoiser
    from nighttrack.denoisers.eager import reference_forward
    from nighttrack.denoisers.stage import OFFICIAL_SIZE, official_pad_size, resize
    from nighttrack.errors import InputContractError
    from nighttrack.precision import cpu_info
    from nighttrack.stage import pad_to_multiple
    from nighttrack.timing import interleaved_rounds_ms, median_ratio

    sizes = _int_list(args.sizes, "--sizes")
    specs = []
    for spec in args.stages.split(","):
        if spec.count(":") != 1:
            raise InputContractError(
                f"bench --part denoisers: --stages takes configuration:resolution pairs, got {spec!r}"
            )
        specs.append(tuple(spec.split(":")))

    torch.manual_seed(args.seed)
    official = build_denoiser("cgd", weights=args.weights, config="official", resolution="official")
    state = {k: v.contiguous() for k, v in official.net.state_dict().items()}
    cfg = official.net.config

    def reference(x: torch.Tensor) -> torch.Tensor:
        h, w = x.shape[2:]
        ph, pw = official_pad_size(h), official_pad_size(w)
        y = resize(pad_to_multiple(x, 8)[0], 256, 256)  # to (ph, pw), the multiples of 8
        z_x, z_k = torch.zeros(1, 48, 64, 64), torch.zeros(1, 60, 3, 3)
        out = resize(reference_forward(state, cfg, y, z_x, z_k), ph, pw)
        return out[:, :, :h, :w].clamp(0, 1)

    stages: dict[str, Any] = {}
    shared: dict[str, dict[str, torch.Tensor]] = {"official": state}  # one set of weights per configuration

    def make(config: str, resolution: str, precision: str, compile: str = "none") -> Any:
        weights = args.weights if config == "official" else None
        options = dict(config=config, resolution=resolution, precision=precision, compile=compile)
        try:
            stage = build_denoiser("cgd", weights=weights, **options)
        except Exception as exc:  # bundled weights missing: random init of the same configuration
            print(f"note: {config}: {type(exc).__name__}; using random weights")
            stage = build_denoiser("cgd", weights="random", **options)
        if config in shared:  # the same weights in every stage of a configuration
            stage.net.load_state_dict(shared[config])
        else:
            shared[config] = {k: v.clone() for k, v in stage.net.state_dict().items()}
        stage.check_inputs = False
        return stage.eval()

    for config, resolution in specs:
        for precision in args.precisions.split(","):
            stages[f"{config}/{resolution}/{precision}"] = make(config, resolution, precision)
            for mode in (["kernels"] if args.compile else []) + (["network"] if args.compile_net else []):
                stages[f"{config}/{resolution}/{precision}+{mode}"] = make(
                    config, resolution, precision, mode
                )

    onnx_folder = tempfile.TemporaryDirectory(prefix="bench-cgd-onnx.") if args.onnx else None
    if onnx_folder is not None:
        base = stages.get("official/official/fp32") or make("official", "official", "fp32")
        for mode, stage in onnx_stages(base, args.calib, args.seed, Path(onnx_folder.name)).items():
            stages[f"official/official/{mode}"] = stage

    peaks = {"fp32": gemm_gflops(torch.float32)}
    if cpu_info().native_bf16:
        peaks["bf16"] = gemm_gflops(torch.bfloat16)
    if args.onnx:
        peaks["int8"] = int8_gemm_gops()
        peaks["ort-fp32"] = peaks["fp32"]
        peaks["ort-int8"] = peaks["int8"]
    print(
        "GEMM "
        + ", ".join(f"{p} {g:.1f} GFLOP/s" for p, g in peaks.items() if not p.startswith("ort-"))
        + " (torch.mm 1024 x 1024, median of 7"
        + ("; int8: ORT MatMulInteger uint8 x int8, GOP/s)" if args.onnx else ")")
    )
    with torch.inference_mode(), FlopCounterMode(display=False) as counter:
        reference(torch.rand(1, 3, OFFICIAL_SIZE, OFFICIAL_SIZE))
    gflop = counter.get_total_flops() / 1e9
    print(f"official network at {OFFICIAL_SIZE} x {OFFICIAL_SIZE}: {gflop:.1f} GFLOP per frame")

    def rate(name: str, ms: float, size: int, row: dict[str, Any]) -> str:
        """GFLOP/s and the fraction of the GEMM rate of the row's precision (official rows at 256)."""
        precision = name.split("/")[-1].split("+")[0]
        if size != OFFICIAL_SIZE or not name.startswith("official") or precision not in peaks:
            return ""
        achieved = gflop / (ms / 1000.0)
        row.update(gflops=achieved, gemm_fraction=achieved / peaks[precision])
        return f"  {achieved:.1f} GFLOP/s = {achieved / peaks[precision]:.0%} of the {precision} GEMM rate"

    outs: dict[str, torch.Tensor] = {}  # the last timed call's output of each pipeline, checked after

    def call(name: str, f: Any, x: torch.Tensor) -> None:
        outs[name] = f(x)

    rows: list[dict[str, Any]] = []
    header = f"{'size':>5}  {'stage':<32} {'ms/frame':>10} {'x ref':>7}  check"
    print(header)
    print("-" * len(header))
    with torch.inference_mode():
        for size in sizes:
            x = torch.rand(1, 3, size, size, generator=torch.Generator().manual_seed(size))
            outs.clear()
            fns = {
                n: (lambda n=n, f=f, x=x: call(n, f, x))
                for n, f in {"reference": reference, **stages}.items()
            }
            rounds = interleaved_rounds_ms(fns, args.repeats, args.warmup)
            ms_all = {n: statistics.median(r[0] for r in rs) for n, rs in rounds.items()}
            ref_ms = ms_all["reference"]
            ref_out = outs["reference"]
            row = {"size": size, "stage": "reference", "ms": ref_ms, "ratio": 1.0}
            print(
                f"{size:>5}  {'reference (eager fp32, official)':<32} {ref_ms:10.3f} {1.0:7.3f}"
                + rate("official/fp32", ref_ms, size, row)
            )
            rows.append(row)
            fp32_out = {}
            for name in stages:
                ms = ms_all[name]
                ratio = median_ratio(rounds["reference"], rounds[name])
                row = {"size": size, "stage": name, "ms": ms, "ratio": ratio}
                out = outs[name]
                config, resolution, precision = name.split("/")
                key = f"{config}/{resolution}"
                check = ""
                if precision == "fp32":
                    fp32_out[key] = out
                    if name == "official/official/fp32":
                        row["max_abs_diff"] = float((out - ref_out).abs().max())
                        check = f"max|d| vs ref {row['max_abs_diff']:.2e}"
                elif key in fp32_out:
                    row["psnr_vs_fp32_db"] = _psnr(out, fp32_out[key])
                    check = f"PSNR vs fp32 {row['psnr_vs_fp32_db']:.2f} dB"
                print(f"{size:>5}  {name:<32} {ms:10.3f} {ratio:7.3f}  {check}{rate(name, ms, size, row)}")
                rows.append(row)
    if onnx_folder is not None:
        onnx_folder.cleanup()
    result: dict[str, Any] = {"gemm": peaks, "network_gflop": gflop, "rows": rows}
    if args.data:
        from nighttrack.denoisers.evaluate import load_split, score

        images = load_split(args.data, "val")
        runs = [("fp32", "none"), ("bf16", "none")]
        runs += [("bf16", m) for m, on in (("kernels", args.compile), ("network", args.compile_net)) if on]
        quality = []
        for precision, mode in runs:
            stage = build_denoiser("cgd", precision=precision, compile=mode).eval()
            scored = score(f"cgd bundled {precision} compile={mode}", stage, images)
            print(
                f"{scored.name}: PSNR {scored.psnr:.3f} dB, SSIM {scored.ssim:.3f} "
                f"on {scored.images} val pairs"
            )
            quality.append(
                {"precision": precision, "compile": mode, "psnr": scored.psnr, "ssim": scored.ssim,
                 "images": scored.images}
            )  # fmt: skip
        result["quality"] = quality
    return result

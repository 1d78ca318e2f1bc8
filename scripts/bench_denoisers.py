"""Speed of the CGDenoiser stage against a faithful eager fp32 reference, in the same process.

For each crop size (127, 255, 287, 256 by default) it times, as medians over ``--runs`` calls after a
warm-up (the calls of all pipelines interleaved, round by round), one 1 x 3 x S x S frame through:

* ``reference``: the official pipeline done the plain way: pad to a multiple of 8, resize to 256,
  ``nighttrack.denoisers.eager.reference_forward`` (NCHW fp32, unfused attention, MKCR as 20 convs),
  resize back, clamp, crop; official configuration, no DPE (as the official inference);
* our stage (``build_denoiser('cgd', ...)``) for each configuration x resolution x precision asked for,
  with the same weights; with ``--compile`` / ``--compile-net`` also each with ``compile="kernels"``
  (``+kernels`` rows: LayerNorm and the attention map compiled) / ``compile="network"`` (``+network``
  rows: the whole network compiled with frozen weights); compilation happens in the warm-up;

and prints ms per frame and the ratio reference / ours. The header names the CPU (model, capability,
threads) and the machine's measured GEMM rate (``torch.mm`` of two 1024 x 1024 matrices, median of 7, in
fp32 and, on CPUs with native bf16, bf16); at 256 x 256 each official-configuration row also gives the
GFLOP/s it reaches (the network's FLOPs counted by ``torch.utils.flop_counter`` on the reference, 60.6
GFLOP) and that as a fraction of the GEMM rate of its precision: the limit no mode of a network that is
mostly matrix products can pass. It also checks the outputs: max |ours fp32 -
reference| and the PSNR of the bf16 output against the fp32 output (dB). With ``--data`` (a pairs folder)
it reports the PSNR against the clean images of fp32 and bf16 for the bundled small weights, whose
difference is the bf16 quality cost (and, with ``--compile``, of bf16 with compiled kernels).

With ``--onnx`` the official stage also runs with its network in ONNX Runtime: ``ort-fp32`` (the exported
file) and ``ort-int8`` (its static QDQ quantization, per-channel int8 weights, uint8 activations,
calibrated on ``--calib`` random crops); their rows give the PSNR against our fp32 output and, at 256, the
fraction of the fp32 GEMM rate (``ort-fp32``) or of the int8 GEMM rate (``ort-int8``: ORT's
``MatMulInteger``, uint8 x int8 -> int32, 1024 x 1024, counted as 2 n^3 integer ops).

Usage: ``.venv/bin/python scripts/bench_denoisers.py [--runs 5] [--sizes 127,255,287,256]
[--weights OFFICIAL.pth] [--data PAIRS] [--compile] [--compile-net] [--onnx]``
"""

from __future__ import annotations

import argparse

import torch

from nighttrack.timing import interleaved_ms, median_ms


def gemm_gflops(dtype: torch.dtype = torch.float32, n: int = 1024, runs: int = 7) -> float:
    """The machine's matrix-product rate: ``2 n^3`` flop of ``torch.mm`` on two n x n matrices of ``dtype``,
    per second, median of ``runs`` after a warm-up (GFLOP/s, at the current torch thread count)."""
    a = torch.rand(n, n).to(dtype)
    b = torch.rand(n, n).to(dtype)
    return 2 * n**3 / (median_ms(lambda: torch.mm(a, b), runs, warmup=2) / 1e3) / 1e9


def int8_gemm_gops(n: int = 1024, runs: int = 7) -> float:
    """The machine's int8 matrix-product rate: ``2 n^3`` integer ops of ONNX Runtime's ``MatMulInteger``
    (uint8 x int8 -> int32, the kernel of its QDQ convolutions and matrix products) on n x n matrices, per
    second, median of ``runs`` after a warm-up (GOP/s, one ORT thread per torch thread)."""
    import numpy as np
    import onnx
    from onnx import TensorProto, helper

    from nighttrack.onnx_common import session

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
    import tempfile
    from pathlib import Path

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "gemm.onnx"
        onnx.save(model, str(path))
        sess = session(path, torch.get_num_threads())
    rng = np.random.default_rng(0)
    feeds = {
        "a": rng.integers(0, 255, (n, n), dtype=np.uint8),
        "b": rng.integers(-127, 127, (n, n), dtype=np.int8),
    }
    return 2 * n**3 / (median_ms(lambda: sess.run(None, feeds), runs, warmup=2) / 1e3) / 1e9


def onnx_stages(stage, calib: int, seed: int) -> dict:
    """The official-resolution CGD stage with its network run by ONNX Runtime: ``ort-fp32`` (the exported
    file) and ``ort-int8`` (its QDQ per-channel copy, calibrated on ``calib`` random crops of night-like
    brightness): copies of ``stage``, the network at its fixed 256 x 256."""
    import copy
    import tempfile
    from pathlib import Path

    from nighttrack.onnx_common import Network, to_numpy
    from nighttrack.onnx_export import export_network
    from nighttrack.onnx_quantize import quantize_file
    from nighttrack.ort_runtime import OrtNetwork, attach_stage

    folder = Path(tempfile.mkdtemp(prefix="bench-cgd-onnx."))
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


def _psnr(a: torch.Tensor, b: torch.Tensor) -> float:
    mse = float(((a.float() - b.float()) ** 2).mean())
    return float("inf") if mse == 0 else 10 * torch.log10(torch.tensor(1.0 / mse)).item()


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=5)
    parser.add_argument("--sizes", default="127,255,287,256")
    parser.add_argument(
        "--weights", default="random", help="official-configuration weights (default: random init)"
    )
    parser.add_argument("--stages", default="official:official,official:native,small:native")
    parser.add_argument("--precisions", default="fp32,bf16")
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
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)

    from nighttrack.denoisers import build_denoiser
    from nighttrack.denoisers.eager import reference_forward
    from nighttrack.denoisers.stage import OFFICIAL_SIZE, official_pad_size, resize
    from nighttrack.stage import pad_to_multiple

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

    stages = {}
    shared: dict[str, dict[str, torch.Tensor]] = {"official": state}  # one set of weights per configuration

    def make(config: str, resolution: str, precision: str, compile: str = "none"):
        weights = args.weights if config == "official" else None
        try:
            stage = build_denoiser(
                "cgd",
                weights=weights,
                config=config,
                resolution=resolution,
                precision=precision,
                compile=compile,
            )
        except Exception as exc:  # bundled weights missing: random init of the same configuration
            print(f"note: {config}: {type(exc).__name__}; using random weights")
            stage = build_denoiser(
                "cgd",
                weights="random",
                config=config,
                resolution=resolution,
                precision=precision,
                compile=compile,
            )
        if config in shared:  # the same weights in every stage of a configuration
            stage.net.load_state_dict(shared[config])
        else:
            shared[config] = {k: v.clone() for k, v in stage.net.state_dict().items()}
        stage.check_inputs = False
        return stage.eval()

    for spec in args.stages.split(","):
        config, resolution = spec.split(":")
        for precision in args.precisions.split(","):
            stages[f"{config}/{resolution}/{precision}"] = make(config, resolution, precision)
            for mode in (["kernels"] if args.compile else []) + (["network"] if args.compile_net else []):
                name = f"{config}/{resolution}/{precision}+{mode}"
                stages[name] = make(config, resolution, precision, mode)

    if args.onnx:
        base = stages.get("official/official/fp32") or make("official", "official", "fp32")
        for mode, stage in onnx_stages(base, args.calib, args.seed).items():
            stages[f"official/official/{mode}"] = stage

    from torch.utils.flop_counter import FlopCounterMode

    from nighttrack.precision import cpu_info

    info = cpu_info()
    peaks = {"fp32": gemm_gflops(torch.float32)}
    if info.native_bf16:
        peaks["bf16"] = gemm_gflops(torch.bfloat16)
    if args.onnx:
        peaks["int8"] = int8_gemm_gops()
        peaks["ort-fp32"] = peaks["fp32"]
        peaks["ort-int8"] = peaks["int8"]
    print(info.header(args.threads))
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

    def rate(name: str, ms: float, size: int) -> str:
        """GFLOP/s and the fraction of the GEMM rate of the row's precision (official rows at 256)."""
        precision = name.split("/")[-1].split("+")[0]
        if size != OFFICIAL_SIZE or not name.startswith("official") or precision not in peaks:
            return ""
        achieved = gflop / (ms / 1000.0)
        return f"  {achieved:.1f} GFLOP/s = {achieved / peaks[precision]:.0%} of the {precision} GEMM rate"

    header = f"{'size':>5}  {'stage':<32} {'ms/frame':>10} {'x ref':>7}  check"
    print(header)
    print("-" * len(header))
    with torch.inference_mode():
        for size in (int(s) for s in args.sizes.split(",")):
            x = torch.rand(1, 3, size, size, generator=torch.Generator().manual_seed(size))
            ms_all = interleaved_ms(
                {n: (lambda f=f, x=x: f(x)) for n, f in {"reference": reference, **stages}.items()}, args.runs
            )
            ref_ms = ms_all["reference"]
            ref_out = reference(x)
            print(
                f"{size:>5}  {'reference (eager fp32, official)':<32} {ref_ms:10.3f} {1.0:7.3f}"
                + rate("official/fp32", ref_ms, size)
            )
            fp32_out = {}
            for name, stage in stages.items():
                ms = ms_all[name]
                out = stage(x)
                config, resolution, precision = name.split("/")
                key = f"{config}/{resolution}"
                check = ""
                if precision.startswith("ort-"):
                    check = f"PSNR vs fp32 {_psnr(out, fp32_out[key]):.2f} dB" if key in fp32_out else ""
                elif precision == "fp32":
                    fp32_out[key] = out
                    if name == "official/official/fp32":
                        check = f"max|d| vs ref {float((out - ref_out).abs().max()):.2e}"
                elif key in fp32_out:
                    check = f"PSNR vs fp32 {_psnr(out, fp32_out[key]):.2f} dB"
                print(f"{size:>5}  {name:<32} {ms:10.3f} {ref_ms / ms:7.3f}  {check}{rate(name, ms, size)}")
    if args.data:
        from nighttrack.denoisers.evaluate import load_split, score

        images = load_split(args.data, "val")
        runs = [("fp32", "none"), ("bf16", "none")]
        runs += [("bf16", m) for m, on in (("kernels", args.compile), ("network", args.compile_net)) if on]
        for precision, mode in runs:
            stage = build_denoiser("cgd", precision=precision, compile=mode).eval()
            row = score(f"cgd bundled {precision} compile={mode}", stage, images)
            print(f"{row.name}: PSNR {row.psnr:.3f} dB, SSIM {row.ssim:.3f} on {row.images} val pairs")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

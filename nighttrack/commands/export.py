"""``nighttrack export``: every network of a chain to ONNX, checked against torch with ONNX Runtime.

One file per network (the enhancer's, the denoiser's, the tracker's template branch and its track
branch; static files carry their input size, ``--dynamic`` frees H and W where the network allows it)
and ``manifest.json`` (inputs, outputs, shapes, dtypes, the weights' sha256, the crop sizes, the max abs
difference ORT vs torch on a real frame's crops and on random inputs). Stages without a network, and
networks that cannot be exported, are named with their one-line reason. The folder runs the chain with
``--backend onnxruntime --onnx-dir DIR``. ``--quantize int8`` also writes an int8 copy of each file,
calibrated on the crops the chain sees on a SynthDark tuning split (``--calibration``; never a held-out
split), run with ``--precision int8``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from .chain_options import add_chain_arguments, run_spec

HELP = "export the chain's networks to ONNX (checked with ONNX Runtime against torch) with a manifest"
DESCRIPTION = __doc__.split("\n\n")[1].replace("\n", " ") if __doc__ else HELP


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_chain_arguments(parser, backend=False)
    parser.add_argument("--out", type=Path, required=True, metavar="DIR", help="export folder")
    parser.add_argument("--opset", type=int, default=None, help="ONNX opset (default 18)")
    parser.add_argument(
        "--dynamic", action="store_true", help="free H and W where the network allows it (one file each)"
    )
    parser.add_argument("--threads", type=int, default=1, help="torch threads (default 1)")
    q = parser.add_argument_group("int8 quantization")
    q.add_argument(
        "--quantize",
        choices=("none", "int8"),
        default="none",
        help="int8: also write <file>.int8.onnx beside each file (ONNX Runtime static quantization, QDQ, "
        "per-channel int8 weights), calibrated on --calibration; run with --precision int8",
    )
    q.add_argument(
        "--calibration",
        default=None,
        metavar="DIR",
        help="a SynthDark training, validation or tuning split (e.g. the tuning seed 406; never a "
        "held-out one): the crops the chain sees on its sequences calibrate the int8 ranges",
    )
    q.add_argument(
        "--calibration-crops",
        type=int,
        default=None,
        metavar="N",
        help="calibration crops per network and input size (default 32)",
    )
    q.add_argument(
        "--int8-networks",
        default=None,
        metavar="ROLES",
        help="comma-separated networks to quantize: enhancer, denoiser, template, track (default all); the "
        "others run their fp32 files",
    )
    q.add_argument(
        "--calibration-val",
        type=int,
        default=None,
        metavar="K",
        help="the last K sequences of --calibration are kept out of the calibration to measure each int8 "
        "file's PSNR against its fp32 file (default: a fifth, at least 1)",
    )


def run(args: argparse.Namespace) -> int:
    import torch

    from nighttrack.onnx_common import DEFAULT_OPSET, require_onnx
    from nighttrack.onnx_export import export_chain, format_manifest

    require_onnx("nighttrack export")
    torch.set_num_threads(max(1, args.threads))
    spec = run_spec(args, backend="torch", onnx_dir=None)
    calibration = calibration_data(args) if args.quantize == "int8" else None
    manifest = export_chain(
        spec,
        args.out,
        opset=args.opset or DEFAULT_OPSET,
        dynamic=args.dynamic,
        quantize=None if args.quantize == "none" else args.quantize,
        calibration=calibration,
    )
    print(format_manifest(manifest, args.out))
    hint = " (--precision int8: the int8 files)" if calibration is not None else ""
    print(
        f"wrote {args.out / 'manifest.json'}; run it with --backend onnxruntime --onnx-dir {args.out}{hint}"
    )
    return 0


def calibration_data(args: argparse.Namespace):
    """The :class:`~nighttrack.onnx_quantize.Calibration` of ``--calibration``: a SynthDark split whose
    role is training, validation or tuning (a held-out split, or a folder that is not a generated
    SynthDark split, is refused in one line); its last ``--calibration-val`` sequences are validation."""
    from nighttrack.benchmarks import load_benchmark
    from nighttrack.errors import InputContractError
    from nighttrack.onnx_quantize import DEFAULT_CROPS, Calibration
    from nighttrack.synthdark import require_split

    if args.calibration is None:
        raise InputContractError("--quantize int8 needs --calibration DIR (a SynthDark tuning split)")
    seed, role = require_split(args.calibration, ("training", "validation", "tuning"), "int8 calibration")
    bench = load_benchmark(args.calibration)
    seqs = list(bench.sequences)
    k = args.calibration_val if args.calibration_val is not None else max(1, len(seqs) // 5)
    if not 0 <= k < len(seqs):
        raise InputContractError(
            f"--calibration-val: expected 0 to {len(seqs) - 1} ({args.calibration} has {len(seqs)} "
            f"sequences), got {k}"
        )
    source = {"benchmark": str(args.calibration), "name": bench.name, "seed": seed, "split": role}
    crops = args.calibration_crops if args.calibration_crops is not None else DEFAULT_CROPS
    roles = (
        tuple(r.strip() for r in args.int8_networks.split(",") if r.strip()) if args.int8_networks else None
    )
    extra = {"roles": roles} if roles is not None else {}
    return Calibration(seqs[: len(seqs) - k], seqs[len(seqs) - k :], crops=crops, source=source, **extra)

"""``nighttrack export``: every network of a chain to ONNX, checked against torch with ONNX Runtime.

One file per network (the enhancer's, the denoiser's, the tracker's template branch and its track
branch; static files carry their input size, ``--dynamic`` frees H and W where the network allows it)
and ``manifest.json`` (inputs, outputs, shapes, dtypes, the weights' sha256, the crop sizes, the max abs
difference ORT vs torch on a real frame's crops and on random inputs). Stages without a network, and
networks that cannot be exported, are named with their one-line reason. The folder runs the chain with
``--backend onnxruntime --onnx-dir DIR``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from .chain_options import add_chain_arguments, run_spec

HELP = "export the chain's networks to ONNX (checked with ONNX Runtime against torch) with a manifest"
DESCRIPTION = __doc__.split("\n\n")[1].replace("\n", " ") if __doc__ else HELP


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_chain_arguments(parser)
    parser.add_argument("--out", type=Path, required=True, metavar="DIR", help="export folder")
    parser.add_argument("--opset", type=int, default=None, help="ONNX opset (default 18)")
    parser.add_argument(
        "--dynamic", action="store_true", help="free H and W where the network allows it (one file each)"
    )
    parser.add_argument("--threads", type=int, default=1, help="torch threads (default 1)")


def run(args: argparse.Namespace) -> int:
    import torch

    from nighttrack.onnx_common import DEFAULT_OPSET, require_onnx
    from nighttrack.onnx_export import export_chain, format_manifest

    require_onnx("nighttrack export")
    torch.set_num_threads(max(1, args.threads))
    spec = run_spec(args, backend="torch", onnx_dir=None)
    manifest = export_chain(spec, args.out, opset=args.opset or DEFAULT_OPSET, dynamic=args.dynamic)
    print(format_manifest(manifest, args.out))
    print(f"wrote {args.out / 'manifest.json'}; run it with --backend onnxruntime --onnx-dir {args.out}")
    return 0

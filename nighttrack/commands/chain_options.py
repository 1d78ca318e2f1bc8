"""Command-line options shared by ``eval``, ``ablate``, ``bench`` and ``track``: the run by names.

Not a command itself (it is not in the CLI's table); imports nothing heavy.
"""

from __future__ import annotations

import argparse
from typing import Any

from nighttrack.backends import BACKENDS
from nighttrack.errors import InputContractError
from nighttrack.precision import PRECISIONS


def parse_options(items: list[str] | None, flag: str) -> dict[str, Any]:
    """``["k=v", ...]`` -> ``{k: v}``; values are read as YAML scalars (``3``, ``0.5``, ``false``, ``mean``).

    Raises:
        InputContractError: an item without ``=`` (names the flag and the item).
    """
    import yaml

    out: dict[str, Any] = {}
    for item in items or []:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise InputContractError(f"{flag}: expected KEY=VALUE, got {item!r}")
        try:
            out[key.strip()] = yaml.safe_load(value) if value.strip() else ""
        except yaml.YAMLError:
            out[key.strip()] = value
    return out


def add_chain_arguments(
    parser: argparse.ArgumentParser, default_tracker: str = "siamrpnpp", backend: bool = True
) -> None:
    """The chain: tracker, enhancer, denoiser, their weights and options, order, device, precision and,
    with ``backend``, ``--backend`` and ``--onnx-dir`` (``export`` has no use for them)."""
    from nighttrack.modes import CHANNEL_ORDERS, DENOISE_CROPS, ORDERS

    from .names import names_help, variants_help

    g = parser.add_argument_group("chain")
    g.add_argument(
        "--tracker",
        default=default_tracker,
        help=f"tracker name: {names_help('tracker')} (default {default_tracker})",
    )
    g.add_argument(
        "--variant", default=None, help=f"tracker configuration ({variants_help()}); default: the tracker's"
    )
    g.add_argument("--enhancer", default="none", help=f"enhancer name: {names_help('enhancer')}")
    g.add_argument("--denoiser", default="none", help=f"denoiser name: {names_help('denoiser')}")
    g.add_argument("--tracker-weights", default=None, metavar="W", help="path or registered name")
    g.add_argument("--enhancer-weights", default=None, metavar="W", help="path or registered name")
    g.add_argument("--denoiser-weights", default=None, metavar="W", help="path or registered name")
    g.add_argument("--tracker-option", action="append", metavar="K=V", help="tracker hyperparameter")
    g.add_argument("--enhancer-option", action="append", metavar="K=V", help="enhancer option")
    g.add_argument(
        "--denoiser-option", action="append", metavar="K=V", help="denoiser option, e.g. latent=mean"
    )
    g.add_argument("--preset", default=None, help="tracker hyperparameter preset (default: the variant's)")
    g.add_argument(
        "--order",
        choices=ORDERS,
        default="paper",
        help="stage order: paper (enhance then denoise) or official (the official pipelines' orders)",
    )
    g.add_argument(
        "--channel-order",
        choices=CHANNEL_ORDERS,
        default="rgb",
        help="rgb (default) or bgr (official quirk: BGR crops fed to networks trained on RGB)",
    )
    g.add_argument(
        "--denoise-crops",
        choices=DENOISE_CROPS,
        default="both",
        help="which crops the denoiser runs on: both (default, the paper's chain), search (the template is "
        "only enhanced) or template",
    )
    g.add_argument("--device", default="cpu", help="cpu or cuda (default cpu)")
    g.add_argument(
        "--precision",
        choices=(*PRECISIONS, "int8"),
        default="auto",
        help="auto (default): bf16 only on CPUs with native bf16 (AMX, AVX-512 BF16) and on CUDA, fp32 on "
        "other CPUs, where bf16 is emulated and about 20x slower; or fp32, bf16, fp16; int8 with "
        "--backend onnxruntime --onnx-dir DIR of `nighttrack export --quantize int8`",
    )
    if not backend:
        return
    g.add_argument(
        "--backend",
        choices=tuple(BACKENDS),
        default="torch",
        help="torch (default) or onnxruntime: the networks run as ONNX Runtime sessions, exported into the "
        "cache on first use or read from --onnx-dir (pip install 'nighttrack[onnx]')",
    )
    g.add_argument(
        "--onnx-dir",
        default=None,
        metavar="DIR",
        help="with --backend onnxruntime: an export folder of `nighttrack export` for this chain",
    )


def run_spec(args: argparse.Namespace, **changes: Any):
    """The :class:`~nighttrack.pipeline.RunSpec` the parsed arguments describe."""
    from nighttrack.pipeline import RunSpec

    values = dict(
        tracker=args.tracker,
        variant=args.variant,
        enhancer=args.enhancer,
        denoiser=args.denoiser,
        tracker_weights=args.tracker_weights,
        enhancer_weights=args.enhancer_weights,
        denoiser_weights=args.denoiser_weights,
        tracker_options=parse_options(args.tracker_option, "--tracker-option"),
        enhancer_options=parse_options(args.enhancer_option, "--enhancer-option"),
        denoiser_options=parse_options(args.denoiser_option, "--denoiser-option"),
        preset=args.preset,
        order=args.order,
        channel_order=args.channel_order,
        denoise_crops=getattr(args, "denoise_crops", "both"),
        device=args.device,
        precision=args.precision,
        backend=getattr(args, "backend", "torch"),
        onnx_dir=getattr(args, "onnx_dir", None),
    )
    if values["onnx_dir"] is not None and values["backend"] == "torch":
        raise InputContractError("--onnx-dir: only with --backend onnxruntime")
    values.update(changes)
    return RunSpec(**values)


def add_benchmark_argument(parser: argparse.ArgumentParser) -> None:
    """``--benchmark PATH|NAME`` (default: SynthDark mini, generated on first use) and ``--skip-bad``."""
    parser.add_argument(
        "--benchmark",
        default=None,
        metavar="PATH|NAME",
        help="benchmark folder, JSON index or registered name (default: SynthDark mini, made on first use)",
    )
    parser.add_argument("--skip-bad", action="store_true", help="skip malformed sequences with a warning")


def load_pooled(first, sources: list[str], skip_bad: bool = False) -> list:
    """``first`` and the benchmarks ``--pool`` names, loaded: the benchmarks a pooled table covers.

    Raises:
        InputContractError: a benchmark given twice (by name).
    """
    from nighttrack.benchmarks import load_benchmark
    from nighttrack.errors import InputContractError

    benchmarks = [first] + [load_benchmark(source, skip_bad=skip_bad) for source in sources]
    names = [b.name for b in benchmarks]
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise InputContractError(f"--pool: benchmark {twice[0]} given twice (pool distinct benchmarks)")
    return benchmarks


def load_benchmark_arg(args: argparse.Namespace):
    """The benchmark that ``--benchmark`` names, or SynthDark mini (generated into the cache once)."""
    from nighttrack.benchmarks import load_benchmark

    source = args.benchmark
    if source is None:
        from nighttrack.synthdark import default_benchmark

        source = default_benchmark()
    return load_benchmark(source, skip_bad=getattr(args, "skip_bad", False))

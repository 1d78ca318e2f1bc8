"""``nighttrack bench --part NAME``: one part of the chain timed against a reference, in one process.

Each part is a row of :data:`PARTS` and a module beside this file with ``HELP`` (one line),
``add_arguments(parser)`` (its own options; :func:`add_common_arguments` gives the shared ones) and
``run(args) -> dict`` (prints its table and returns the measurements). Every part times through
:mod:`nighttrack.timing`, the one timing helper: medians of several calls after warm-up calls, the calls
of the candidates and of their reference interleaved round by round, so a load drifting on a shared
machine hits both alike; ratios are reference / candidate (> 1: the candidate is faster). The header
names the CPU (model, capability, threads) before any figure; ``--json`` writes the measurements and
that header atomically.
"""

from __future__ import annotations

import argparse
import importlib
from collections.abc import Sequence
from pathlib import Path
from types import ModuleType
from typing import Any

from nighttrack.errors import InputContractError, UnknownNameError

#: part name -> module under nighttrack.commands.bench_parts (the order of ``--part``'s help).
PARTS: dict[str, str] = {
    "trackers": "trackers",
    "enhancers": "enhancers",
    "denoisers": "denoisers",
    "cgd-cpu": "cgd_cpu",
    "precision-auto": "precision_auto",
    "ope": "ope",
    "synthdark": "synthdark",
    "runner": "runner",
    "allocator": "allocator",
    "gpu": "gpu",
}


def part_module(name: str) -> ModuleType:
    """The module of part ``name``; an unknown name is a one-line error listing the parts."""
    if name not in PARTS:
        raise UnknownNameError("bench part", name, PARTS)
    return importlib.import_module(f"{__name__}.{PARTS[name]}")


def parts_help() -> str:
    """``--part``'s help: every part with its one-line help."""
    rows = []
    for name in PARTS:
        try:
            rows.append(f"{name} ({part_module(name).HELP})")
        except ModuleNotFoundError:
            continue  # a part whose module is not part of this build
    return (
        "time one part against its reference instead of the chain: "
        + "; ".join(rows)
        + (". Its options follow it (nighttrack bench --part NAME --help)")
    )


def add_common_arguments(
    parser: argparse.ArgumentParser,
    repeats: int = 7,
    warmup: int = 1,
    threads: int = 1,
    device: bool | str = False,
    repeats_help: str = "timed rounds",
    warmup_help: str = "untimed calls first",
) -> None:
    """The options of every part: ``--repeats``, ``--warmup``, ``--threads``, ``--json`` (``--device``:
    ``device=True`` gives it the default ``cpu``, a string names another default, e.g. ``"cuda"``);
    ``repeats_help`` and ``warmup_help`` say what a round and a warm-up are in this part."""
    parser.add_argument("--repeats", type=int, default=repeats, help=f"{repeats_help} (default {repeats})")
    parser.add_argument("--warmup", type=int, default=warmup, help=f"{warmup_help} (default {warmup})")
    parser.add_argument(
        "--threads",
        type=int,
        default=threads,
        help=f"torch and OpenCV threads of this process (default {threads})",
    )
    parser.add_argument("--json", type=Path, default=None, help="write the measurements to this JSON file")
    if device:
        default = device if isinstance(device, str) else "cpu"
        parser.add_argument("--device", default=default, help=f"torch device (default {default})")


def part_parser(name: str) -> argparse.ArgumentParser:
    """The parser of part ``name``'s options (``prog`` is ``nighttrack bench --part NAME``)."""
    from nighttrack.cli import _plain_parser

    module = part_module(name)
    parser = argparse.ArgumentParser(
        prog=f"nighttrack bench --part {name}",
        description=module.__doc__.split("\n\n")[0].replace("\n", " ") if module.__doc__ else module.HELP,
        epilog=module.__doc__.split("\n\n", 1)[1] if module.__doc__ and "\n\n" in module.__doc__ else None,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    module.add_arguments(parser)
    _plain_parser(parser)
    return parser


def check_positive(args: argparse.Namespace, *names: str) -> None:
    """A count option below 1 (``--repeats 0``) is a one-line error naming it."""
    for name in names:
        value = getattr(args, name, None)
        if value is not None and value < 1:
            raise InputContractError(
                f"bench --part: --{name.replace('_', '-')} must be at least 1, got {value}"
            )


def run_part(name: str, argv: Sequence[str]) -> dict[str, Any]:
    """Parse ``argv`` with part ``name``'s parser, print the machine header, run it, write ``--json``."""
    from nighttrack.executors import set_threads
    from nighttrack.io import atomic_write_json

    module = part_module(name)
    args = part_parser(name).parse_args(list(argv))
    check_positive(args, "repeats", "threads")
    if getattr(args, "warmup", 0) < 0:
        raise InputContractError(f"bench --part: --warmup must be at least 0, got {args.warmup}")
    set_threads(args.threads)
    machine = machine_info(getattr(args, "device", "cpu"))
    print(machine_header(machine))
    result = module.run(args)
    result = {"part": name, "machine": machine, **result}
    if args.json:
        atomic_write_json(args.json, result)
        print(f"wrote {args.json}")
    return result


def machine_info(device: str) -> dict[str, Any]:
    """The bench header's facts: CPU model, vendor, capability label (``AVX2``, ``AVX-512``, ``AMX``),
    torch's capability, native bf16, cores / logical CPUs, torch threads, and the GPU name on CUDA."""
    import torch

    from nighttrack.precision import cpu_info

    info = cpu_info()
    out: dict[str, Any] = {
        "cpu_model": info.model,
        "vendor": info.vendor,
        "capability": info.label,
        "torch_capability": info.capability,
        "native_bf16": info.native_bf16,
        "cores": info.cores,
        "logical_cpus": info.threads,
        "torch_threads": torch.get_num_threads(),
    }
    if torch.device(device).type == "cuda" and torch.cuda.is_available():
        out["gpu"] = torch.cuda.get_device_name(torch.device(device))
    return out


def machine_header(machine: dict[str, Any]) -> str:
    """The CPU line every benchmark starts with (:meth:`nighttrack.precision.CPUInfo.header`), and the GPU
    on CUDA: the kind beside which every figure of a part reads."""
    from nighttrack.precision import cpu_info

    line = cpu_info().header(machine["torch_threads"])
    return line + (f"; GPU: {machine['gpu']}" if "gpu" in machine else "")

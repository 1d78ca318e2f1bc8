"""One home for numeric precision: the names, their dtypes, what the CPU can do, and ``auto``.

Precisions are ``auto`` (the default of every tracker, run and command), ``fp32``, ``bf16`` and ``fp16``.
:func:`resolve_precision` turns a requested name into the one that runs; a run resolves its own once
(:attr:`nighttrack.pipeline.RunSpec.resolved_precision`) and builds the tracker, the chain and every stage
with it, and :func:`autocast` is the one autocast context they open:

* ``auto`` on the CPU is ``bf16`` only where the CPU has bf16 matrix units (AMX, or AVX-512 BF16); it is
  ``fp32`` elsewhere, because on other CPUs bf16 is emulated and much slower than fp32 (about
  :data:`EMULATED_BF16_SLOWDOWN` times, measured on an AVX2-only AMD EPYC, see below).
* ``auto`` on CUDA is ``bf16`` where the GPU computes it natively (Ampere and later), else ``fp16``.
* An explicit ``bf16`` (or ``fp16``) on a CPU without native support still runs as asked; it logs one
  warning per process that it is emulated and slow.

CPU features are detected, never assumed: :func:`cpu_info` reads ``/proc/cpuinfo`` (Linux) and torch's
``torch.backends.cpu.get_cpu_capability()``, once per process (cached). Every function that depends on
the CPU takes an optional ``info`` argument and otherwise calls the module's :func:`cpu_info`, so a test
can monkeypatch ``nighttrack.precision.cpu_info`` with a fake :class:`CPUInfo` (see :func:`fake_cpu`).

:func:`precision_record` is the JSON-able record of a run's choice (requested, resolved, CPU capability)
that goes into ``manifest.json``.
"""

from __future__ import annotations

import functools
import logging
import os
import platform
from collections.abc import Iterable
from contextlib import AbstractContextManager, nullcontext
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

from .errors import InputContractError
from .modes import check_mode

if TYPE_CHECKING:  # torch is imported where it is used, so the CLI's option parsing stays light
    import torch

log = logging.getLogger(__name__)

Precision = Literal["auto", "fp32", "bf16", "fp16"]
#: Every precision name an inference component or command accepts (``auto`` first: the default).
PRECISIONS: tuple[str, ...] = ("auto", "fp32", "bf16", "fp16")
#: The torch dtype (by name) each concrete precision computes in (``auto`` has none until resolved);
#: ``DTYPES`` is the same as torch dtypes and :func:`torch_dtype` one of them.
DTYPE_NAMES: dict[str, str] = {"fp32": "float32", "bf16": "bfloat16", "fp16": "float16"}
#: How many times slower than fp32 an emulated bf16 network ran: ~20x for every network (enhancer,
#: denoiser, tracker) on a 2-core AMD EPYC with AVX2 and no AVX-512 / AMX. On Xeons with AMX,
#: bf16 ran ~5x *faster* than fp32. Quoted in the warning; not used in any computation.
EMULATED_BF16_SLOWDOWN = 20.0
#: The /proc/cpuinfo flags :class:`CPUInfo` keeps (those that decide bf16 / fp16 speed).
CPU_FLAGS = ("avx2", "avx512f", "avx512_bf16", "avx512_fp16", "amx_tile", "amx_bf16", "amx_fp16")

_CPUINFO = Path("/proc/cpuinfo")


@dataclass(frozen=True)
class CPUInfo:
    """What this machine's CPU can do, for choosing a precision.

    Attributes:
        model: model name (``/proc/cpuinfo`` ``model name``, else ``platform.processor()``).
        vendor: ``vendor_id`` (``GenuineIntel``, ``AuthenticAMD``) or ``""`` when unknown.
        capability: torch's ``get_cpu_capability()`` (``DEFAULT``, ``AVX2``, ``AVX512``, ...): the widest
            vector kernels torch's CPU build dispatches to on this machine.
        flags: the :data:`CPU_FLAGS` present in ``/proc/cpuinfo`` (empty when it cannot be read).
        cores: physical cores (``None`` when unknown).
        threads: logical CPUs (``os.cpu_count()``).
        machine: ``platform.machine()`` (``x86_64``, ``aarch64``).
    """

    model: str
    vendor: str = ""
    capability: str = "DEFAULT"
    flags: frozenset[str] = field(default_factory=frozenset)
    cores: int | None = None
    threads: int = 1
    machine: str = ""

    @property
    def has_amx(self) -> bool:
        """AMX bf16 tile units (Intel Sapphire Rapids and later)."""
        return "amx_bf16" in self.flags and "amx_tile" in self.flags

    @property
    def native_bf16(self) -> bool:
        """bf16 matrix products in hardware: AMX or AVX-512 BF16 (else bf16 is emulated, slow)."""
        return self.has_amx or "avx512_bf16" in self.flags

    @property
    def native_fp16(self) -> bool:
        """fp16 arithmetic in hardware: AMX-FP16 or AVX-512 FP16."""
        return "amx_fp16" in self.flags or "avx512_fp16" in self.flags

    @property
    def label(self) -> str:
        """The short capability name users compare: ``AMX``, ``AVX-512 BF16``, ``AVX-512``, ``AVX2``."""
        if self.has_amx:
            return "AMX"
        if "avx512_bf16" in self.flags:
            return "AVX-512 BF16"
        if "avx512f" in self.flags or self.capability.upper().startswith("AVX512"):
            return "AVX-512"
        if "avx2" in self.flags or self.capability.upper() == "AVX2":
            return "AVX2"
        return self.capability

    def header(self, threads: int | None = None) -> str:
        """The line a benchmark starts with, so that every speed figure names its CPU kind:
        ``CPU: AMD EPYC (AVX2, native bf16: no), 2 cores; torch 2.13.0+cpu, 1 torch thread``.

        Args:
            threads: torch threads the benchmark runs with (default: torch's current setting).
        """
        import torch

        threads = torch.get_num_threads() if threads is None else threads
        cores = f", {self.cores} cores" if self.cores else ""
        bf16 = "yes" if self.native_bf16 else "no"
        return (
            f"CPU: {self.model} ({self.label}, native bf16: {bf16}){cores}; torch {torch.__version__}, "
            f"{threads} torch thread{'s' if threads != 1 else ''}"
        )

    def as_dict(self) -> dict[str, Any]:
        """JSON-able: every field (flags sorted) plus ``label`` and ``native_bf16``."""
        return {
            "model": self.model,
            "vendor": self.vendor,
            "capability": self.capability,
            "label": self.label,
            "native_bf16": self.native_bf16,
            "flags": sorted(self.flags),
            "cores": self.cores,
            "threads": self.threads,
            "machine": self.machine,
        }


def torch_dtype(precision: str) -> torch.dtype:
    """The torch dtype of a concrete precision (``fp32``, ``bf16``, ``fp16``; resolve ``auto`` first).

    Raises:
        InputContractError: ``auto`` or an unknown name.
    """
    import torch

    check_precision(precision, allowed=DTYPE_NAMES)
    return getattr(torch, DTYPE_NAMES[precision])


def __getattr__(name: str) -> Any:  # ``DTYPES`` built on first use (imports torch)
    if name == "DTYPES":
        return {p: torch_dtype(p) for p in DTYPE_NAMES}
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def parse_cpuinfo(text: str) -> dict[str, Any]:
    """``model``, ``vendor``, ``flags`` (those of :data:`CPU_FLAGS`) and ``cores`` from /proc/cpuinfo text.

    ``cores`` counts distinct (physical id, core id) pairs; ``None`` when the file has no core ids.
    """
    model = vendor = ""
    flags: set[str] = set()
    cores: set[tuple[str, str]] = set()
    physical = core = ""
    for line in text.splitlines():
        key, sep, value = line.partition(":")
        if not sep:
            continue
        key, value = key.strip(), value.strip()
        if key == "model name" and not model:
            model = value
        elif key == "vendor_id" and not vendor:
            vendor = value
        elif key in ("flags", "Features"):  # x86 / arm
            flags.update(value.split())
        elif key == "physical id":
            physical = value
        elif key == "core id":
            core = value
            cores.add((physical, core))
    return {
        "model": model,
        "vendor": vendor,
        "flags": frozenset(flags & set(CPU_FLAGS)),
        "cores": len(cores) or None,
    }


@functools.lru_cache(maxsize=1)
def cpu_info() -> CPUInfo:
    """This machine's :class:`CPUInfo`, read once per process (monkeypatch this function in tests)."""
    parsed: dict[str, Any] = {"model": "", "vendor": "", "flags": frozenset(), "cores": None}
    try:
        parsed = parse_cpuinfo(_CPUINFO.read_text(encoding="utf-8", errors="replace"))
    except OSError:  # not Linux: no flags; torch's capability still says AVX2 / AVX512
        pass
    import torch

    try:
        capability = str(torch.backends.cpu.get_cpu_capability())
    except (AttributeError, RuntimeError):  # very old torch builds
        capability = "DEFAULT"
    return CPUInfo(
        model=parsed["model"] or platform.processor() or platform.machine() or "unknown",
        vendor=parsed["vendor"],
        capability=capability,
        flags=parsed["flags"],
        cores=parsed["cores"],
        threads=os.cpu_count() or 1,
        machine=platform.machine(),
    )


def fake_cpu(label: str = "AVX2", model: str | None = None) -> CPUInfo:
    """A :class:`CPUInfo` of a typical CPU of that ``label`` (``AVX2``, ``AVX-512``, ``AVX-512 BF16``,
    ``AMX``), for tests and docs: ``monkeypatch.setattr(nighttrack.precision, "cpu_info", lambda: ...)``.

    Raises:
        InputContractError: an unknown label (names the valid ones).
    """
    presets = {
        "AVX2": ("AMD EPYC (AVX2)", "AuthenticAMD", "AVX2", {"avx2"}),
        "AVX-512": ("Intel Xeon (AVX-512)", "GenuineIntel", "AVX512", {"avx2", "avx512f"}),
        "AVX-512 BF16": ("AMD EPYC (Zen 4)", "AuthenticAMD", "AVX512", {"avx2", "avx512f", "avx512_bf16"}),
        "AMX": (
            "Intel Xeon (Sapphire Rapids)",
            "GenuineIntel",
            "AVX512",
            {"avx2", "avx512f", "avx512_bf16", "avx512_fp16", "amx_tile", "amx_bf16"},
        ),
    }
    check_mode("fake_cpu label", label, presets)
    name, vendor, capability, flags = presets[label]
    return CPUInfo(model or name, vendor, capability, frozenset(flags), 2, 2, "x86_64")


def has_native_bf16(info: CPUInfo | None = None) -> bool:
    """True only with AMX or AVX-512 BF16 (``info``: default this machine's :func:`cpu_info`)."""
    return (info or cpu_info()).native_bf16


def check_precision(precision: str, option: str = "precision", allowed: Iterable[str] = PRECISIONS) -> str:
    """``precision`` when it is one of ``allowed`` (:func:`nighttrack.modes.check_mode` for precisions).

    Raises:
        InputContractError: another value (names ``option`` and the allowed values).
    """
    return check_mode(option, precision, allowed)


# Keys already logged in this process: the auto choice (INFO) and the emulation warning, once each.
_logged: set[tuple[str, ...]] = set()


def reset_logged() -> None:
    """Forget which choices and warnings were logged (tests; a new process starts empty)."""
    _logged.clear()


def _once(key: tuple[str, ...], level: int, msg: str, *args: Any) -> None:
    if key not in _logged:
        _logged.add(key)
        log.log(level, msg, *args)


def _cuda_native_bf16() -> bool:
    import torch

    if not torch.cuda.is_available():
        return False
    try:
        # including_emulation=False: pre-Ampere GPUs "support" bf16 only by emulation, slower than fp16.
        return bool(torch.cuda.is_bf16_supported(including_emulation=False))
    except TypeError:  # torch without the argument
        return bool(torch.cuda.is_bf16_supported())


def resolve_precision(requested: str, device: str | torch.device = "cpu", info: CPUInfo | None = None) -> str:
    """The precision that runs (``fp32``, ``bf16`` or ``fp16``) when ``requested`` is asked for on ``device``.

    ``auto``: on CPU ``bf16`` with native bf16 units (:func:`has_native_bf16`), else ``fp32``; on CUDA
    ``bf16`` where the GPU has it natively, else ``fp16``; ``fp32`` on other devices. The auto choice is
    logged once per process (INFO). An explicit ``bf16`` / ``fp16`` on a CPU without hardware support is
    kept but logs one warning per process (emulated, about :data:`EMULATED_BF16_SLOWDOWN` x slower).

    Args:
        requested: one of :data:`PRECISIONS`.
        device: the device the networks run on.
        info: the CPU to decide for; default this machine's :func:`cpu_info`.

    Raises:
        InputContractError: an unknown precision name, or a device torch cannot parse.
    """
    import torch

    check_precision(requested)
    try:
        dev = torch.device(device)
    except (RuntimeError, TypeError) as exc:
        raise InputContractError(f"device: expected cpu, cuda or cuda:N, got {device!r}") from exc
    if dev.type == "cpu":
        cpu = info or cpu_info()
        if requested == "auto":
            resolved = "bf16" if cpu.native_bf16 else "fp32"
            why = "native bf16 units" if cpu.native_bf16 else "no native bf16: it would be emulated, slower"
            msg = "precision auto -> %s on this CPU (%s, %s: %s)"
            _once(("auto", "cpu", resolved), logging.INFO, msg, resolved, cpu.model, cpu.label, why)
            return resolved
        native = {"fp32": True, "bf16": cpu.native_bf16, "fp16": cpu.native_fp16}[requested]
        if not native:
            _once(
                ("emulated", requested),
                logging.WARNING,
                "precision %s on a CPU without native %s (%s, %s): it runs emulated, about %.0fx slower "
                "than fp32 (measured on an AVX2-only AMD EPYC); use --precision auto (or fp32) here",
                requested, requested, cpu.model, cpu.label, EMULATED_BF16_SLOWDOWN,
            )  # fmt: skip
        return requested
    if requested != "auto":
        return requested
    if dev.type == "cuda":
        resolved = "bf16" if _cuda_native_bf16() else "fp16"
    else:  # mps and others: no autocast choice made for them
        resolved = "fp32"
    _once(("auto", dev.type, resolved), logging.INFO, "precision auto -> %s on %s", resolved, dev.type)
    return resolved


def dtype_of(precision: str, device: str | torch.device = "cpu") -> torch.dtype:
    """The torch dtype ``precision`` (resolved on ``device``) computes in."""
    return torch_dtype(resolve_precision(precision, device))


def autocast(device: str | torch.device, precision: str) -> AbstractContextManager[Any]:
    """The one autocast context of nighttrack: ``precision`` (``auto`` resolved on ``device``) on ``device``.

    ``fp32`` switches autocast *off* inside the block (so a stage or tracker asked for fp32 computes in
    fp32 even when its caller opened a bf16 block); ``bf16`` / ``fp16`` autocast to that dtype. Devices
    without an autocast backend (other than cpu, cuda, xpu, mps) run as they are for ``fp32``.

    Args:
        device: the device the networks run on (its type picks the autocast backend).
        precision: one of :data:`PRECISIONS`; a run passes its resolved precision (see
            :meth:`nighttrack.pipeline.RunSpec.resolved_precision`), so ``auto`` is decided once.

    Raises:
        InputContractError: an unknown precision; fp16 on the CPU (the trackers, the stages and the
            trainers run fp16 on CUDA only).
    """
    import torch

    dev = torch.device(device)
    resolved = resolve_precision(precision, dev)
    if resolved == "fp16" and dev.type == "cpu":
        raise InputContractError("precision fp16 needs a CUDA device; use auto, fp32 or bf16 on the CPU")
    if resolved == "fp32":
        if dev.type not in _AUTOCAST_DEVICES:
            return nullcontext()
        return torch.autocast(device_type=dev.type, enabled=False)
    return torch.autocast(device_type=dev.type, dtype=torch_dtype(resolved))


#: Device types torch has an autocast backend for.
_AUTOCAST_DEVICES = ("cpu", "cuda", "xpu", "mps")


def precision_record(
    requested: str, device: str | torch.device = "cpu", info: CPUInfo | None = None
) -> dict[str, Any]:
    """For the run manifest: ``requested``, ``resolved``, ``device``, ``cpu_capability`` (label, e.g.
    ``AVX2``), ``torch_cpu_capability``, ``native_bf16``, ``cpu_model`` and ``emulated`` (bf16 / fp16
    on a CPU that lacks it)."""
    import torch

    cpu = info or cpu_info()
    resolved = resolve_precision(requested, device, info=cpu)
    on_cpu = torch.device(device).type == "cpu"
    native = {"fp32": True, "bf16": cpu.native_bf16, "fp16": cpu.native_fp16}[resolved]
    return {
        "requested": requested,
        "resolved": resolved,
        "device": str(device),
        "cpu_capability": cpu.label,
        "torch_cpu_capability": cpu.capability,
        "native_bf16": cpu.native_bf16,
        "cpu_model": cpu.model,
        "emulated": bool(on_cpu and not native),
    }


def precisions_for(device: str | torch.device = "cpu", info: CPUInfo | None = None) -> dict[str, bool]:
    """The concrete precisions worth timing on ``device``, each with whether it is native there.

    CPU: ``fp32`` (native) and ``bf16`` (native only with AMX / AVX-512 BF16); not ``fp16``, which the
    trackers and the denoiser stage run on CUDA only. CUDA: ``fp32``, ``fp16`` and, where native, ``bf16``.
    """
    import torch

    dev = torch.device(device)
    if dev.type == "cpu":
        cpu = info or cpu_info()
        return {"fp32": True, "bf16": cpu.native_bf16}  # fp16: the trackers run it on CUDA only
    if dev.type == "cuda":
        out = {"fp32": True, "fp16": True}
        if _cuda_native_bf16():
            out["bf16"] = True
        return out
    return {"fp32": True}


__all__ = [
    "CPU_FLAGS",
    "DTYPE_NAMES",
    "EMULATED_BF16_SLOWDOWN",
    "PRECISIONS",
    "CPUInfo",
    "Precision",
    "autocast",
    "check_precision",
    "cpu_info",
    "dtype_of",
    "fake_cpu",
    "has_native_bf16",
    "parse_cpuinfo",
    "precision_record",
    "precisions_for",
    "reset_logged",
    "resolve_precision",
    "torch_dtype",
]

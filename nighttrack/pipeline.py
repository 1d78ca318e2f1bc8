"""A run by names: enhancer -> denoiser -> Siamese tracker, and a small Python API around it.

:class:`RunSpec` holds everything that defines a run as plain names and options (picklable and
JSON-serialisable); calling it builds a fresh tracker whose ``preprocess`` is the
:class:`~nighttrack.chain.StageChain` of the enhancer and denoiser ("the chain" means only those
stages). It is the tracker factory that :func:`nighttrack.runner.run_benchmark` sends to worker processes.

Stage order (``order``):

* ``paper`` (default): enhance then denoise, on the template and on the search crop.
* ``official``: the orders of the official CGDenoiser pipelines (trackers spec §4.3): SiamRPN++
  denoises the template before enhancing it but enhances the search crop first; every other tracker
  denoises then enhances both crops.

Example::

    from nighttrack.pipeline import build_pipeline
    from nighttrack.benchmarks import load_benchmark

    pipe = build_pipeline(tracker="siamrpnpp", enhancer="dce", denoiser="cgd")
    seq = load_benchmark("synthdark-mini").sequences[0]
    boxes, times = pipe.run(seq)          # N x 4 (x, y, w, h) pixels, N seconds
    print(pipe.score(seq, boxes))         # {'success_auc': ..., 'precision_20': ..., ...}
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
from dataclasses import asdict, dataclass, field
from typing import Any, Literal

import numpy as np

from .errors import InputContractError
from .modes import CHANNEL_ORDERS, DENOISE_CROPS, ORDERS, check_mode
from .precision import check_precision, resolve_precision

log = logging.getLogger(__name__)

Order = Literal["paper", "official"]
#: Seed of the random initialisation of networks built without weights (same in every process).
BUILD_SEED = 0
#: Hex digits of the run name's ``_opts-`` digest of the non-default options.
DIGEST_CHARS = 8
#: Options that leave the numbers as they are, so not part of the run name (``precision``: the run's own
#: ``_bf16`` part names it; ``check_inputs``: only checks).
NAME_NEUTRAL_OPTIONS = ("check_inputs", "precision")


def _is_none(name: str | None) -> bool:
    return name is None or str(name).strip().lower() in ("none", "")


@dataclass
class RunSpec:
    """A run by names (tracker, stages, modes); ``spec()`` builds a fresh tracker with its stage chain.

    Attributes:
        tracker: tracker name (``siamrpnpp``, ``siamcar``, ``siamgat``, ``identity``); see
            ``nighttrack.trackers``.
        variant: tracker configuration (``alex``, ``mobilev2``, ``r50``); ``None``: the tracker's default.
        enhancer: enhancer name (``none``, ``dce``, ``sct``, ``darklighter``, ``gamma``, ``clahe``).
        denoiser: denoiser name (``none``, ``cgd``, ``nlm``, ``bilateral``, ``dncnn``, ``restormer``).
        tracker_weights, enhancer_weights, denoiser_weights: a path or registered name; ``None``: the
            bundled trained weights of each part.
        tracker_options: tracker hyperparameter overrides (``**hyper`` of ``build_tracker``).
        enhancer_options, denoiser_options: options of ``build_enhancer`` / ``build_denoiser``.
        preset: tracker hyperparameter preset name (e.g. a paper's values); ``None``: the default.
        order: ``paper`` or ``official`` (see the module docstring).
        channel_order: ``rgb`` (default) or ``bgr`` (official quirk: BGR crops fed to RGB networks).
        denoise_crops: ``both`` (default), ``search`` or ``template``: which crops the denoiser runs on
            (:func:`nighttrack.chain.build_chain`).
        device: ``cpu`` or ``cuda``.
        precision: ``auto`` (default: bf16 where it is native, AMX / AVX-512 BF16 CPUs and CUDA, else
            fp32; see :mod:`nighttrack.precision`), ``fp32``, ``bf16`` or ``fp16`` (tracker and stages);
            ``int8`` with the ``onnxruntime`` backend (the quantized files of ``onnx_dir``).
            :attr:`resolved_precision` is the one that runs.
        backend: ``torch`` (default) or ``onnxruntime``: the networks run as ONNX Runtime sessions of
            their exported files (the tracker maths, crops and stage code stay in Python, in fp32; see
            :mod:`nighttrack.backends`; needs ``pip install 'nighttrack[onnx]'``).
        onnx_dir: with ``onnxruntime``, an export folder of ``nighttrack export`` for this chain;
            ``None``: exported on first use into ``$NIGHTTRACK_HOME/onnx``.
    """

    tracker: str = "siamrpnpp"
    variant: str | None = None
    enhancer: str = "none"
    denoiser: str = "none"
    tracker_weights: str | None = None
    enhancer_weights: str | None = None
    denoiser_weights: str | None = None
    tracker_options: dict[str, Any] = field(default_factory=dict)
    enhancer_options: dict[str, Any] = field(default_factory=dict)
    denoiser_options: dict[str, Any] = field(default_factory=dict)
    preset: str | None = None
    order: Order = "paper"
    channel_order: Literal["rgb", "bgr"] = "rgb"
    denoise_crops: str = "both"
    device: str = "cpu"
    precision: str = "auto"
    backend: str = "torch"
    onnx_dir: str | None = None

    def __post_init__(self) -> None:
        check_mode("order", self.order, ORDERS)
        check_mode("channel_order", self.channel_order, CHANNEL_ORDERS)
        check_mode("denoise_crops", self.denoise_crops, DENOISE_CROPS)
        if self.backend == "torch":
            check_precision(self.precision)
        else:
            from .backends import get_backend

            backend = get_backend(self.backend)  # unknown name: one line
            check_precision(self.precision, allowed=backend.precisions)
            backend.check()  # e.g. the one-line install hint without the packages
        if self.onnx_dir is not None:
            self.onnx_dir = os.fspath(self.onnx_dir)
        self.enhancer = "none" if _is_none(self.enhancer) else str(self.enhancer)
        self.denoiser = "none" if _is_none(self.denoiser) else str(self.denoiser)

    # -- names --------------------------------------------------------------------------------------
    def resolved(self) -> RunSpec:
        """A copy whose ``variant`` is the tracker family's default variant when this spec leaves it to
        the default (read from the family table's presets; nothing is built)."""
        if self.variant is not None:
            return self
        from nighttrack.trackers import default_variant

        variant = default_variant(self.tracker)
        return self.replace(variant=str(variant)) if variant else self

    @property
    def run_name(self) -> str:
        """The results folder name: ``tracker[-variant][+enhancer][+denoiser]`` plus what is not default.

        With ``variant=None`` the name has no variant part; :meth:`resolved` fills in the default first.

        E.g. ``siamrpnpp-alex+dce+cgd``; ``_preset-<name>`` (a preset other than the variant's default),
        ``_opts-<digest>`` (options that differ from their defaults: :meth:`non_default_options`),
        ``_official-order``, ``_bgr``, ``_denoise-search`` and ``_bf16`` are appended when they apply, so
        runs that give different numbers never share a folder. A run with default options and preset
        keeps the plain name.
        """
        name = self.tracker + (f"-{self.variant}" if self.variant else "")
        for stage in (self.enhancer, self.denoiser):
            if not _is_none(stage):
                name += f"+{stage}"
        if self.preset is not None and self.preset != self._default_preset():
            name += f"_preset-{self.preset}"
        changed = self.non_default_options()
        if changed:
            text = json.dumps(changed, sort_keys=True, default=str)
            name += f"_opts-{hashlib.sha256(text.encode()).hexdigest()[:DIGEST_CHARS]}"
        if self.order == "official" and self.has_stages:
            name += "_official-order"
        if self.channel_order == "bgr" and self.has_stages:
            name += "_bgr"
        if self.denoise_crops != "both" and not _is_none(self.denoiser):
            name += f"_denoise-{self.denoise_crops}"
        precision = self.resolved_precision  # auto names the run by what it runs: fp32 on AVX2, bf16 on AMX
        if precision != "fp32":
            name += f"_{precision}"
        if self.backend == "onnxruntime":
            name += "_ort"  # the same boxes to 0.01 px, not to the bit: its own folder
        return name

    def _default_preset(self) -> str | None:
        if self.variant is not None and str(self.variant).endswith((".yaml", ".yml")):
            return None  # a pysot config file: its own values
        from nighttrack.errors import NightTrackError
        from nighttrack.trackers import TRACKERS, default_preset

        try:
            if not TRACKERS.entry(self.tracker).presets:
                return None
            return default_preset(TRACKERS.canonical(self.tracker), self.variant)
        except NightTrackError:  # an unknown name: the build says so, in one line
            return None

    def non_default_options(self) -> dict[str, dict[str, Any]]:
        """The options that differ from their defaults, per part (``tracker``, ``enhancer``, ``denoiser``);
        what the run name's ``_opts-`` digest is taken over.

        A stage option equal to its options class's default (or to its row's fixed ``kwargs``) and a
        tracker option equal to the variant's value under the preset are left out; so are the options
        that do not change the numbers (:data:`NAME_NEUTRAL_OPTIONS`). An option that cannot be read
        (a misspelt key) is kept as given (the build reports it).
        """
        out: dict[str, dict[str, Any]] = {}
        parts = (
            ("tracker", self.tracker, self.tracker_options),
            ("enhancer", self.enhancer, self.enhancer_options),
            ("denoiser", self.denoiser, self.denoiser_options),
        )
        for kind, name, options in parts:
            options = {k: v for k, v in options.items() if k not in NAME_NEUTRAL_OPTIONS}
            if not options or (kind != "tracker" and _is_none(name)):
                continue
            changed = self._changed(kind, name, options)
            if changed:
                out[kind] = changed
        return out

    def _changed(self, kind: str, name: str, options: dict[str, Any]) -> dict[str, Any]:
        """``options`` less those equal to their defaults (values as the options class reads them)."""
        import dataclasses

        from .config import from_mapping
        from .errors import NightTrackError

        flags: dict[str, Any] = {}
        try:
            if kind == "tracker":
                from nighttrack.trackers import TRACKERS, load_variant

                entry = TRACKERS.entry(name)
                flags = {k: options[k] for k in ("official", "fast") if k in options and options[k]}
                options = {k: v for k, v in options.items() if k not in ("official", "fast")}
                if not options or not entry.presets or str(self.variant).endswith((".yaml", ".yml")):
                    return {**flags, **options}
                base = load_variant(entry.name, self.variant, self.preset).params
                typed = load_variant(entry.name, self.variant, self.preset, options).params
            else:
                if kind == "enhancer":
                    from nighttrack.enhancers import ENHANCERS as table
                else:
                    from nighttrack.denoisers import DENOISERS as table
                entry = table.entry(name)
                cls = entry.options_class()
                fixed = {
                    k: v for k, v in entry.kwargs.items() if k in {f.name for f in dataclasses.fields(cls)}
                }
                base = from_mapping(cls, fixed, entry.label, noun="option")
                typed = from_mapping(cls, {**fixed, **options}, entry.label, noun="option")
        except NightTrackError:
            return {**flags, **options}
        changed = {k: getattr(typed, k) for k in options if getattr(typed, k) != getattr(base, k)}
        return {**flags, **changed}

    @property
    def resolved_precision(self) -> str:
        """The precision that runs on this machine and device (``auto`` resolved; see
        :func:`nighttrack.precision.resolve_precision`); with another backend, the backend's (``onnxruntime``:
        ``int8`` for ``int8``, else ``fp32``: its graphs are exported in fp32)."""
        if self.backend != "torch":
            from .backends import get_backend

            return get_backend(self.backend).resolved_precision(self)
        return resolve_precision(self.precision, self.device)

    @property
    def has_stages(self) -> bool:
        """True when the chain has an enhancer or a denoiser."""
        return not (_is_none(self.enhancer) and _is_none(self.denoiser))

    def replace(self, **changes: Any) -> RunSpec:
        """A copy with some fields changed (e.g. ``denoiser="none"`` for the without-denoiser run)."""
        values = asdict(self)
        values.update(changes)
        return RunSpec(**values)

    # -- building -----------------------------------------------------------------------------------
    def check_device(self) -> None:
        """Raise a one-line :class:`InputContractError` for a device this machine does not have."""
        import torch

        try:
            device = torch.device(self.device)
        except (RuntimeError, TypeError) as exc:
            raise InputContractError(f"device: expected cpu, cuda or cuda:N, got {self.device!r}") from exc
        if device.type == "cuda" and not torch.cuda.is_available():
            raise InputContractError(
                f"device {self.device!r}: CUDA is not available on this machine; use 'cpu'"
            )

    def stage_options(self, kind: str) -> dict[str, Any]:
        """The options the ``kind`` (``enhancer`` or ``denoiser``) stage is built with: the spec's, plus
        the run's resolved precision for a row whose options class has a ``precision`` field (``cgd``),
        so that every stage computes in the precision the run name and the manifest record.

        Raises:
            ConfigError: a stage ``precision`` option that differs from the run's.
        """
        import dataclasses

        from .errors import ConfigError

        name = self.enhancer if kind == "enhancer" else self.denoiser
        options = dict(self.enhancer_options if kind == "enhancer" else self.denoiser_options)
        if kind == "enhancer":
            from nighttrack.enhancers import ENHANCERS as table
        else:
            from nighttrack.denoisers import DENOISERS as table
        cls = table.entry(name).options_class()
        if cls is None or "precision" not in {f.name for f in dataclasses.fields(cls)}:
            return options
        run = self.resolved_precision
        if options.get("precision", run) not in (None, run, self.precision):
            raise ConfigError(
                f"{kind} option precision={options['precision']}: the run's precision sets every stage's "
                f"(--precision {self.precision}, {run} here); set --precision instead"
            )
        options["precision"] = run
        return options

    def build_stages(self) -> tuple[Any, Any]:
        """The enhancer and the denoiser stages (``None`` for ``none``), on ``device``, in eval mode.

        Both compute in the run's precision (:meth:`stage_options`, :attr:`resolved_precision`).
        """
        self.check_device()
        enhancer = denoiser = None
        if not _is_none(self.enhancer):
            from nighttrack.enhancers import build_enhancer

            options = self.stage_options("enhancer")
            enhancer = build_enhancer(self.enhancer, weights=self.enhancer_weights, **options)
            enhancer = enhancer.to(self.device).eval()
        if not _is_none(self.denoiser):
            from nighttrack.denoisers import build_denoiser

            options = self.stage_options("denoiser")
            denoiser = build_denoiser(self.denoiser, weights=self.denoiser_weights, **options)
            denoiser = denoiser.to(self.device).eval()
        return enhancer, denoiser

    def build_chain(self, stages: tuple[Any, Any] | None = None):
        """The :class:`~nighttrack.chain.StageChain` for this spec (``None`` when it has no stage).

        Built by :func:`nighttrack.chain.build_chain`; ``order="official"`` maps to the tracker's
        ``official_order`` in its family table (``cgdenoiser-siamrpn`` for SiamRPN++,
        ``cgdenoiser-other`` for the other trackers).
        """
        from .chain import build_chain

        enhancer, denoiser = self.build_stages() if stages is None else stages
        if enhancer is None and denoiser is None:
            return None
        if self.order == "official":
            from nighttrack.trackers import official_order

            stage_order = official_order(self.tracker)  # data in the tracker's family table
        else:
            stage_order = "paper"
        return build_chain(
            enhancer,
            denoiser,
            stage_order=stage_order,
            channel_order=self.channel_order,
            precision=self.resolved_precision,  # auto decided once, for the run (tracker and stages)
            denoise_crops=self.denoise_crops,
        )

    def build_tracker(self, chain: Any = None):
        """A fresh tracker with the chain as its ``preprocess`` (built here unless given).

        Networks without weights (``weights="random"``, or none registered) are initialised from a fixed
        seed (:data:`BUILD_SEED`) inside a forked RNG, so every process builds the same network and the
        global random state is left as it was.
        """
        import torch

        from nighttrack.trackers import build_tracker

        if self.backend != "torch" and chain is None:
            from .backends import get_backend

            return get_backend(self.backend).build_tracker(self)
        self.check_device()
        with torch.random.fork_rng(devices=[]):
            torch.manual_seed(BUILD_SEED)
            if chain is None:
                chain = self.build_chain()
            return build_tracker(
                self.tracker,
                variant=self.variant,
                weights=self.tracker_weights,
                preprocess=chain,
                device=self.device,
                precision=self.resolved_precision,
                preset=self.preset,
                **self.tracker_options,
            )

    def __call__(self):
        """Tracker factory protocol of :func:`nighttrack.runner.run_benchmark`."""
        return self.build_tracker()

    # -- records ------------------------------------------------------------------------------------
    def describe(self, tracker: Any = None) -> dict[str, Any]:
        """A JSON-able record for manifests (see :func:`nighttrack.manifest.describe_run`)."""
        from .manifest import describe_run

        return describe_run(self, tracker)


class Pipeline:
    """A built run: the tracker with its stage chain; run sequences and score them in a few lines.

    Attributes:
        spec: the :class:`RunSpec`.
        tracker: the tracker (with the stage chain as its ``preprocess``).
    """

    def __init__(self, spec: RunSpec):
        self.tracker = spec.build_tracker()
        self.spec = spec.resolved()

    @property
    def name(self) -> str:
        """The run name, e.g. ``siamrpnpp-alex+dce+cgd``."""
        return self.spec.run_name

    def run(self, sequence) -> tuple[np.ndarray, np.ndarray]:
        """Track one :class:`~nighttrack.types.TrackSequence`: N x 4 boxes (x, y, w, h, px) and N seconds."""
        from .loop import run_sequence

        return run_sequence(self.tracker, sequence)

    def score(self, sequence, boxes: np.ndarray, rule: str = "pysot") -> dict[str, float]:
        """OPE scores of ``boxes`` (N x 4, x, y, w, h px) against the sequence's ground truth.

        Returns:
            ``success_auc`` (mean success over the 21 IoU thresholds), ``precision_20`` (share of frames
            with centre error <= 20 px) and ``norm_precision_20``, each in [0, 1], under ``rule``.
        """
        from nighttrack.ope import PRECISION_INDEX, score_sequence

        curves = score_sequence(sequence.groundtruth, boxes, rule)  # one row: this sequence
        return {
            "success_auc": float(curves.success[0].mean()),
            "precision_20": float(curves.precision[0, PRECISION_INDEX]),
            "norm_precision_20": float(curves.norm_precision[0, PRECISION_INDEX]),
        }


def build_pipeline(
    tracker: str = "siamrpnpp",
    enhancer: str = "none",
    denoiser: str = "none",
    **options: Any,
) -> Pipeline:
    """Build a run by names; ``options`` are the other :class:`RunSpec` fields
    (``variant``, ``*_weights``, ``*_options``, ``order``, ``channel_order``, ``device``, ``precision``)."""
    return Pipeline(RunSpec(tracker=tracker, enhancer=enhancer, denoiser=denoiser, **options))

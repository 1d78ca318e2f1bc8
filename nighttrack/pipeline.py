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

import logging
import os
from dataclasses import asdict, dataclass, field
from typing import Any, Literal

import numpy as np

from .errors import InputContractError
from .precision import check_precision, resolve_precision

log = logging.getLogger(__name__)

Order = Literal["paper", "official"]
#: Seed of the random initialisation of networks built without weights (same in every process).
BUILD_SEED = 0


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
        if self.order not in ("paper", "official"):
            raise InputContractError(f"order: expected 'paper' or 'official', got {self.order!r}")
        if self.channel_order not in ("rgb", "bgr"):
            raise InputContractError(f"channel_order: expected 'rgb' or 'bgr', got {self.channel_order!r}")
        from .chain import DENOISE_CROPS

        if self.denoise_crops not in DENOISE_CROPS:
            raise InputContractError(
                f"denoise_crops: expected one of {', '.join(DENOISE_CROPS)}, got {self.denoise_crops!r}"
            )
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
        """The results folder name: ``tracker[-variant][+enhancer][+denoiser]`` plus non-default modes.

        With ``variant=None`` the name has no variant part; :meth:`resolved` fills in the default first.

        E.g. ``siamrpnpp-alex+dce+cgd``; ``_official-order``, ``_bgr``, ``_denoise-search`` and ``_bf16`` are
        appended when those modes are on, so runs that give different numbers never share a folder.
        """
        name = self.tracker + (f"-{self.variant}" if self.variant else "")
        for stage in (self.enhancer, self.denoiser):
            if not _is_none(stage):
                name += f"+{stage}"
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

    def build_stages(self) -> tuple[Any, Any]:
        """The enhancer and the denoiser stages (``None`` for ``none``), on ``device``, in eval mode."""
        self.check_device()
        enhancer = denoiser = None
        if not _is_none(self.enhancer):
            from nighttrack.enhancers import build_enhancer

            enhancer = build_enhancer(self.enhancer, weights=self.enhancer_weights, **self.enhancer_options)
            enhancer = enhancer.to(self.device).eval()
        if not _is_none(self.denoiser):
            from nighttrack.denoisers import build_denoiser

            denoiser = build_denoiser(self.denoiser, weights=self.denoiser_weights, **self.denoiser_options)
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
            precision=self.precision,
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
                precision=self.precision,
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
        from nighttrack.benchmarks import TrackerEval, score_sequence

        ev = TrackerEval(
            self.name, "-", rule, [sequence.name], score_sequence(sequence.groundtruth, boxes, rule)
        )
        return {
            "success_auc": float(ev.success_auc),
            "precision_20": float(ev.precision_20),
            "norm_precision_20": float(ev.norm_precision_20),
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

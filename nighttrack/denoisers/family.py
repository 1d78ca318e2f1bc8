"""The denoiser family table: one row per denoiser (builder, options class, presets, weights, filter).

``cgd/official`` is the released checkpoint (not bundled: get it from the official repository).
``cgd/small-fast``, ``cgd/small-fast-mkcr`` and ``cgd/small-fast-nrtc`` (the defaults; configuration
``small-fast`` at ``resolution=eighth``) and the earlier ``cgd/small``, ``cgd/small-mkcr``,
``cgd/small-nrtc`` (configuration ``small`` at ``quarter``) and ``cgd/small-eighth`` are our weights,
trained for the tracker on the chain's own pairs (our DCE++ on SynthDark v9 search regions, with a
feature term on the daylight tracker's backbone) and
bundled under ``nighttrack/denoisers/weights/`` (fp16 safetensors, inference keys only); see
``weights/README.md`` for the commands that trained them and what they measure. Each CGD checkpoint
records what it was trained as (``architecture``: configuration and ablation switches), so that the
stage is built to match before the strict load.

Listing names imports nothing heavy; building one imports its family. See ``docs/extending.md`` to
add a denoiser.
"""

from __future__ import annotations

from ..registry import Registry
from ..weights import WeightsSpec

_PKG = "nighttrack.denoisers"

CGD_WEIGHTS = (
    WeightsSpec(
        name="cgd/official",
        file="cgdenoiser_model.pth",
        url="https://github.com/vision4robotics/CGDenoiser/blob/main/checkpoint/CGD/model.pth",
        license="see the official repository (vision4robotics/CGDenoiser)",
        notes="the released CGD(dim=16, kernel_size=3, kernel_num=20); 222 keys incl. 54 pe.*; "
        "a {'params': ...} container",
        architecture={"config": "official", "mkcr": True, "nrtc": True},
    ),
    WeightsSpec(
        name="cgd/small",
        file="cgd_small.safetensors",
        bundled="weights/cgd_small.safetensors",
        package=_PKG,
        license="Apache-2.0 (ours)",
        notes="small configuration, full model, trained for the tracker on SynthDark pairs on the CPU",
        architecture={"config": "small", "mkcr": True, "nrtc": True},
    ),
    WeightsSpec(
        name="cgd/small-mkcr",
        file="cgd_small_mkcr.safetensors",
        bundled="weights/cgd_small_mkcr.safetensors",
        package=_PKG,
        license="Apache-2.0 (ours)",
        notes="small configuration, MKCR only (nrtc=False)",
        architecture={"config": "small", "mkcr": True, "nrtc": False},
    ),
    WeightsSpec(
        name="cgd/small-nrtc",
        file="cgd_small_nrtc.safetensors",
        bundled="weights/cgd_small_nrtc.safetensors",
        package=_PKG,
        license="Apache-2.0 (ours)",
        notes="small configuration, NRTC only (mkcr=False)",
        architecture={"config": "small", "mkcr": False, "nrtc": True},
    ),
    WeightsSpec(
        name="cgd/small-fast",
        file="cgd_small_fast.safetensors",
        bundled="weights/cgd_small_fast.safetensors",
        package=_PKG,
        license="Apache-2.0 (ours)",
        notes="small-fast configuration (no decoder blocks, a 16 x 16 kernel-learner input), full model, "
        "resolution eighth, trained for the tracker on SynthDark pairs on the CPU (preset cpu-chain-fast)",
        architecture={"config": "small-fast", "mkcr": True, "nrtc": True},
    ),
    WeightsSpec(
        name="cgd/small-fast-mkcr",
        file="cgd_small_fast_mkcr.safetensors",
        bundled="weights/cgd_small_fast_mkcr.safetensors",
        package=_PKG,
        license="Apache-2.0 (ours)",
        notes="small-fast configuration, MKCR only (nrtc=False)",
        architecture={"config": "small-fast", "mkcr": True, "nrtc": False},
    ),
    WeightsSpec(
        name="cgd/small-fast-nrtc",
        file="cgd_small_fast_nrtc.safetensors",
        bundled="weights/cgd_small_fast_nrtc.safetensors",
        package=_PKG,
        license="Apache-2.0 (ours)",
        notes="small-fast configuration, NRTC only (mkcr=False)",
        architecture={"config": "small-fast", "mkcr": False, "nrtc": True},
    ),
    WeightsSpec(
        name="cgd/small-eighth",
        file="cgd_small_eighth.safetensors",
        bundled="weights/cgd_small_eighth.safetensors",
        package=_PKG,
        license="Apache-2.0 (ours)",
        notes="small configuration, full model, trained through resolution eighth (preset cpu-chain-fast): "
        "the faster, weaker option (weights/README.md)",
        architecture={"config": "small", "mkcr": True, "nrtc": True, "resolution": "eighth"},
    ),
)

#: The CGD rows share the weights, defaults (per ablation variant), configurations and filter.
_CGD = dict(
    options="nighttrack.denoisers.build:CGDOptions",
    presets="presets/cgd.yaml",
    package=_PKG,
    weights=CGD_WEIGHTS,
    default_weights={"full": "cgd/small-fast", "mkcr": "cgd/small-fast-mkcr", "nrtc": "cgd/small-fast-nrtc"},
    # an inference-only network has no posterior estimator: the 54 training-only pe.* keys are dropped
    filter="nighttrack.denoisers.build:drop_unused_pe",
)
_CGD_BUILD = "nighttrack.denoisers.build:build_cgd_stage"

DENOISERS = Registry("denoiser")
DENOISERS.add(
    "none",
    "nighttrack.stage:build_identity",
    help="no denoising (baseline)",
    options="nighttrack.stage:StageOptions",
)
DENOISERS.add("cgd", _CGD_BUILD, help="CGDenoiser, full model", aliases=("cgd-full",), **_CGD)
DENOISERS.add(
    "cgd-mkcr", _CGD_BUILD, help="CGDenoiser ablation: MKCR only", kwargs={"variant": "mkcr"}, **_CGD
)
DENOISERS.add(
    "cgd-nrtc", _CGD_BUILD, help="CGDenoiser ablation: NRTC only", kwargs={"variant": "nrtc"}, **_CGD
)
DENOISERS.add(
    "nlm",
    "nighttrack.denoisers.reference:build_opencv",
    help="OpenCV non-local means (colour)",
    options="nighttrack.denoisers.reference:NLMOptions",
    kwargs={"stage": "nighttrack.denoisers.reference:NLMStage"},
)
DENOISERS.add(
    "bilateral",
    "nighttrack.denoisers.reference:build_opencv",
    help="OpenCV bilateral filter",
    options="nighttrack.denoisers.reference:BilateralOptions",
    kwargs={"stage": "nighttrack.denoisers.reference:BilateralStage"},
)
DENOISERS.add(
    "unsharp",
    "nighttrack.denoisers.reference:build_opencv",
    help="unsharp mask of luma (a texture-restoring reference, not a denoiser)",
    options="nighttrack.denoisers.reference:UnsharpOptions",
    kwargs={"stage": "nighttrack.denoisers.reference:UnsharpStage"},
)
DENOISERS.add(
    "dncnn",
    "nighttrack.denoisers.dncnn:build_dncnn",
    help="DnCNN (17 layers, residual)",
    options="nighttrack.denoisers.dncnn:DnCNNOptions",
)
DENOISERS.add(
    "restormer",
    "nighttrack.denoisers.restormer:build_restormer",
    help="Restormer, real-denoising size",
    options="nighttrack.denoisers.restormer:RestormerOptions",
)

#: Every registered denoiser checkpoint, name -> spec.
WEIGHTS: dict[str, WeightsSpec] = DENOISERS.weights()
#: CGD ablation variant -> the bundled weights used when no weights are given (from the table).
DEFAULT_WEIGHTS: dict[str, str] = dict(DENOISERS.entry("cgd").default_weights or {})

"""The tracker family table: one row per tracker, holding everything about it as data.

Each row (:class:`TrackerEntry`) names its builder, its params dataclass (the test-time
hyperparameters, defaults written once there), its preset file (variants: architecture and the
per-variant / per-paper overrides), its network and tracker classes, its registered weights and the
default weights per variant, its checkpoint filter, and the stage order of its official CGDenoiser
pipeline (``official_order``, one of :data:`nighttrack.chain.STAGE_ORDERS`).

Official files are never downloaded: a missing one gets an error saying where to get it and where
to put it. See ``docs/extending.md`` to add a tracker.
"""

from __future__ import annotations

from dataclasses import dataclass

from nighttrack.registry import Entry, Lazy, Registry
from nighttrack.weights import WeightsSpec

PYSOT_ZOO = "https://github.com/STVIR/pysot/blob/master/MODEL_ZOO.md"
SIAMCAR_ZOO = "https://github.com/ohhhyeahhh/SiamCAR#2-test"
SIAMBAN_ZOO = "https://github.com/hqucv/siamban/blob/master/MODEL_ZOO.md"
SIAMGAT_ZOO = "https://github.com/ohhhyeahhh/SiamGAT#2-test"
_PKG = "nighttrack.trackers"


@dataclass(frozen=True)
class TrackerEntry(Entry):
    """A tracker row: the :class:`~nighttrack.registry.Entry` fields plus what a Siamese tracker needs.

    Attributes:
        network: the network class (lazy), built from the variant's ``model`` block
            (:class:`~nighttrack.trackers.models.ModelConfig`).
        tracker: the tracker class (lazy): the maths, called as
            ``tracker(net, params, preprocess, device, precision, official, variant=, preset=,
            channels_last=)``.
        official_order: the stage order of the official CGDenoiser pipeline for this tracker, used by
            ``RunSpec(order="official")``.
    """

    network: Lazy | None = None
    tracker: Lazy | None = None
    official_order: str = "cgdenoiser-other"


TRACKERS = Registry("tracker", TrackerEntry)

TRACKERS.add(
    "siamrpnpp",
    "nighttrack.trackers.factory:build_siamese",
    help="SiamRPN++ (pysot)",
    aliases=("siamrpn++", "siamrpn"),
    options="nighttrack.trackers.presets:RPNParams",
    presets="presets/siamrpnpp.yaml",
    package=_PKG,
    network="nighttrack.trackers.models:SiamRPNModel",
    tracker="nighttrack.trackers.siamrpn:SiamRPNTracker",
    filter="nighttrack.weights:fill_batchnorm_counters",
    # CGDenoiser siamrpn_pipeline.py denoises the template before enhancing it (trackers.md §4.3)
    official_order="cgdenoiser-siamrpn",
    default_weights={"alex-narrow": "siamrpnpp/alex-narrow-day"},
    weights=(
        WeightsSpec(
            "siamrpnpp/alex-pysot",
            "siamrpn_alex_dwxcorr.pth",
            PYSOT_ZOO,
            license="CC BY-SA 3.0",
            notes="experiments/siamrpn_alex_dwxcorr/model.pth",
        ),
        WeightsSpec(
            "siamrpnpp/mobilev2-pysot",
            "siamrpn_mobilev2_l234_dwxcorr.pth",
            PYSOT_ZOO,
            license="CC BY-SA 3.0",
            notes="experiments/siamrpn_mobilev2_l234_dwxcorr/model.pth (CGDenoiser ships it too)",
        ),
        WeightsSpec(
            "siamrpnpp/r50-pysot",
            "siamrpn_r50_l234_dwxcorr.pth",
            PYSOT_ZOO,
            license="CC BY-SA 3.0",
            notes="experiments/siamrpn_r50_l234_dwxcorr/model.pth",
        ),
        WeightsSpec(
            "siamrpnpp/alex-narrow-day",
            "siamrpnpp_alex_narrow_day.safetensors",
            bundled="weights/siamrpnpp_alex_narrow_day.safetensors",
            package=_PKG,
            sha256="6734a2a7e10bc72f88b99ed222719c396353bfb9f3a5c489c4782b79e5af69e6",
            license="Apache-2.0",
            notes="ours: trained on SynthDark day frames only "
            "(the paper's setting: a daylight tracker at night)",
        ),
        WeightsSpec(
            "siamrpnpp/alex-narrow-synthdark",
            "siamrpnpp_alex_narrow_synthdark.safetensors",
            bundled="weights/siamrpnpp_alex_narrow_synthdark.safetensors",
            package=_PKG,
            license="Apache-2.0",
            notes="ours: trained on SynthDark v1 night and day frames on a 2-core CPU (docs/trackers.md)",
        ),
    ),
)
TRACKERS.add(
    "siamcar",
    "nighttrack.trackers.factory:build_siamese",
    help="SiamCAR (ResNet-50, CAR head)",
    options="nighttrack.trackers.presets:CARParams",
    presets="presets/siamcar.yaml",
    package=_PKG,
    network="nighttrack.trackers.models:SiamCARModel",
    tracker="nighttrack.trackers.siamcar:SiamCARTracker",
    filter="nighttrack.weights:fill_batchnorm_counters",
    official_order="cgdenoiser-other",
    weights=(
        WeightsSpec(
            "siamcar/r50-general",
            "siamcar_general_model.pth",
            SIAMCAR_ZOO,
            notes="SiamCAR general_model (VID, YTBB, DET, COCO, GOT-10k), used for OTB and UAV123; "
            "a {'state_dict': ...} snapshot",
        ),
    ),
)
TRACKERS.add(
    "siamban",
    "nighttrack.trackers.factory:build_siamese",
    help="SiamBAN (ResNet-50, multi-level BAN head, anchor-free)",
    options="nighttrack.trackers.siamban:BANParams",
    presets="presets/siamban.yaml",
    package=_PKG,
    network="nighttrack.trackers.siamban:SiamBANModel",
    tracker="nighttrack.trackers.siamban:SiamBANTracker",
    filter="nighttrack.weights:fill_batchnorm_counters",
    # CGDenoiser siamban_pipeline.py denoises, then enhances, both crops (trackers.md §4.3)
    official_order="cgdenoiser-other",
    weights=(
        WeightsSpec(
            "siamban/r50-l234",
            "siamban_r50_l234.pth",
            SIAMBAN_ZOO,
            license="CC BY-SA 3.0",
            notes="experiments/siamban_r50_l234/model.pth (VID, YTBB, COCO, DET, GOT-10k, LaSOT; the "
            "VOT model, also what SNOT / CGDenoiser run on UAV data); Google Drive, Baidu code f5dz",
        ),
        WeightsSpec(
            "siamban/r50-l234-otb",
            "siamban_r50_l234_otb.pth",
            SIAMBAN_ZOO,
            license="CC BY-SA 3.0",
            notes="experiments/siamban_r50_l234_otb/model.pth (the OTB model; use preset otb100)",
        ),
    ),
)
TRACKERS.add(
    "siammask",
    "nighttrack.trackers.factory:build_siamese",
    help="SiamMask (pysot siammask_r50_l3: ResNet-50 to layer3, RPN, mask refine; box from the mask)",
    options="nighttrack.trackers.siammask:MaskParams",
    presets="presets/siammask.yaml",
    package=_PKG,
    network="nighttrack.trackers.siammask:SiamMaskModel",
    tracker="nighttrack.trackers.siammask:SiamMaskTracker",
    filter="nighttrack.weights:fill_batchnorm_counters",
    # CGDenoiser siammask_pipeline.py denoises, then enhances, template and search crops (trackers.md §4.3)
    official_order="cgdenoiser-other",
    weights=(
        WeightsSpec(
            "siammask/r50-l3-pysot",
            "siammask_r50_l3.pth",
            PYSOT_ZOO,
            license="CC BY-SA 3.0",
            notes="experiments/siammask_r50_l3/model.pth",
        ),
    ),
)
TRACKERS.add(
    "siamgat",
    "nighttrack.trackers.factory:build_siamese",
    help="SiamGAT (GoogLeNet, graph attention, CAR head)",
    options="nighttrack.trackers.siamgat:GATParams",
    presets="presets/siamgat.yaml",
    package=_PKG,
    network="nighttrack.trackers.siamgat:SiamGATModel",
    tracker="nighttrack.trackers.siamgat:SiamGATTracker",
    filter="nighttrack.weights:fill_batchnorm_counters",
    official_order="cgdenoiser-other",
    # the README's SiamGAT models (not SiamGAT*, the googlenet_ct network); links in SIAMGAT_ZOO
    weights=(
        WeightsSpec(
            "siamgat/googlenet-otb-uav",
            "siamgat_otb_uav_model.pth",
            "https://drive.google.com/file/d/1LKU6DuOzmLGJr-LYm4yXciJwIizbV_Zf/view?usp=sharing",
            notes="variant googlenet (siamgat_googlenet), presets otb100 / uav123; BaiduYun "
            "https://pan.baidu.com/s/1nuK-gAX12K96CQpHbHr3tA (code w1rs); README: " + SIAMGAT_ZOO,
        ),
        WeightsSpec(
            "siamgat/googlenet-got10k",
            "siamgat_got10k_model.pth",
            "https://drive.google.com/file/d/1g4ETsJF_jtvpn0-6XF0VGxCtg67-EFmc/view?usp=sharing",
            notes="variant googlenet-round (siamgat_googlenet_got10k), preset got10k; BaiduYun "
            "https://pan.baidu.com/s/1wap-r-57Rl9NGndiSNAfHw (code zktx)",
        ),
        WeightsSpec(
            "siamgat/googlenet-lasot",
            "siamgat_lasot_model.pth",
            "https://drive.google.com/file/d/167ANy1557rcIsAjuH6_bSS_OFEvgG93s/view?usp=sharing",
            notes="variant googlenet-round (siamgat_googlenet_lasot), preset lasot; BaiduYun "
            "https://pan.baidu.com/s/17-pG-Mytg4sT330mhd584A (code dilp)",
        ),
        WeightsSpec(
            "siamgat/googlenet-trackingnet",
            "siamgat_trackingnet_model.pth",
            "https://drive.google.com/file/d/1D2FSYDepz8LU0D3ZsWPYdEIVpNItgHwl/view?usp=sharing",
            notes="variant googlenet-round (siamgat_googlenet_trackingnet; no TrackingNet hp row is "
            "active in the official config); BaiduYun https://pan.baidu.com/s/1Zst1o1cg_zK9YqN3meJ7Bw "
            "(code n2sm)",
        ),
    ),
)
TRACKERS.add(
    "identity",
    "nighttrack.trackers.factory:build_identity",
    help="returns the init box",
    options="nighttrack.trackers.factory:IdentityOptions",
)

# Correlation-filter trackers (OpenCV contrib): no weights, frame level; the chain runs on their search
# window or on the whole frame (docs/trackers.md, "Correlation-filter trackers").
_CF = "nighttrack.trackers.cf"
TRACKERS.add(
    "csrt",
    f"{_CF}:build_cf",
    help="CSRT / CSR-DCF (OpenCV contrib): HOG + colour names, spatial reliability, scale search",
    options=f"{_CF}:CSRTOptions",
    kwargs={"kind": "csrt"},
)
TRACKERS.add(
    "kcf",
    f"{_CF}:build_cf",
    help="KCF (OpenCV contrib): kernelized correlation filter on colour names, fixed size",
    options=f"{_CF}:KCFOptions",
    kwargs={"kind": "kcf"},
)
TRACKERS.add(
    "mosse",
    f"{_CF}:build_cf",
    help="MOSSE (OpenCV contrib legacy): grey-level correlation filter, fixed size",
    options=f"{_CF}:MOSSEOptions",
    kwargs={"kind": "mosse"},
)

#: Every registered tracker checkpoint, name -> spec.
WEIGHTS: dict[str, WeightsSpec] = TRACKERS.weights()

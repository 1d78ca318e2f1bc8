"""The chain by names: run names, stage orders, digests, and the Python API (when the parts exist)."""

from __future__ import annotations

import pickle

import pytest
import torch

from nighttrack.errors import InputContractError
from nighttrack.manifest import state_digest
from nighttrack.pipeline import RunSpec
from nighttrack.stage import Stage


class Double(Stage):
    """Toy enhancer: 2x, clamped."""

    name = "double"

    def process(self, x):
        return (2 * x).clamp(0, 1)


class Square(Stage):
    """Toy denoiser: x^2."""

    name = "square"

    def process(self, x):
        return x * x


def _crop(value: float = 0.6) -> torch.Tensor:
    return torch.full((1, 3, 8, 8), value * 255.0)


@pytest.mark.parametrize(
    ("fields", "expected"),
    [
        (dict(tracker="siamrpnpp", variant="alex", enhancer="dce", denoiser="cgd"), "siamrpnpp-alex+dce+cgd"),
        (dict(tracker="siamrpnpp", variant="alex", enhancer="dce"), "siamrpnpp-alex+dce"),
        (dict(tracker="siamcar", variant="r50", denoiser="cgd"), "siamcar-r50+cgd"),
        (dict(tracker="siamrpnpp", variant="alex", enhancer="None", denoiser=""), "siamrpnpp-alex"),
        (
            dict(tracker="siamrpnpp", variant="alex", enhancer="dce", order="official"),
            "siamrpnpp-alex+dce_official-order",
        ),
        (
            dict(tracker="siamrpnpp", variant="alex", enhancer="dce", channel_order="bgr"),
            "siamrpnpp-alex+dce_bgr",
        ),
        (dict(tracker="siamrpnpp", variant="alex", precision="bf16"), "siamrpnpp-alex_bf16"),
        (dict(tracker="siamrpnpp", variant="alex", order="official"), "siamrpnpp-alex"),  # no stage to order
    ],
)
def test_run_names(fields, expected):
    assert RunSpec(**fields).run_name == expected


def test_run_names_name_a_non_default_preset_and_non_default_options():
    base = RunSpec(tracker="siamrpnpp", variant="alex", enhancer="dce", denoiser="cgd")
    plain = base.run_name
    assert plain == "siamrpnpp-alex+dce+cgd"
    # the defaults, written out, are the same chain: the same folder
    same = base.replace(
        preset="pysot",  # the variant's default preset
        denoiser_options={"latent": "mean", "check_inputs": False},
        tracker_options={"official": False},
    )
    assert same.run_name == plain and same.non_default_options() == {}
    assert base.replace(denoiser="cgd-mkcr", denoiser_options={"variant": "mkcr"}).run_name.endswith(
        "cgd-mkcr"
    )
    # a preset, or options, that change the numbers: their own folders, each distinct
    names = {
        base.replace(preset="sct").run_name,
        base.replace(denoiser_options={"latent": "ensemble:4"}).run_name,
        base.replace(denoiser_options={"latent": "ensemble:8"}).run_name,
        base.replace(tracker_options={"penalty_k": 0.2}).run_name,
        base.replace(tracker_options={"fast": True}).run_name,
        base.replace(enhancer_options={"scale_factor": 2}).run_name,
    }
    assert len(names) == 6 and plain not in names
    assert base.replace(preset="sct").run_name == "siamrpnpp-alex+dce+cgd_preset-sct"
    spec = base.replace(denoiser_options={"latent": "ensemble:4", "seed": 3})
    assert spec.non_default_options() == {"denoiser": {"latent": "ensemble:4", "seed": 3}}
    digest = spec.run_name.split("_opts-")[1]
    assert len(digest) == 8 and int(digest, 16) >= 0
    # the same options in another order, or with 3.0 for 3, are the same name
    assert base.replace(denoiser_options={"seed": 3.0, "latent": "ensemble:4"}).run_name == spec.run_name


def test_bad_modes_are_one_line_errors():
    with pytest.raises(InputContractError, match="order"):
        RunSpec(order="reverse")
    with pytest.raises(InputContractError, match="channel_order"):
        RunSpec(channel_order="rbg")
    with pytest.raises(InputContractError, match="precision"):
        RunSpec(precision="int8")


def test_replace_and_pickle():
    spec = RunSpec(tracker="siamrpnpp", variant="alex", enhancer="dce", denoiser="cgd")
    assert spec.replace(denoiser="none").run_name == "siamrpnpp-alex+dce"
    assert spec.denoiser == "cgd"  # the original is unchanged
    assert pickle.loads(pickle.dumps(spec)) == spec


@pytest.mark.parametrize(
    ("tracker", "order", "template", "search"),
    [
        ("siamrpnpp", "paper", ["double", "square"], ["double", "square"]),
        ("siamrpnpp", "official", ["square", "double"], ["double", "square"]),  # spec §4.3: rpn pipeline
        ("siamcar", "official", ["square", "double"], ["square", "double"]),  # all other pipelines
        ("siamcar", "paper", ["double", "square"], ["double", "square"]),
    ],
)
def test_stage_orders(tracker, order, template, search):
    spec = RunSpec(tracker=tracker, variant="x", enhancer="double", denoiser="square", order=order)
    chain = spec.build_chain(stages=(Double(), Square()))
    assert chain.names("template") == template and chain.names("search") == search
    # numerically: 0.6 -> enhance (1.0) -> denoise (1.0), or denoise (0.36) -> enhance (0.72)
    expect = {"double": 1.0, "square": 0.72}
    assert float(chain(_crop(), "template").mean()) / 255 == pytest.approx(expect[template[0]], abs=1e-5)
    assert float(chain(_crop(), "search").mean()) / 255 == pytest.approx(expect[search[0]], abs=1e-5)


@pytest.mark.parametrize(
    ("crops", "order", "template", "search"),
    [
        ("search", "paper", ["double"], ["double", "square"]),
        ("template", "paper", ["double", "square"], ["double"]),
        ("search", "official", ["double"], ["double", "square"]),  # the order of what is left is kept
        ("template", "official", ["square", "double"], ["double"]),
    ],
)
def test_denoise_crops_choose_where_the_denoiser_runs(crops, order, template, search):
    spec = RunSpec(tracker="siamrpnpp", variant="x", enhancer="double", denoiser="square", order=order,
                   denoise_crops=crops)  # fmt: skip
    chain = spec.build_chain(stages=(Double(), Square()))
    assert chain.names("template") == template and chain.names("search") == search
    assert (
        spec.run_name.endswith(f"_denoise-{crops}")
        and "_denoise" not in spec.replace(denoise_crops="both").run_name
    )
    assert "_denoise" not in spec.replace(denoiser="none").run_name  # no denoiser: the mode changes nothing
    with pytest.raises(InputContractError, match="denoise_crops: expected one of both, search, template"):
        RunSpec(denoise_crops="neither")


def test_chain_with_one_stage_and_none():
    spec = RunSpec(tracker="siamrpnpp", variant="x", enhancer="double")
    chain = spec.build_chain(stages=(Double(), None))
    assert chain.names("template") == ["double"] == chain.names("search")
    assert RunSpec(tracker="siamrpnpp").build_chain(stages=(None, None)) is None


def test_bgr_channel_order_reaches_the_chain():
    chain = RunSpec(enhancer="double", channel_order="bgr").build_chain(stages=(Double(), None))
    assert chain.channel_order == "bgr"


def test_state_digest_tracks_the_weights():
    net = torch.nn.Conv2d(3, 3, 1)
    a = state_digest(net)
    assert a == state_digest(net) and len(a) == 64
    with torch.no_grad():
        net.weight[0, 0, 0, 0] += 1
    assert state_digest(net) != a
    assert state_digest(torch.nn.ReLU()) is None and state_digest(None) is None


def test_describe_records_stages_and_digests(tmp_path):
    class FakeTracker:
        def __init__(self, preprocess):
            self.preprocess = preprocess
            self.net = torch.nn.Linear(2, 2)

    weights = tmp_path / "w.pth"
    weights.write_bytes(b"abc")
    spec = RunSpec(
        tracker="siamrpnpp", variant="x", enhancer="double", denoiser="square", tracker_weights=str(weights)
    )
    record = spec.describe(FakeTracker(spec.build_chain(stages=(Double(), Square()))))
    assert record["run_name"] == "siamrpnpp-x+double+square"
    assert record["template_stages"] == ["double", "square"]
    assert len(record["state_sha256"]["tracker"]) == 64
    assert record["state_sha256"]["double"] is None  # a stage without parameters
    assert (
        record["file_sha256"]["tracker"] == "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"
    )
    import json

    json.dumps(record)  # JSON-serialisable for the manifest


def test_unavailable_or_bad_device_is_a_one_line_error():
    if torch.cuda.is_available():
        pytest.skip("this machine has CUDA")
    with pytest.raises(InputContractError, match="CUDA is not available"):
        RunSpec(enhancer="gamma", device="cuda").build_stages()
    with pytest.raises(InputContractError, match="device"):
        RunSpec(device="gpu0").check_device()


def test_pipeline_scores_a_sequence_with_the_kernels_metrics_as_the_benchmark_evaluation_does(tmp_path):
    import numpy as np
    from nighttrack.benchmarks import TrackerEval

    from nighttrack.ope import score_sequence
    from nighttrack.pipeline import build_pipeline
    from nighttrack.types import TrackSequence

    gt = np.array([[10, 10, 20, 20], [12, 11, 20, 20], [14, 12, 20, 20], [16, 13, 20, 20]], float)
    boxes = gt + np.array([[0, 0, 0, 0], [3, 0, 0, 0], [30, 5, 0, 0], [0, 0, 4, -6]], float)
    seq = TrackSequence("s", [tmp_path / f"{i}.jpg" for i in range(4)], gt)
    scores = build_pipeline(tracker="identity").score(seq, boxes, rule="pysot")
    ev = TrackerEval("t", "b", "pysot", ["s"], score_sequence(gt, boxes, "pysot"))
    expected = {"success_auc": ev.success_auc, "precision_20": ev.precision_20}
    assert scores == pytest.approx({**expected, "norm_precision_20": ev.norm_precision_20})
    assert 0 < scores["success_auc"] < 1 and scores["precision_20"] == 0.75

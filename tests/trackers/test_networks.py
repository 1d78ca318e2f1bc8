"""The four networks: official keys, shapes and counts (trackers.md §2), strict loading, forward shapes."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch
from nighttrack.trackers import TRACKERS
from nighttrack.trackers.factory import build_network
from nighttrack.trackers.presets import load_variant
from nighttrack.trackers.xcorr import xcorr_depthwise, xcorr_depthwise_loops

from nighttrack.errors import CheckpointMismatchError, MissingWeightsError
from nighttrack.weights import load_state_dict_file, load_weights, save_state_dict

# (family, variant): (entries, of which num_batches_tracked, parameters)  -- trackers.md §2.9
COUNTS = {
    ("siamrpnpp", "alex"): (75, 11, 6_251_102),
    ("siamrpnpp", "mobilev2"): (450, 73, 11_150_446),
    ("siamrpnpp", "r50"): (458, 74, 53_950_624),
    ("siamcar", "r50"): (376, 56, 51_384_903),
}

# key -> shape, quoted in the spec
SHAPES = {
    ("siamrpnpp", "r50"): {
        "backbone.conv1.weight": (64, 3, 7, 7),
        "backbone.layer1.0.downsample.0.weight": (256, 64, 1, 1),
        "backbone.layer2.0.downsample.0.weight": (512, 256, 3, 3),
        "backbone.layer3.0.downsample.0.weight": (1024, 512, 3, 3),
        "backbone.layer4.0.downsample.0.weight": (2048, 1024, 3, 3),
        "backbone.layer2.0.conv2.weight": (128, 128, 3, 3),
        "backbone.layer3.1.conv1.weight": (256, 1024, 1, 1),
        "neck.downsample2.downsample.0.weight": (256, 512, 1, 1),
        "neck.downsample3.downsample.0.weight": (256, 1024, 1, 1),
        "neck.downsample4.downsample.0.weight": (256, 2048, 1, 1),
        "rpn_head.rpn2.cls.conv_kernel.0.weight": (256, 256, 3, 3),
        "rpn_head.rpn4.loc.conv_search.0.weight": (256, 256, 3, 3),
        "rpn_head.rpn3.cls.head.0.weight": (256, 256, 1, 1),
        "rpn_head.rpn3.cls.head.3.weight": (10, 256, 1, 1),
        "rpn_head.rpn3.loc.head.3.bias": (20,),
        "rpn_head.cls_weight": (3,),
        "rpn_head.loc_weight": (3,),
    },
    ("siamrpnpp", "mobilev2"): {
        "backbone.layer0.0.weight": (44, 3, 3, 3),
        "backbone.layer7.0.conv.0.weight": (1344, 224, 1, 1),
        "backbone.layer7.0.conv.6.weight": (448, 1344, 1, 1),
        "neck.downsample2.downsample.0.weight": (256, 44, 1, 1),
        "neck.downsample4.downsample.0.weight": (256, 448, 1, 1),
    },
    ("siamrpnpp", "alex"): {
        "backbone.features.0.weight": (96, 3, 11, 11),
        "backbone.features.0.bias": (96,),
        "backbone.features.14.weight": (256, 384, 3, 3),
        "backbone.features.15.running_var": (256,),
        "rpn_head.cls.conv_kernel.0.weight": (256, 256, 3, 3),
        "rpn_head.cls.head.3.weight": (10, 256, 1, 1),
        "rpn_head.loc.head.3.weight": (20, 256, 1, 1),
    },
    ("siamcar", "r50"): {
        "car_head.cls_tower.0.weight": (256, 256, 3, 3),
        "car_head.cls_tower.1.weight": (256,),
        "car_head.bbox_tower.9.weight": (256, 256, 3, 3),
        "car_head.bbox_tower.10.bias": (256,),
        "car_head.cls_logits.weight": (2, 256, 3, 3),
        "car_head.bbox_pred.weight": (4, 256, 3, 3),
        "car_head.centerness.weight": (1, 256, 3, 3),
        "car_head.centerness.bias": (1,),
        "down.weight": (768, 256, 1, 1),
        "down.bias": (256,),
    },
}

_CACHE: dict = {}


def _net(family: str, variant: str):
    if (family, variant) not in _CACHE:
        _CACHE[(family, variant)] = build_network(family, load_variant(family, variant).model).eval()
    return _CACHE[(family, variant)]


@pytest.mark.parametrize("key", list(COUNTS), ids=lambda k: "-".join(k))
def test_counts_and_shapes(key):
    net = _net(*key)
    state = net.state_dict()
    entries, nbt, params = COUNTS[key]
    assert len(state) == entries
    assert sum(k.endswith("num_batches_tracked") for k in state) == nbt
    assert sum(p.numel() for p in net.parameters()) == params
    for name, shape in SHAPES[key].items():
        assert tuple(state[name].shape) == shape, name
    prefixes = {k.split(".")[0] for k in state}
    expected = {"backbone", "car_head", "down", "neck"} if key[0] == "siamcar" else {"backbone", "rpn_head"}
    if key == ("siamrpnpp", "mobilev2") or key == ("siamrpnpp", "r50"):
        expected |= {"neck"}
    assert prefixes == expected
    if key == ("siamrpnpp", "mobilev2"):
        assert "rpn_head.cls_weight" not in state  # unweighted MultiRPN


@pytest.mark.parametrize("size,backbone_side,score", [(127, 6, None), (255, 22, 17), (287, 26, 21)])
def test_alex_feature_and_score_sizes(size, backbone_side, score):
    net = _net("siamrpnpp", "alex")
    with torch.no_grad():
        f = net.backbone(torch.rand(1, 3, size, size) * 255)
        assert tuple(f.shape) == (1, 256, backbone_side, backbone_side)
        if score:
            k = net.template(torch.rand(1, 3, 127, 127) * 255)
            out = net.track(torch.rand(1, 3, size, size) * 255, k)
            assert tuple(out["cls"].shape) == (1, 10, score, score)
            assert tuple(out["loc"].shape) == (1, 20, score, score)


def test_mobilev2_shapes_127_and_287():
    net = _net("siamrpnpp", "mobilev2")
    with torch.no_grad():
        z = net.features(torch.rand(1, 3, 127, 127) * 255)
        assert [tuple(t.shape) for t in z] == [(1, 256, 7, 7)] * 3
        raw = net.backbone(torch.rand(1, 3, 127, 127) * 255)
        assert [t.shape[1] for t in raw] == [44, 134, 448] and raw[0].shape[-1] == 15
        out = net.track(torch.rand(1, 3, 287, 287) * 255, net.rpn_head.kernels(z))
    assert tuple(out["cls"].shape) == (1, 10, 29, 29)


def test_r50_backbone_sizes_and_siamcar_maps():
    net = _net("siamcar", "r50")
    with torch.no_grad():
        feats = net.backbone(torch.rand(1, 3, 127, 127) * 255)
        assert [tuple(t.shape) for t in feats] == [(1, 512, 15, 15), (1, 1024, 15, 15), (1, 2048, 15, 15)]
        zf = net.template(torch.rand(1, 3, 127, 127) * 255)
        assert [tuple(t.shape) for t in zf] == [(1, 256, 7, 7)] * 3
        out = net.track(torch.rand(1, 3, 255, 255) * 255, zf)
    assert tuple(out["cls"].shape) == (1, 2, 25, 25)
    assert tuple(out["cen"].shape) == (1, 1, 25, 25)
    assert (out["loc"] > 0).all()  # exp output: distances


def test_xcorr_matches_loops():
    g = torch.Generator().manual_seed(0)
    x, k = torch.randn(2, 5, 9, 9, generator=g), torch.randn(2, 5, 3, 4, generator=g)
    torch.testing.assert_close(xcorr_depthwise(x, k), xcorr_depthwise_loops(x, k), rtol=1e-5, atol=1e-5)


def _official_state(net, seed=1):
    g = torch.Generator().manual_seed(seed)
    return {
        k: (torch.randn(v.shape, generator=g) if v.is_floating_point() else v.clone())
        for k, v in net.state_dict().items()
    }


@pytest.mark.parametrize("container", ["bare", "module", "snapshot", "safetensors", "no_counters"])
@pytest.mark.parametrize("key", [("siamrpnpp", "alex"), ("siamrpnpp", "mobilev2")], ids=lambda k: k[1])
def test_strict_load_of_official_containers(tmp_path, container, key):
    net = _net(*key)
    state = _official_state(net)
    if container == "bare":
        path = save_state_dict(state, tmp_path / "model.pth")
    elif container == "safetensors":
        path = save_state_dict(state, tmp_path / "model.safetensors")
    elif container == "no_counters":
        path = save_state_dict({k: v for k, v in state.items() if "num_batches" not in k}, tmp_path / "m.pth")
    else:
        wrapped = {f"module.{k}": v for k, v in state.items()} if container == "module" else state
        if container == "snapshot":
            wrapped = {
                "epoch": 20,
                "state_dict": {f"module.{k}": v for k, v in state.items()},
                "optimizer": {},
            }
        path = tmp_path / "checkpoint_e20.pth"
        torch.save(wrapped, path)
    fresh = build_network(key[0], load_variant(*key).model)
    assert load_weights(fresh, path, TRACKERS.entry(key[0])) == path
    got = fresh.state_dict()
    for k, v in state.items():
        if "num_batches" in k and container == "no_counters":
            continue
        assert torch.equal(got[k], v), k


def test_wrong_configuration_is_a_clear_mismatch(tmp_path):
    path = save_state_dict(_official_state(_net("siamrpnpp", "alex")), tmp_path / "alex.pth")
    with pytest.raises(CheckpointMismatchError, match="missing .*backbone.layer0"):
        load_weights(
            build_network("siamrpnpp", load_variant("siamrpnpp", "mobilev2").model),
            path,
            TRACKERS.entry("siamrpnpp"),
        )


def test_missing_official_weights_say_where_to_get_them():
    with pytest.raises(MissingWeightsError, match="MODEL_ZOO"):
        load_weights(_net("siamrpnpp", "alex"), "siamrpnpp/alex-pysot", TRACKERS.entry("siamrpnpp"))


def test_siamcar_snapshot_round_trip(tmp_path):
    net = _net("siamcar", "r50")
    state = _official_state(net, seed=3)
    torch.save(
        {"epoch": 20, "state_dict": state, "optimizer": {"state": {}, "param_groups": []}},
        tmp_path / "checkpoint_e20.pth",
    )
    fresh = build_network("siamcar", load_variant("siamcar", "r50").model)
    load_weights(fresh, tmp_path / "checkpoint_e20.pth", TRACKERS.entry("siamcar"))
    assert torch.equal(fresh.state_dict()["down.weight"], state["down.weight"])


def test_bundled_weights_are_the_default_of_siamrpnpp():
    from nighttrack.trackers import WEIGHTS, build_tracker

    spec = WEIGHTS["siamrpnpp/alex-narrow-day"]
    path = Path(__file__).resolve().parents[2] / "trackers" / spec.bundled
    if not path.is_file():
        pytest.skip("bundled tracker weights not in this checkout")
    t = build_tracker("siamrpnpp")
    assert t.variant == "alex-narrow"
    state = load_state_dict_file(path)
    own = t.net.state_dict()
    assert set(state) == set(own)
    key = "rpn_head.cls.head.3.weight"
    torch.testing.assert_close(own[key], state[key].float())
    assert path.stat().st_size < 15 * 2**20

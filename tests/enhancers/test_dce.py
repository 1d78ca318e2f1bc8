import shutil

import pytest
import torch
from nighttrack.enhancers import WEIGHTS, build_enhancer
from nighttrack.enhancers.dce import DCENet

from nighttrack.errors import CheckpointMismatchError, InputContractError, MissingWeightsError
from nighttrack.stage import pad_to_multiple
from nighttrack.weights import save_state_dict, weights_dir
from tests.conftest import shared_file
from tests.enhancers.helpers import synthetic_dark

OFFICIAL = ("weights", "zero_dce_pp", "Epoch99.pth")

# specs/enhancers.md §1.2: mean, std, min, max, x_r mean, pixel (10, 20), pixel (50, 100)
GOLDEN = {
    1: (0.463460, 0.077287, 0.092489, 0.616651, -0.245802,
        (0.346576, 0.325510, 0.316171), (0.508091, 0.476699, 0.547208)),
    12: (0.461157, 0.104806, 0.062127, 0.641452, -0.242736,
         (0.269866, 0.250345, 0.251461), (0.530198, 0.497933, 0.565831)),
}  # fmt: skip


def test_official_keys_shapes_and_parameter_count():
    sd = DCENet().state_dict()
    assert len(sd) == 28
    assert sum(v.numel() for v in sd.values()) == 10561
    assert tuple(sd["e_conv1.depth_conv.weight"].shape) == (3, 1, 3, 3)
    assert tuple(sd["e_conv5.point_conv.weight"].shape) == (32, 64, 1, 1)
    assert tuple(sd["e_conv7.point_conv.weight"].shape) == (3, 64, 1, 1)


@pytest.mark.parametrize("scale", [1, 12])
def test_official_checkpoint_reproduces_golden_values(scale):
    path = shared_file(*OFFICIAL)
    stage = build_enhancer("dce", weights=path, scale_factor=scale)
    x = synthetic_dark()
    assert abs(float(x.mean()) - 0.125999) < 1e-6
    with torch.no_grad():
        y = stage(x)
        _, r = stage.net(x)
    mean, std, lo, hi, r_mean, p1, p2 = GOLDEN[scale]
    got = [float(y.mean()), float(y.std()), float(y.min()), float(y.max()), float(r.mean())]
    assert got == pytest.approx([mean, std, lo, hi, r_mean], abs=1e-5)
    assert y[0, :, 10, 20].tolist() == pytest.approx(p1, abs=1e-5)
    assert y[0, :, 50, 100].tolist() == pytest.approx(p2, abs=1e-5)


def test_registered_official_weights_missing_then_cached():
    spec = WEIGHTS["dce/official"]
    with pytest.raises(MissingWeightsError, match="put it at .*zero_dce_pp_Epoch99.pth"):
        build_enhancer("dce", weights="dce/official")
    src = shared_file(*OFFICIAL)
    weights_dir().mkdir(parents=True, exist_ok=True)
    target = weights_dir() / spec.file
    shutil.copy(src, target)
    try:
        stage = build_enhancer("dce", weights="dce/official")
        assert stage.weights_path == target
    finally:
        target.unlink()


def test_bundled_weights_are_the_default():
    stage = build_enhancer("dce")
    assert stage.weights_path is not None and stage.weights_path.name == "dce_night.safetensors"
    with torch.no_grad():
        y = stage(synthetic_dark())
    assert float(y.mean()) > 0.25  # it brightens a dark image (mean 0.126)


def test_net_needs_multiples_but_stage_takes_any_size():
    net = DCENet(12)
    with pytest.raises(InputContractError, match="multiples of scale_factor 12"):
        net(torch.rand(1, 3, 127, 127))
    stage = build_enhancer("dce", weights="random", scale_factor=12)
    stage_small = build_enhancer("dce", weights="random", scale_factor=4)
    for h, w in [(127, 127), (287, 287), (5, 7), (12, 24)]:
        x = torch.rand(2, 3, h, w)
        with torch.no_grad():
            y = stage(x)
            stage_small(x)
        assert y.shape == x.shape and float(y.min()) >= 0 and float(y.max()) <= 1


def test_stage_pads_reflect_and_crops_like_manual():
    torch.manual_seed(0)
    stage = build_enhancer("dce", weights="random", scale_factor=12)
    x = torch.rand(1, 3, 127, 130)
    padded = torch.nn.functional.pad(x, (0, 2, 0, 5), mode="reflect")
    with torch.no_grad():
        manual = stage.net(padded)[0][..., :127, :130].clamp(0, 1)
        assert torch.equal(stage(x), manual)


def test_pad_to_multiple_rules():
    x = torch.rand(1, 3, 24, 25)
    y, h, w = pad_to_multiple(x, 12)
    assert (h, w) == (24, 25) and y.shape[-2:] == (24, 36)
    z, _, _ = pad_to_multiple(torch.rand(1, 3, 3, 3), 12)  # reflect impossible: replicate
    assert z.shape[-2:] == (12, 12) and torch.all(z[..., 3:, :] == z[..., 2:3, :])
    with pytest.raises(InputContractError, match="pad_mode"):
        pad_to_multiple(x, 12, "zeros")


def test_wrong_checkpoint_names_keys(tmp_path):
    sd = DCENet().state_dict()
    sd["extra.weight"] = torch.zeros(1)
    del sd["e_conv3.point_conv.bias"]
    sd["e_conv1.point_conv.weight"] = torch.zeros(32, 3, 3, 3)
    path = save_state_dict(sd, tmp_path / "bad.pth")
    with pytest.raises(CheckpointMismatchError) as info:
        build_enhancer("dce", weights=path)
    text = str(info.value)
    assert "missing 1: e_conv3.point_conv.bias" in text
    assert "unexpected 1: extra.weight" in text
    assert "e_conv1.point_conv.weight (32, 3, 3, 3) vs (32, 3, 1, 1)" in text


@pytest.mark.parametrize("wrap", ["state_dict", "module", "safetensors"])
def test_containers_prefixes_and_safetensors(tmp_path, wrap):
    torch.manual_seed(1)
    ref = DCENet().state_dict()
    if wrap == "safetensors":
        path = save_state_dict(ref, tmp_path / "w.safetensors")
    else:
        obj = (
            {"state_dict": ref, "epoch": 3}
            if wrap == "state_dict"
            else {f"module.{k}": v for k, v in ref.items()}
        )
        path = tmp_path / "w.pth"
        torch.save(obj, path)
    stage = build_enhancer("dce", weights=path)
    for k, v in stage.net.state_dict().items():
        assert torch.equal(v, ref[k])


def test_bundled_weights_match_their_registered_sha256():
    from nighttrack.weights import sha256_file

    stage = build_enhancer("dce")
    assert sha256_file(stage.weights_path) == WEIGHTS["dce/night"].sha256
    assert (stage.weights_path.parent / "dce_night.md").is_file()
    old = WEIGHTS["dce/nighttrack"]  # the first bundled weights stay available by name
    assert sha256_file(stage.weights_path.parent / old.file) == old.sha256

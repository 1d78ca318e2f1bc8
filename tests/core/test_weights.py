import pytest
import torch
from torch import nn

from nighttrack.errors import CheckpointError, CheckpointMismatchError, MissingWeightsError, UnknownNameError
from nighttrack.registry import Entry
from nighttrack.weights import (
    WeightsSpec,
    load_state_dict_file,
    load_strict,
    load_weights,
    resolve_weights,
    save_state_dict,
    unwrap_state_dict,
    weights_dir,
)


def _net():
    torch.manual_seed(0)
    return nn.Sequential(nn.Conv2d(3, 4, 3), nn.ReLU(), nn.Conv2d(4, 2, 1))


@pytest.mark.parametrize(
    "wrap",
    [
        lambda s: s,
        lambda s: {"params": s},
        lambda s: {"epoch": 3, "state_dict": s, "optimizer": {}},
        lambda s: {"state_dict": {f"module.{k}": v for k, v in s.items()}},
        lambda s: {"model": {f"_orig_mod.{k}": v for k, v in s.items()}},
    ],
)
def test_containers_unwrap_and_load_strictly(tmp_path, wrap):
    src, dst = _net(), nn.Sequential(nn.Conv2d(3, 4, 3), nn.ReLU(), nn.Conv2d(4, 2, 1))
    path = tmp_path / "ck.pth"
    torch.save(wrap(src.state_dict()), path)
    load_weights(dst, path, Entry("test", "nighttrack.stage:Identity"))
    for a, b in zip(src.state_dict().values(), dst.state_dict().values()):
        assert torch.equal(a, b)


def _drop_second(state, net, source):
    """A family filter hook for the test: the file has an extra layer the network does not."""
    return {k: v for k, v in state.items() if not k.startswith("2.")}


def test_one_loader_with_a_family_filter_hook_random_and_default(tmp_path):
    src = _net()
    path = save_state_dict(src, tmp_path / "three.pth")
    small = nn.Sequential(nn.Conv2d(3, 4, 3))
    plain = Entry("plain", "nighttrack.stage:Identity", kind="test")
    with pytest.raises(CheckpointMismatchError, match="unexpected 2: 2.weight"):
        load_weights(small, path, plain)
    hooked = Entry("hooked", "nighttrack.stage:Identity", kind="test", filter=_drop_second)
    assert load_weights(small, path, hooked) == path
    assert torch.equal(small[0].weight, src[0].weight)
    spec = WeightsSpec("hooked/file", "three.pth")
    with_default = Entry("d", "x:y", kind="test", weights=(spec,), default_weights={"v": "hooked/file"})
    assert with_default.default_for("v") == "hooked/file" and with_default.default_for(None) is None
    before = small[0].weight.clone()
    assert load_weights(small, "random", with_default, variant="v") is None  # RANDOM: nothing loaded
    assert load_weights(small, None, plain) is None  # no default: random init, logged
    assert torch.equal(small[0].weight, before)


def test_safetensors_and_half(tmp_path):
    src, dst = _net(), nn.Sequential(nn.Conv2d(3, 4, 3), nn.ReLU(), nn.Conv2d(4, 2, 1))
    path = save_state_dict(src, tmp_path / "w.safetensors", half=True)
    state = unwrap_state_dict(load_state_dict_file(path))
    assert state["0.weight"].dtype == torch.float16
    load_strict(dst, state)
    assert torch.allclose(dst[0].weight, src[0].weight, atol=1e-3)


def test_mismatch_names_missing_unexpected_and_misshaped():
    state = dict(_net().state_dict())
    state["2.weight"] = torch.zeros(5, 4, 1, 1)
    state["extra.bias"] = torch.zeros(1)
    del state["0.bias"]
    with pytest.raises(CheckpointMismatchError) as info:
        load_strict(_net(), state, source="bad.pth")
    text = str(info.value)
    assert "bad.pth" in text and "missing 1: 0.bias" in text
    assert "unexpected 1: extra.bias" in text and "2.weight (5, 4, 1, 1) vs (2, 4, 1, 1)" in text


def test_unsafe_pickle_is_refused(tmp_path):
    path = tmp_path / "evil.pth"
    torch.save({"obj": object()}, path)
    with pytest.raises(CheckpointError, match="evil.pth"):
        load_state_dict_file(path)


def test_registered_but_missing_says_where(tmp_path):
    table = {"x/official": WeightsSpec("x/official", "x.pth", url="https://example.org/x.pth", license="MIT")}
    with pytest.raises(MissingWeightsError) as info:
        resolve_weights("x/official", table, "enhancer x")
    text = str(info.value)
    assert "https://example.org/x.pth" in text and str(weights_dir() / "x.pth") in text
    with pytest.raises(UnknownNameError):
        resolve_weights("y", table, "enhancer x")
    with pytest.raises(MissingWeightsError, match="not found"):
        resolve_weights(tmp_path / "nope.pth", table, "enhancer x")
    assert resolve_weights(None, table, "enhancer x") is None


def test_cached_file_with_wrong_sha_is_refused():
    weights_dir().mkdir(parents=True, exist_ok=True)
    (weights_dir() / "y.pth").write_bytes(b"abc")
    table = {"y": WeightsSpec("y", "y.pth", sha256="0" * 64)}
    with pytest.raises(CheckpointError, match="sha256"):
        resolve_weights("y", table, "k")

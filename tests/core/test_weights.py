import pytest
import torch
from torch import nn

from nighttrack.errors import CheckpointError, CheckpointMismatchError, MissingWeightsError, UnknownNameError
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
    load_weights(dst, path, {}, "test")
    for a, b in zip(src.state_dict().values(), dst.state_dict().values()):
        assert torch.equal(a, b)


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

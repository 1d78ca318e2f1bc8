"""Stages and builders: official/native resolution handling, weights, mismatch messages, references."""

from __future__ import annotations

import pytest
import torch

from nighttrack.denoisers import DENOISERS, build_denoiser, list_denoisers
from nighttrack.denoisers.cgd import CGD
from nighttrack.denoisers.config import get_config
from nighttrack.denoisers.stage import CGDStage, official_pad_size, resize
from nighttrack.errors import CheckpointMismatchError, ConfigError, InputContractError
from nighttrack.stage import pad_to_multiple
from nighttrack.weights import save_state_dict


def _tiny_stage(**kw) -> CGDStage:
    torch.manual_seed(0)
    return build_denoiser("cgd", weights="random", config="tiny", **kw)


def test_registry_names():
    names = {"none", "cgd", "cgd-mkcr", "cgd-nrtc", "nlm", "bilateral", "unsharp", "dncnn", "restormer"}
    assert names <= set(list_denoisers())
    assert DENOISERS.canonical("cgd-full") == "cgd"


@pytest.mark.parametrize("size", [127, 255, 287, 256])
def test_official_resolution_matches_manual_pipeline(size):
    stage = _tiny_stage(resolution="official", channels_last=False)
    x = torch.rand(1, 3, size, size)
    padded = official_pad_size(size)
    assert padded == {127: 128, 255: 256, 287: 288, 256: 256}[size]
    y, _, _ = pad_to_multiple(x, 8)
    assert y.shape[2:] == (padded, padded)
    with torch.no_grad():
        if padded != 256:
            expect = resize(stage.net(resize(y, 256, 256)), padded, padded)
        else:
            expect = stage.net(y)
        out = stage(x)
    expect = expect[:, :, :size, :size].clamp(0, 1)
    assert out.shape == x.shape and torch.allclose(out, expect, atol=1e-6)
    assert out.min() >= 0 and out.max() <= 1


def test_native_resolution_and_height_only_quirk():
    stage = _tiny_stage(resolution="native")
    x = torch.rand(2, 3, 127, 61)
    with torch.no_grad():
        out = stage(x)
        direct = stage.net(pad_to_multiple(x, 4)[0])[:, :, :127, :61].clamp(0, 1)
    assert torch.allclose(out, direct, atol=1e-5)
    fixed = _tiny_stage(resolution="official")
    quirk = _tiny_stage(resolution="official", quirks=("height-only-resize",))
    x = torch.rand(1, 3, 256, 128)  # 256 high, 128 wide: the official code does not resize it
    with torch.no_grad():
        assert not torch.allclose(fixed(x), quirk(x))
        assert torch.allclose(quirk(x), quirk.net(x).clamp(0, 1), atol=1e-6)


def test_half_resolution_adds_the_doubled_correction():
    stage = _tiny_stage(resolution="half", channels_last=False)
    x = torch.rand(1, 3, 127, 61)
    with torch.no_grad():
        out = stage(x)
        padded, _, _ = pad_to_multiple(x, 8)
        assert padded.shape[2:] == (128, 64)
        small = torch.nn.functional.avg_pool2d(padded, 2)
        correction = stage.net(small) - small
        up = torch.nn.functional.interpolate(correction, scale_factor=2, mode="bilinear", align_corners=False)
        direct = (padded + up)[:, :, :127, :61].clamp(0, 1)
    assert out.shape == x.shape
    assert torch.allclose(out, direct, atol=1e-5)
    # a network that returns its input changes nothing at half resolution: full-size detail passes
    stage._run = lambda y: y
    with torch.no_grad():
        assert torch.allclose(stage(x), x, atol=1e-6)
    with pytest.raises(InputContractError, match="resolution"):
        _tiny_stage(resolution="tenth")


@pytest.mark.parametrize(
    ("resolution", "factor", "other"), [("quarter", 4, "half"), ("eighth", 8, "quarter")]
)
def test_reduced_resolution_adds_the_upsampled_correction(resolution, factor, other):
    stage = _tiny_stage(resolution=resolution, channels_last=False)
    x = torch.rand(1, 3, 127, 61)
    with torch.no_grad():
        out = stage(x)
        padded = pad_to_multiple(x, 4 * factor)[0]  # the network needs multiples of 4 at the reduced size
        small = torch.nn.functional.avg_pool2d(padded, factor)
        correction = stage.net(small) - small
        up = torch.nn.functional.interpolate(
            correction, scale_factor=factor, mode="bilinear", align_corners=False
        )
        direct = (padded + up)[:, :, :127, :61].clamp(0, 1)
    assert out.shape == x.shape and torch.allclose(out, direct, atol=1e-5)
    assert not torch.allclose(out, _tiny_stage(resolution=other, channels_last=False)(x), atol=1e-3)


def test_latent_options_and_official_mode():
    with torch.no_grad():
        x = torch.rand(1, 3, 64, 64)
        mean = _tiny_stage()
        assert torch.equal(mean(x), mean(x))
        a, b = _tiny_stage(latent="sample", seed=3), _tiny_stage(latent="sample", seed=3)
        assert torch.equal(a(x), b(x)) and not torch.equal(a(x), a(x))
        official = _tiny_stage(official=True)
        assert official.resolution == "official" and official.net.latent == "sample"
        assert official.net.generator is None  # torch's global RNG, as the official code
        torch.manual_seed(9)
        first = official(x)
        torch.manual_seed(9)
        assert torch.equal(first, official(x))
        ens = _tiny_stage(latent="ensemble:2", seed=1)
        assert ens(x).shape == x.shape


def test_bf16_close_to_fp32():
    x = torch.rand(1, 3, 64, 64)
    with torch.no_grad():
        a = _tiny_stage()(x)
        b = _tiny_stage(precision="bf16")(x)
    assert b.dtype == torch.float32 and (a - b).abs().max() < 0.1


def test_weights_round_trip_identify_and_mismatch(tmp_path):
    torch.manual_seed(0)
    net = CGD(get_config("tiny", mkcr=True, nrtc=False))
    path = save_state_dict(net, tmp_path / "mkcr.safetensors")
    stage = build_denoiser("cgd-mkcr", weights=path)  # configuration recognised from the keys
    assert stage.net.config.name == "tiny" and stage.net.config.variant == "mkcr" and stage.name == "cgd-mkcr"
    assert torch.equal(stage.net.ce.expand.weight, net.ce.expand.weight)
    assert not hasattr(stage.net, "pe")  # inference: DPE dropped (it was in the file)
    wrapped = tmp_path / "wrapped.pth"
    torch.save({"params": {"module." + k: v for k, v in net.state_dict().items()}}, wrapped)
    assert build_denoiser("cgd", weights=wrapped, variant="mkcr").net.config.variant == "mkcr"
    with pytest.raises(
        CheckpointMismatchError, match=r"missing .*ce\.ce1.*it is configuration tiny \(variant mkcr"
    ):
        build_denoiser("cgd", weights=path, config="tiny", variant="full")
    with pytest.raises(CheckpointMismatchError, match="mis-shaped"):
        build_denoiser("cgd", weights=path, config="small", variant="mkcr")


def test_official_checkpoint_strict_load(tmp_path):
    from tests.denoisers.test_cgd import appendix_a

    state = {k: torch.randn(s) * 0.01 for k, s in appendix_a()}
    path = tmp_path / "model.pth"
    torch.save({"params": state}, path)
    stage = build_denoiser("cgd", weights=path)
    assert stage.net.config.name == "official" and stage.resolution == "official"
    assert torch.equal(stage.net.refinement.down.weight, state["refinement.down.weight"])
    trainable = build_denoiser("cgd", weights=path, train=True)
    assert len(trainable.net.state_dict()) == 222
    del state["pe.expand.0.bias"]
    torch.save({"params": state}, path)
    with pytest.raises(CheckpointMismatchError, match="pe.expand.0.bias"):
        build_denoiser("cgd", weights=path, config="official", train=True)


def test_input_errors():
    stage = _tiny_stage()
    with pytest.raises(InputContractError, match="divide by 255"):
        stage(torch.rand(1, 3, 32, 32) * 255)
    with pytest.raises(InputContractError, match="N x 3 x H x W"):
        stage(torch.rand(1, 1, 32, 32))
    with pytest.raises(InputContractError, match="float"):
        stage(torch.zeros(1, 3, 32, 32, dtype=torch.uint8))
    with pytest.raises(InputContractError, match="resolution"):
        _tiny_stage(resolution="tenth")
    with pytest.raises(InputContractError, match="quirks"):
        _tiny_stage(quirks=("bgr",))
    with pytest.raises(InputContractError, match="latent"):
        _tiny_stage(latent="median")
    with pytest.raises(InputContractError, match="contradicts"):
        build_denoiser("cgd", weights="random", config="tiny", variant="mkcr", mkcr=False)
    with pytest.raises(ConfigError, match="unknown option"):
        build_denoiser("nlm", strength=3)
    with pytest.raises(InputContractError, match="no weights"):
        build_denoiser("bilateral", weights="x.pth")


@pytest.mark.parametrize("name", ["nlm", "bilateral"])
def test_classical_denoisers_reduce_noise(name):
    torch.manual_seed(0)
    clean = torch.linspace(0.2, 0.8, 48).view(1, 1, 1, 48).expand(1, 3, 48, 48).contiguous()
    noisy = (clean + 0.08 * torch.randn_like(clean)).clamp(0, 1)
    out = build_denoiser(name)(noisy)
    assert out.shape == noisy.shape and out.dtype == noisy.dtype
    assert ((out - clean) ** 2).mean() < 0.5 * ((noisy - clean) ** 2).mean()


def test_unsharp_sharpens_luma_only():
    from nighttrack.denoisers.reference import unsharp_luma

    # a soft vertical edge between two colours, inside (0, 1) so nothing clamps
    ramp = torch.sigmoid(torch.linspace(-12, 12, 32)).view(1, 1, 1, 32)
    a, b = torch.tensor([0.3, 0.35, 0.4]).view(1, 3, 1, 1), torch.tensor([0.55, 0.6, 0.5]).view(1, 3, 1, 1)
    x = (a + (b - a) * ramp).expand(1, 3, 16, 32).contiguous()
    stage = build_denoiser("unsharp", amount=0.6, sigma=1.5)
    out = stage(x)
    assert torch.equal(out, unsharp_luma(x, 0.6, 1.5)) and out.shape == x.shape
    luma = lambda t: 0.299 * t[:, 0] + 0.587 * t[:, 1] + 0.114 * t[:, 2]  # noqa: E731
    d_in, d_out = luma(x).diff(dim=-1), luma(out).diff(dim=-1)
    assert d_out.abs().max() > 1.05 * d_in.abs().max()  # the edge is steeper
    # the same detail on R, G and B: colour differences (chroma) untouched
    assert torch.allclose(out[:, 0] - out[:, 1], x[:, 0] - x[:, 1], atol=1e-6)
    assert torch.allclose(out[:, 2] - out[:, 1], x[:, 2] - x[:, 1], atol=1e-6)
    flat = torch.full((1, 3, 9, 9), 0.4)
    assert torch.allclose(stage(flat), flat) and torch.equal(build_denoiser("unsharp", amount=0.0)(x), x)
    with pytest.raises(ConfigError, match="denoiser unsharp: option sigma must be > 0, got 0"):
        build_denoiser("unsharp", sigma=0)  # its documented range, checked where options are read


@pytest.mark.parametrize("name,opts", [("dncnn", {"depth": 4, "features": 8}), ("restormer", {"dim": 8})])
def test_learned_references_shapes(name, opts, tmp_path):
    if name == "restormer":
        opts = {**opts, "num_blocks": (1, 1, 1, 1), "num_refinement_blocks": 1}
    torch.manual_seed(0)
    stage = build_denoiser(name, weights="random", **opts)
    with torch.no_grad():
        out = stage(torch.rand(1, 3, 37, 29))
    assert out.shape == (1, 3, 37, 29)
    path = save_state_dict(stage.net, tmp_path / f"{name}.pt")
    again = build_denoiser(name, weights=path, **opts)
    assert all(
        torch.equal(a, b) for a, b in zip(again.net.state_dict().values(), stage.net.state_dict().values())
    )


def test_restormer_full_size_parameter_count():
    from nighttrack.denoisers.restormer import Restormer

    with torch.device("meta"):
        net = Restormer()
    assert sum(p.numel() for p in net.parameters()) == 26_111_668


@pytest.mark.parametrize("name,variant", [("cgd", "full"), ("cgd-mkcr", "mkcr"), ("cgd-nrtc", "nrtc")])
def test_bundled_weights(name, variant):
    from nighttrack.denoisers.build import bundled_weights_present
    from nighttrack.denoisers.family import DEFAULT_WEIGHTS, WEIGHTS

    if not bundled_weights_present().get(DEFAULT_WEIGHTS[variant]):
        pytest.skip("bundled weights not built yet")
    from nighttrack.denoisers.config import get_config

    stage = build_denoiser(name)
    arch = WEIGHTS[DEFAULT_WEIGHTS[variant]].architecture  # what the default was trained as
    assert stage.net.config.name == arch["config"] and stage.net.config.variant == variant
    assert stage.resolution == arch.get("resolution", get_config(arch["config"]).resolution)
    assert stage.weights_source.endswith(WEIGHTS[DEFAULT_WEIGHTS[variant]].file)
    torch.manual_seed(0)
    clean = torch.linspace(0.2, 0.8, 64).view(1, 1, 1, 64).expand(1, 3, 64, 64).contiguous()
    noisy = (clean + 0.1 * torch.randn_like(clean)).clamp(0, 1)
    with torch.no_grad():
        out = stage(noisy)
    # Trained for the tracker (a feature term, correction at a quarter of the size): on white noise it
    # is no pixel denoiser (weights/README.md: +0.4 dB on its own val pairs), but it changes the crop,
    # and only by a bounded correction.
    assert float((out - noisy).abs().max()) > 1e-3
    assert ((out - clean) ** 2).mean() < 1.2 * ((noisy - clean) ** 2).mean()
    from pathlib import Path

    total = sum(p.stat().st_size for p in (Path(stage.weights_source).parent).glob("*.safetensors"))
    assert total < 10e6


@pytest.mark.parametrize("name", ["cgd/small-fast", "cgd/small-fast-mkcr", "cgd/small-fast-nrtc"])
def test_small_fast_weights(name):
    from nighttrack.denoisers.build import bundled_weights_present

    if not bundled_weights_present().get(name):
        pytest.skip("bundled weights not built yet")
    stage = build_denoiser("cgd", weights=name)  # the variant comes from the registration
    assert stage.resolution == "eighth" and stage.net.config.name == "small-fast"
    assert stage.net.config.condition_input == 16 and stage.net.config.decoder_blocks == (0, 0)
    for size in (127, 287):  # the template and the search crop: 4 x 4 and 9 x 9 condition maps
        x = torch.rand(1, 3, size, size)
        with torch.no_grad():
            out = stage(x)
        assert out.shape == x.shape and float((out - x).abs().max()) > 1e-4


def test_eighth_weights_select_their_resolution():
    from nighttrack.denoisers.build import bundled_weights_present

    if not bundled_weights_present().get("cgd/small-eighth"):
        pytest.skip("bundled weights not built yet")
    stage = build_denoiser("cgd", weights="cgd/small-eighth")
    assert stage.resolution == "eighth" and stage.net.config.name == "small"
    assert build_denoiser("cgd", weights="cgd/small-eighth", resolution="quarter").resolution == "quarter"
    x = torch.rand(1, 3, 127, 127)
    with torch.no_grad():
        out = stage(x)
    assert out.shape == x.shape and float((out - x).abs().max()) > 1e-4

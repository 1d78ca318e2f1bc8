"""CGDenoiser network: official keys, parity with a straightforward forward, latent modes, variants."""

from __future__ import annotations

import re

import pytest
import torch

from nighttrack.denoisers.cgd import CGD, parse_latent
from nighttrack.denoisers.config import get_config
from nighttrack.denoisers.eager import reference_forward
from nighttrack.errors import ConfigError, InputContractError, UnknownNameError
from tests.conftest import shared_file


def _perturbed(cfg, seed=0):
    torch.manual_seed(seed)
    net = CGD(cfg).eval()
    with torch.no_grad():  # move off the default init so ReLUs and temperatures matter
        for p in net.parameters():
            p.add_(torch.randn_like(p) * 0.02)
    return net


def appendix_a() -> list[tuple[str, tuple[int, ...]]]:
    text = shared_file("specs", "cgdenoiser.md").read_text()
    part = text.split("## Appendix A", 1)[1]
    rows = re.findall(r"^\| `([^`]+)` \| \(([\d, ]+)\) \|$", part, flags=re.M)
    return [(k, tuple(int(v) for v in s.replace(" ", "").strip(",").split(","))) for k, s in rows]


def test_official_state_dict_is_appendix_a():
    rows = appendix_a()
    assert len(rows) == 222
    with torch.device("meta"):
        net = CGD(get_config("official"))
    own = [(k, tuple(v.shape)) for k, v in net.state_dict().items()]
    assert own == rows  # same keys, same shapes, same order
    assert sum(v.numel() for v in net.state_dict().values()) == 8_902_594
    assert len(list(net.buffers())) == 0


@pytest.mark.parametrize("variant", ["full", "mkcr", "nrtc"])
def test_tiny_matches_reference_forward(variant):
    flags = {"full": (True, True), "mkcr": (True, False), "nrtc": (False, True)}[variant]
    cfg = get_config("tiny", mkcr=flags[0], nrtc=flags[1])
    net = _perturbed(cfg)
    x = torch.rand(2, 3, 256, 256)
    z_x, z_k = net.sample_latents(2, 256, 256, x.device)
    with torch.no_grad():
        ours = net(x, z_x, z_k)
        ref = reference_forward(net.state_dict(), cfg, x, z_x, z_k)
    assert ours.shape == (2, 3, 256, 256)
    assert torch.allclose(ours, ref, atol=1e-5 * max(1.0, ref.abs().max().item()), rtol=0)
    if not cfg.mkcr:  # NRTC only: the output is the pre-denoised image
        assert not hasattr(net, "kernel_learner") and not hasattr(net, "refinement")


@pytest.mark.parametrize("variant", ["full", "mkcr", "nrtc"])
def test_small_fast_matches_reference_forward(variant):
    # small-fast: no decoder blocks (identity stages), a 16 x 16 kernel-learner input (two strided convs);
    # a 64 x 64 input gives the 16 x 16 condition map the reference's kernel learner reads directly
    flags = {"full": (True, True), "mkcr": (True, False), "nrtc": (False, True)}[variant]
    cfg = get_config("small-fast", mkcr=flags[0], nrtc=flags[1])
    net = _perturbed(cfg, seed=1)
    assert not any(k.startswith("residual_decoder.rd") for k in net.state_dict())
    if cfg.mkcr:
        assert len(net.kernel_learner.condition_kernelize) == 4  # two convs, each with its ReLU
    x = torch.rand(2, 3, 64, 64)
    z_x, z_k = net.sample_latents(2, 64, 64, x.device)
    with torch.no_grad():
        ours = net(x, z_x, z_k)
        ref = reference_forward(net.state_dict(), cfg, x, z_x, z_k)
    assert torch.allclose(ours, ref, atol=1e-5 * max(1.0, ref.abs().max().item()), rtol=0)
    with torch.no_grad():  # any size: the condition map is resized to 16 x 16 for the kernel learner
        assert net(torch.rand(1, 3, 36, 44)).shape == (1, 3, 36, 44)


def test_zero_blocks_are_the_identity():
    from nighttrack.denoisers.blocks import ResidualBlocks

    x = torch.rand(1, 8, 6, 6)
    assert ResidualBlocks(8, 0)(x) is x  # not x + x: a stage with no blocks adds nothing


def test_official_config_matches_reference_forward():
    cfg = get_config("official", with_pe=False)
    torch.manual_seed(1)
    net = CGD(cfg).eval()  # default init keeps outputs near the input range: the 1e-5 bound applies as is
    x = torch.rand(1, 3, 256, 256)
    z_x, z_k = net.sample_latents(1, 256, 256, x.device)
    with torch.no_grad():
        ours = net(x, z_x, z_k)
        ref = reference_forward(net.state_dict(), cfg, x, z_x, z_k)
    assert (ours - ref).abs().max().item() <= 1e-5 * max(1.0, ref.abs().max().item())


def test_latent_modes():
    cfg = get_config("tiny", with_pe=False)
    net = _perturbed(cfg)
    x = torch.rand(1, 3, 64, 64)
    with torch.no_grad():
        mean = net(x)
        zeros = net(x, torch.zeros(1, 48, 16, 16), torch.zeros(1, 60, 3, 3))
        assert torch.equal(mean, zeros)
        assert torch.equal(net(x), mean)  # deterministic
        net.latent, net.generator = "sample", torch.Generator().manual_seed(5)
        s1 = net(x)
        g = torch.Generator().manual_seed(5)
        z_x = torch.randn(1, 48, 16, 16, generator=g)  # the official order: z_x first, then z_k
        z_k = torch.randn(1, 60, 3, 3, generator=g)
        assert torch.allclose(s1, net(x, z_x, z_k), atol=1e-6)
        assert not torch.allclose(s1, mean)
        net.latent, net.generator = "ensemble:3", torch.Generator().manual_seed(7)
        ens = net(x)
        g = torch.Generator().manual_seed(7)
        outs = []
        for _ in range(3):
            zx = torch.randn(1, 48, 16, 16, generator=g)
            zk = torch.randn(1, 60, 3, 3, generator=g)
            outs.append(net(x, zx, zk))
        assert torch.allclose(ens, torch.stack(outs).mean(0), atol=1e-6)


def test_native_sizes_and_training_pass():
    cfg = get_config("tiny")
    net = _perturbed(cfg)
    for h, w in ((128, 128), (96, 160), (288, 288)):
        x = torch.rand(1, 3, h, w)
        assert net(x).shape == (1, 3, h, w)
    clean, noisy = torch.rand(2, 3, 128, 128), torch.rand(2, 3, 128, 128)
    out, kl = net.forward_train(clean, noisy, generator=torch.Generator().manual_seed(0))
    assert out.shape == clean.shape and kl.ndim == 0 and kl.item() > 0
    loss = ((out - clean) ** 2).sum() + 100 * kl
    loss.backward()
    assert net.pe.map_extract_miu[0].weight.grad is not None
    assert net.kernel_learner.fc1.weight.grad.abs().sum() > 0


def test_errors():
    net = CGD(get_config("tiny", with_pe=False))
    with pytest.raises(InputContractError, match="multiples of 4"):
        net(torch.rand(1, 3, 30, 32))
    with pytest.raises(InputContractError, match="N x 3 x H x W"):
        net(torch.rand(3, 32, 32))
    with pytest.raises(InputContractError, match="float"):
        net(torch.zeros(1, 3, 32, 32, dtype=torch.uint8))
    with pytest.raises(InputContractError, match="z_x: expected shape"):
        net(torch.rand(1, 3, 32, 32), torch.zeros(1, 48, 4, 4), torch.zeros(1, 60, 3, 3))
    with pytest.raises(InputContractError, match="without the posterior"):
        net.forward_train(torch.rand(1, 3, 32, 32), torch.rand(1, 3, 32, 32))
    with pytest.raises(InputContractError, match="ensemble:K"):
        parse_latent("ensemble:0")
    with pytest.raises(ConfigError, match="unknown option"):
        get_config("tiny", width=3)
    with pytest.raises(UnknownNameError, match="did you mean 'small'"):
        get_config("smal")
    with pytest.raises(ConfigError, match="heads"):
        get_config("tiny", num_heads=3)
    with pytest.raises(ConfigError, match="condition_input must be 16 or 64"):
        get_config("small-fast", condition_input=32)

"""CGDenoiser, the conditional generative denoiser (IROS 2024), in data-flow order.

Official attribute names throughout (``ce``, ``residual_decoder``, ``kernel_learner``, ``refinement``,
``pe``), so the released ``{'params': state_dict}`` file (222 keys, spec Appendix A) loads with
``strict=True`` into ``CGD(get_config("official"))``.

Data flow for a noisy image n_x (N x 3 x H x W, RGB in [0, 1], H and W multiples of 4):

1. ``ce`` (NRTC): n_x -> condition map, N x 16*dim x H/4 x W/4.
2. ``residual_decoder``: [condition, z_x] -> noise map x (N x 3 x H x W); d_x = n_x - x.
3. ``kernel_learner``: [z_k, condition] -> kernel stack k, N x 3*kernel_num x 3 x 3.
4. ``refinement`` (MKCR): 20 per-sample depthwise 3x3 filterings of d_x, mixed with d_x by a learned
   1x1 (ConvTranspose2d) integration -> D_x, the output (no clamp inside the network).
5. ``pe`` (DPE, training only): clean image -> posterior samples (z_x, z_k) and their KL to N(0, I).

Latents z_x (N x 48 x H/4 x W/4) and z_k (N x 3*kernel_num x 3 x 3) can be passed in; otherwise
``latent`` decides: ``mean`` (zeros: the prior mean, deterministic; default), ``sample`` (N(0, I) drawn
z_x first, then z_k, as the official code does, from ``generator`` or torch's global RNG) or
``ensemble:K`` (the mean of the outputs for K samples; NRTC runs once).

Size-agnostic ("native") extension: the two fixed strided stacks (the kernel learner's
``condition_kernelize`` and the DPE's kernel branch) were built for a 64 x 64 condition map and a
256 x 256 clean image. When the input has another size, the condition map entering the kernel learner
is resized to ``condition_input`` (64 x 64; 16 x 16 in ``small-fast``) and the clean image entering the
DPE kernel branch to ``pe_kernel_input`` (bilinear; antialiased when shrinking), so official weights
still apply. At 256 x 256 nothing changes.
Everything else is fully convolutional.

Ablation variants (``CGDConfig.mkcr`` / ``nrtc``):

* ``mkcr=False``: no kernel learner and no MKCR; the output is d_x. The DPE has no kernel branch.
* ``nrtc=False``: ``ce`` is :class:`PlainEncoder`: expand (3x3 conv 3->dim) -> GELU -> ``down1``
  (conv, pixel-unshuffle 2, conv: dim -> 4 dim at H/2) -> GELU -> ``down2`` (4 dim -> 16 dim at H/4).
  Same condition shape, no transformer blocks, no nested pixel-unshuffle shortcuts.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

from ..errors import InputContractError
from .blocks import PixelUnshuffle, ResidualBlocks
from .config import CGDConfig

#: Channels of z_x: the 3-channel noise-map posterior after pixel-unshuffle by 4.
ZX_CHANNELS = 48
#: Spatial size of the image the DPE's kernelize stack was built for.
KERNELIZE_INPUT = 256


def _resize(x: torch.Tensor, size: int) -> torch.Tensor:
    """Resize a map to size x size (bilinear, align_corners=False, antialias only when shrinking)."""
    if x.shape[-2] == size and x.shape[-1] == size:
        return x
    if x.shape[-2] > size or x.shape[-1] > size:  # antialiased shrinking (fp32: no bf16 kernel for it)
        y = F.interpolate(x.float(), size=(size, size), mode="bilinear", align_corners=False, antialias=True)
        return y.to(x.dtype)
    return F.interpolate(x, size=(size, size), mode="bilinear", align_corners=False)


def _memory_format(x: torch.Tensor) -> torch.memory_format:
    """channels_last for a channels-last 4-d tensor (that is not also NCHW-contiguous), else contiguous."""
    if x.ndim == 4 and x.is_contiguous(memory_format=torch.channels_last) and not x.is_contiguous():
        return torch.channels_last
    return torch.contiguous_format


class Downsample(nn.Module):
    """CGD downsampling: conv d->d, unshuffle 2, conv 4d->4d (3x3, bias); (d, H, W) -> (4d, H/2, W/2)."""

    def __init__(self, dim: int):
        super().__init__()
        self.body = nn.Sequential(
            nn.Conv2d(dim, dim, 3, padding=1), PixelUnshuffle(2), nn.Conv2d(4 * dim, 4 * dim, 3, padding=1)
        )

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.body(x)


class Upsample(nn.Module):
    """CGD's upsampling: conv d->d, pixel-shuffle 2, conv d/4->d/4 (3x3, bias): (d, H, W) -> (d/4, 2H, 2W)."""

    def __init__(self, dim: int):
        super().__init__()
        self.body = nn.Sequential(
            nn.Conv2d(dim, dim, 3, padding=1), nn.PixelShuffle(2), nn.Conv2d(dim // 4, dim // 4, 3, padding=1)
        )

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.body(x)


class NRTC(nn.Module):
    """Nested residual Transformer conditionaliser (official ``CE``): N x 3 x H x W -> N x 16dim x H/4 x W/4.

    C0 = expand(n_x); C1 = down1(ce1(C0)) + P2(C0); C2 = down2(ce2(C1)) + P2(C1); out = C2 + P4(C0).
    """

    def __init__(self, cfg: CGDConfig):
        super().__init__()
        d = cfg.dim
        self.expand = nn.Conv2d(3, d, 3, padding=1)
        self.ce1 = ResidualBlocks(d, cfg.ce_blocks[0], cfg.num_heads, cfg.ffn_expansion_factor)
        self.down1 = Downsample(d)
        self.ce2 = ResidualBlocks(4 * d, cfg.ce_blocks[1], cfg.num_heads, cfg.ffn_expansion_factor)
        self.down2 = Downsample(4 * d)
        self.inputdown1 = PixelUnshuffle(2)
        self.inputdown2 = PixelUnshuffle(4)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        c0 = self.expand(x)
        c1 = self.down1(self.ce1(c0)) + self.inputdown1(c0)
        c2 = self.down2(self.ce2(c1)) + self.inputdown1(c1)
        return c2 + self.inputdown2(c0)


class PlainEncoder(nn.Module):
    """The ``nrtc=False`` conditionaliser: expand, GELU, down1, GELU, down2 (no blocks, no shortcuts)."""

    def __init__(self, cfg: CGDConfig):
        super().__init__()
        d = cfg.dim
        self.expand = nn.Conv2d(3, d, 3, padding=1)
        self.down1 = Downsample(d)
        self.down2 = Downsample(4 * d)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.down2(F.gelu(self.down1(F.gelu(self.expand(x)))))


class ResidualDecoder(nn.Module):
    """Official ``Res_decoder``: [condition (16dim), z_x (48)] at H/4 -> noise map N x 3 x H x W.

    R0 = align(cat); R1 = up1(rd1(R0)) + S2(R0); R2 = up2(rd2(R1)) + S2(R1); x = compress(R2 + S4(R0)).
    """

    def __init__(self, cfg: CGDConfig):
        super().__init__()
        c = 16 * cfg.dim
        self.align = nn.Conv2d(c + ZX_CHANNELS, c, 3, padding=1)
        self.rd1 = ResidualBlocks(c, cfg.decoder_blocks[0], cfg.num_heads, cfg.ffn_expansion_factor)
        self.up1 = Upsample(c)
        self.rd2 = ResidualBlocks(c // 4, cfg.decoder_blocks[1], cfg.num_heads, cfg.ffn_expansion_factor)
        self.up2 = Upsample(c // 4)
        self.compress = nn.Conv2d(cfg.dim, 3, 3, padding=1)
        self.shuffle2 = nn.PixelShuffle(2)
        self.shuffle4 = nn.PixelShuffle(4)

    def forward(self, cond: torch.Tensor, z_x: torch.Tensor) -> torch.Tensor:
        # z_x in the condition's dtype and memory format, so the concatenation stays channels-last.
        z_x = z_x.to(dtype=cond.dtype, memory_format=_memory_format(cond))
        r0 = self.align(torch.cat([cond, z_x], dim=1))
        r1 = self.up1(self.rd1(r0)) + self.shuffle2(r0)
        r2 = self.up2(self.rd2(r1)) + self.shuffle2(r1)
        return self.compress(r2 + self.shuffle4(r0))


class KernelLearner(nn.Module):
    """Official ``Ak_learner``: [z_k, kernelised condition] -> kernel stack N x 3*kernel_num x 3 x 3.

    ``fc1``/``fc2`` are defined before ``condition_kernelize`` (the official key order).
    """

    def __init__(self, cfg: CGDConfig):
        super().__init__()
        k = cfg.kernel_size
        stack = 3 * cfg.kernel_num
        features = (stack + 3) * k * k
        self.fc1 = nn.Linear(features, features)
        self.fc2 = nn.Linear(features, stack * k * k)
        c = 16 * cfg.dim
        # Official (condition_input 64): 64 -> 30 -> 13 -> 6 -> 3; a 16 x 16 input: 16 -> 7 -> 3.
        layers: list[nn.Module] = []
        for i, (size, stride) in enumerate(STACK_GEOMETRY[cfg.condition_input]):
            layers += [nn.Conv2d(c if i == 0 else 3, 3, size, stride=stride), nn.ReLU()]
        self.condition_kernelize = nn.Sequential(*layers)
        self.stack, self.size, self.condition_input = stack, k, cfg.condition_input

    def forward(self, z_k: torch.Tensor, cond: torch.Tensor) -> torch.Tensor:
        c = self.condition_kernelize(_resize(cond, self.condition_input))
        h = torch.cat([z_k.to(c.dtype), c], dim=1).flatten(1)
        h = self.fc2(F.relu(self.fc1(h)))
        return h.view(-1, self.stack, self.size, self.size)


class MKCR(nn.Module):
    """Official ``MKAR``: refine d_x with per-sample kernels, integrate with a learned 1x1 mix.

    y_i = depthwise cross-correlation of d_x with k_i = k[:, 3i:3i+3] (zero padding, not flipped);
    D_x = down([d_x, y_1, ..., y_K]), ``down`` a ConvTranspose2d(3+3K -> 3, 1x1) with bias.
    Because the integration is linear, the forward folds it into one per-sample 3 -> 3 kernel
    (identity tap for d_x plus the mixed k_i) and runs a single grouped convolution.
    """

    def __init__(self, cfg: CGDConfig):
        super().__init__()
        self.kernel_num, self.size = cfg.kernel_num, cfg.kernel_size
        self.down = nn.ConvTranspose2d(3 + 3 * cfg.kernel_num, 3, 1)

    def forward(self, d_x: torch.Tensor, kernels: torch.Tensor) -> torch.Tensor:
        n, _, h, w = d_x.shape
        s = self.size
        mix = self.down.weight[:, :, 0, 0].to(kernels.dtype)  # (3 + 3K) in x 3 out
        k = kernels.reshape(n, self.kernel_num, 3, s, s)  # [b, i, c, u, v]
        eff = torch.einsum("ico,bicuv->bocuv", mix[3:].reshape(self.kernel_num, 3, 3), k)
        # the centre tap as a comparison, not an index assignment: the ONNX exporter cannot export a
        # 2-d index_put; s is odd, so the flat index of (s // 2, s // 2) is (s * s) // 2
        centre = (torch.arange(s * s, device=eff.device) == (s * s) // 2).to(eff.dtype).reshape(s, s)
        eff = eff + mix[:3].t()[None, :, :, None, None] * centre  # identity tap of d_x
        weight = eff.reshape(n * 3, 3, s, s).to(d_x.dtype)
        bias = self.down.bias.to(d_x.dtype).repeat(n)
        out = F.conv2d(d_x.reshape(1, n * 3, h, w), weight, bias, padding=s // 2, groups=n)
        return out.view(n, 3, h, w)


def _conv_relu(widths: list[int], kernel: int = 3) -> nn.Sequential:
    layers: list[nn.Module] = []
    for cin, cout in zip(widths[:-1], widths[1:]):
        layers += [nn.Conv2d(cin, cout, kernel, padding=kernel // 2), nn.ReLU()]
    return nn.Sequential(*layers)


#: (kernel, stride) of the valid strided stacks that end at 3 x 3, by input size.
STACK_GEOMETRY = {
    256: ((6, 2), (6, 2), (3, 2), (3, 3), (4, 3)),  # 256 -> 126 -> 61 -> 30 -> 10 -> 3 (official DPE)
    64: ((6, 2), (6, 2), (3, 2), (4, 1)),  # 64 -> 30 -> 13 -> 6 -> 3 (official kernel learner)
    16: ((4, 2), (3, 2)),  # 16 -> 7 -> 3 (condition_input 16: CPU configurations at an eighth)
}


def _kernelize(c: int, width: int, size: int = KERNELIZE_INPUT) -> nn.Sequential:
    """Strided valid convs with ReLU, c -> width -> ... -> c, from size x size down to 3 x 3."""
    layers: list[nn.Module] = []
    geometry = STACK_GEOMETRY[size]
    for i, (kernel, stride) in enumerate(geometry):
        cin, cout = (c if i == 0 else width), (c if i == len(geometry) - 1 else width)
        layers += [nn.Conv2d(cin, cout, kernel, stride=stride), nn.ReLU()]
    return nn.Sequential(*layers)


class PosteriorEstimator(nn.Module):
    """Official ``PE`` (DPE, training only): clean image -> (z_x, z_k, KL to N(0, I), summed).

    Every head ends in a ReLU, so mean >= 0 and log-std >= 0 (spec quirk 8, kept: it is the trained model).
    """

    def __init__(self, cfg: CGDConfig, kernel_branch: bool = True):
        super().__init__()
        a1, a2, m1, m2 = cfg.pe_widths
        stack = 3 * cfg.kernel_num
        kz = cfg.pe_kernelize_width or stack
        self.kernel_input = cfg.pe_kernel_input
        self.kernel_branch = kernel_branch
        if kernel_branch:
            self.expand = nn.Sequential(nn.Conv2d(3, stack, 3, padding=1), nn.ReLU())
            self.ak_estimator_miu = nn.Sequential(
                _conv_relu([stack, a1, a2, a1, stack]), _kernelize(stack, kz, cfg.pe_kernel_input)
            )
            self.ak_estimator_std = nn.Sequential(
                _conv_relu([stack, a1, a2, a1, stack]), _kernelize(stack, kz, cfg.pe_kernel_input)
            )
        self.map_extract_miu = _conv_relu([3, m1, m2, m1, 3])
        self.map_extract_std = _conv_relu([3, m1, m2, m1, 3])
        self.map_down = PixelUnshuffle(4)

    @staticmethod
    def _kl(mu: torch.Tensor, log_std: torch.Tensor) -> torch.Tensor:
        mu, log_std = mu.float(), log_std.float()
        return 0.5 * (mu.square() + torch.exp(2 * log_std) - 1.0 - 2 * log_std).sum()

    def forward(
        self, clean: torch.Tensor, generator: torch.Generator | None = None
    ) -> tuple[torch.Tensor, torch.Tensor | None, torch.Tensor]:
        mu_x = self.map_down(self.map_extract_miu(clean))
        s_x = self.map_down(self.map_extract_std(clean))
        eps = torch.randn(mu_x.shape, generator=generator, device=mu_x.device, dtype=torch.float32)
        z_x = mu_x + eps * torch.exp(s_x.float())
        kl = self._kl(mu_x, s_x)
        z_k = None
        if self.kernel_branch:
            feat = self.expand(_resize(clean, self.kernel_input))
            mu_k = self.ak_estimator_miu(feat)
            s_k = self.ak_estimator_std(feat)
            eps = torch.randn(mu_k.shape, generator=generator, device=mu_k.device, dtype=torch.float32)
            z_k = mu_k + eps * torch.exp(s_k.float())
            kl = kl + self._kl(mu_k, s_k)
        return z_x, z_k, kl


def parse_latent(latent: str) -> tuple[str, int]:
    """``mean`` -> (mean, 1); ``sample`` -> (sample, 1); ``ensemble:K`` -> (ensemble, K)."""
    text = str(latent).strip().lower()
    if text in ("mean", "sample"):
        return text, 1
    if text.startswith("ensemble:"):
        try:
            k = int(text.split(":", 1)[1])
        except ValueError:
            k = 0
        if k >= 1:
            return "ensemble", k
    raise InputContractError(f"latent: expected 'mean', 'sample' or 'ensemble:K' (K >= 1), got {latent!r}")


class CGD(nn.Module):
    """The whole CGDenoiser. ``forward(noisy, z_x=None, z_k=None)`` -> denoised, same shape, no clamp.

    Args:
        config: the architecture (see :func:`nighttrack.denoisers.config.get_config`).
        latent: latent mode used when no latents are passed (``mean``, ``sample``, ``ensemble:K``).
        generator: torch generator for ``sample`` / ``ensemble``; ``None`` uses the global RNG.
    """

    def __init__(self, config: CGDConfig, latent: str = "mean", generator: torch.Generator | None = None):
        super().__init__()
        self.config = config
        self.ce: nn.Module = NRTC(config) if config.nrtc else PlainEncoder(config)
        self.residual_decoder = ResidualDecoder(config)
        if config.mkcr:
            self.kernel_learner = KernelLearner(config)
            self.refinement = MKCR(config)
        if config.with_pe:
            self.pe = PosteriorEstimator(config, kernel_branch=config.mkcr)
        self.latent_mode, self.ensemble = parse_latent(latent)
        self.generator = generator

    @property
    def latent(self) -> str:
        return f"ensemble:{self.ensemble}" if self.latent_mode == "ensemble" else self.latent_mode

    @latent.setter
    def latent(self, value: str) -> None:
        self.latent_mode, self.ensemble = parse_latent(value)

    def latent_shapes(self, n: int, h: int, w: int) -> tuple[tuple[int, ...], tuple[int, ...] | None]:
        """Shapes of z_x and z_k for an N x 3 x h x w input (z_k is None without MKCR)."""
        k = self.config.kernel_size
        zk = (n, 3 * self.config.kernel_num, k, k) if self.config.mkcr else None
        return (n, ZX_CHANNELS, h // 4, w // 4), zk

    def sample_latents(
        self, n: int, h: int, w: int, device: torch.device, zeros: bool = False
    ) -> tuple[torch.Tensor, torch.Tensor | None]:
        """Draw (z_x, z_k) from N(0, I) in the official order (z_x first), or zeros (the prior mean)."""
        sx, sk = self.latent_shapes(n, h, w)
        if zeros:
            return torch.zeros(sx, device=device), (torch.zeros(sk, device=device) if sk else None)
        g = self.generator
        # A seeded generator lives on the CPU (build_cgd's torch.Generator()): draw where it lives and move
        # the latents, so a CUDA stage works and gives the same samples as the CPU one.
        where = g.device if g is not None else device
        z_x = torch.randn(sx, generator=g, device=where).to(device)
        z_k = torch.randn(sk, generator=g, device=where).to(device) if sk else None
        return z_x, z_k

    def _check(self, x: torch.Tensor, name: str = "noisy") -> None:
        if not isinstance(x, torch.Tensor) or x.ndim != 4 or x.shape[1] != 3:
            got = tuple(x.shape) if isinstance(x, torch.Tensor) else type(x).__name__
            raise InputContractError(f"cgd {name}: expected N x 3 x H x W (RGB in [0, 1]), got {got}")
        if not x.is_floating_point():
            raise InputContractError(f"cgd {name}: expected a float tensor in [0, 1], got {x.dtype}")
        if x.shape[2] % 4 or x.shape[3] % 4:
            raise InputContractError(
                f"cgd {name}: H and W must be multiples of 4, got {x.shape[2]} x {x.shape[3]} "
                "(the stage pads; call the network directly only with padded inputs)"
            )

    def _check_latent(self, z: torch.Tensor | None, shape: tuple[int, ...] | None, name: str) -> None:
        if z is not None and (shape is None or tuple(z.shape) != shape):
            raise InputContractError(f"cgd {name}: expected shape {shape}, got {tuple(z.shape)}")

    def decode(
        self, noisy: torch.Tensor, cond: torch.Tensor, z_x: torch.Tensor, z_k: torch.Tensor | None
    ) -> torch.Tensor:
        """Steps 2-4 for a given condition map and latents."""
        denoised = noisy - self.residual_decoder(cond, z_x).to(noisy.dtype)
        if not self.config.mkcr:
            return denoised
        kernels = self.kernel_learner(z_k, cond)
        return self.refinement(denoised, kernels)

    def forward(
        self, noisy: torch.Tensor, z_x: torch.Tensor | None = None, z_k: torch.Tensor | None = None
    ) -> torch.Tensor:
        """Denoise N x 3 x H x W RGB [0, 1] (H, W multiples of 4; 256 x 256 for official parity)."""
        self._check(noisy)
        n, _, h, w = noisy.shape
        sx, sk = self.latent_shapes(n, h, w)
        self._check_latent(z_x, sx, "z_x")
        self._check_latent(z_k, sk, "z_k")
        cond = self.ce(noisy)
        if z_x is not None and (z_k is not None or sk is None):
            return self.decode(noisy, cond, z_x, z_k)
        runs = self.ensemble if self.latent_mode == "ensemble" else 1
        out = None
        for _ in range(runs):
            dx, dk = self.sample_latents(n, h, w, noisy.device, zeros=self.latent_mode == "mean")
            y = self.decode(noisy, cond, z_x if z_x is not None else dx, z_k if z_k is not None else dk)
            out = y if out is None else out + y
        return out if runs == 1 else out / runs

    def forward_train(
        self, clean: torch.Tensor, noisy: torch.Tensor, generator: torch.Generator | None = None
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """Training pass: DPE posterior latents from ``clean``; returns (D_x, KL summed over everything)."""
        if not self.config.with_pe:
            raise InputContractError("cgd: this network was built without the posterior estimator (with_pe)")
        self._check(noisy)
        self._check(clean, "clean")
        z_x, z_k, kl = self.pe(clean, generator)
        cond = self.ce(noisy)
        return self.decode(noisy, cond, z_x, z_k), kl


def build_cgd_net(config: CGDConfig, latent: str = "mean", generator: torch.Generator | None = None) -> CGD:
    """Construct a randomly initialised :class:`CGD` (official init: PyTorch defaults)."""
    return CGD(config, latent=latent, generator=generator)

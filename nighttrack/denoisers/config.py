"""Typed CGDenoiser configurations: the defaults in :class:`CGDConfig` (the official network), each
stored configuration in ``presets/cgd.yaml`` as its overrides of them (architecture only).

A configuration fixes the shapes of the network; the switches ``mkcr`` / ``nrtc`` select the ablation
variants and ``with_pe`` whether the training-only posterior estimator is built.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from functools import lru_cache
from importlib import resources
from typing import Any

import yaml

from ..config import from_mapping
from ..errors import ConfigError, UnknownNameError

RESOLUTIONS = ("official", "native", "half", "quarter", "eighth")
#: The reduced resolutions: the network runs at 1 / factor of the crop and adds its upsampled correction.
REDUCTION = {"half": 2, "quarter": 4, "eighth": 8}


@dataclass(frozen=True)
class CGDConfig:
    """Architecture of one CGDenoiser.

    Attributes:
        name: preset name (``official``, ``small``, ``tiny``) or ``custom``.
        dim: channel width at full resolution; the condition map has 16 x dim channels at H/4 x W/4.
        kernel_size: size of the MKCR kernels (3: the kernel learner's strided stack ends at 3 x 3).
        kernel_num: number of MKCR kernels (20); the kernel stack has 3 x kernel_num channels.
        ce_blocks: transformer blocks in NRTC's two conditional extractors (full, 1/2 resolution).
        decoder_blocks: transformer blocks in the decoder's two stages (1/4, 1/2 resolution).
        num_heads: attention heads in every block.
        ffn_expansion_factor: GDFN hidden width factor (hidden = int(C x factor)).
        pe_widths: hidden widths of the posterior estimator: kernel branch (two), noise-map branch (two).
        pe_kernelize_width: hidden width of the DPE's strided kernelize stack (0: 3 x kernel_num, official).
        pe_kernel_input: size the DPE kernel-branch features are resized to before that stack: 256
            (official, 5 convs) or 64 (4 convs with the kernel learner's geometry; much cheaper).
        condition_input: size the condition map is resized to before the kernel learner's strided
            stack: 64 (official, 4 convs) or 16 (2 convs; for networks run at an eighth of the crop,
            whose condition map is about 9 x 9, so that it is not first blown up to 64 x 64).
        resolution: the resolution handling the stage uses by default (``official`` or ``native``).
        channels_last: the memory format the stage runs the network in by default (True:
            channels-last, faster for the wider maps; False: NCHW, about 10 % faster for ``small-fast``,
            whose 9-36 px maps have 3-16 channels and whose dense convolutions then take the faster
            CPU kernels). A stage option; float-level differences only.
        mkcr: build the kernel learner and MKCR (False: the output is the pre-denoised image).
        nrtc: use NRTC as the conditionaliser (False: a plain convolutional encoder, see cgd.py).
        with_pe: build the posterior estimator (needed for training and for official 222-key files).
    """

    name: str = "official"
    dim: int = 16
    kernel_size: int = 3
    kernel_num: int = 20
    ce_blocks: tuple[int, int] = (2, 4)
    decoder_blocks: tuple[int, int] = (4, 2)
    num_heads: int = 4
    ffn_expansion_factor: float = 2.66
    pe_widths: tuple[int, int, int, int] = (120, 240, 64, 256)
    pe_kernelize_width: int = 0
    pe_kernel_input: int = 256
    condition_input: int = 64
    resolution: str = "official"
    channels_last: bool = True
    mkcr: bool = True
    nrtc: bool = True
    with_pe: bool = True
    extra: dict[str, Any] = field(default_factory=dict, compare=False, repr=False)

    def __post_init__(self) -> None:
        if self.kernel_size != 3:
            raise ConfigError(f"cgd config {self.name}: kernel_size must be 3, got {self.kernel_size}")
        if self.dim < 1 or self.kernel_num < 1:
            raise ConfigError(f"cgd config {self.name}: dim and kernel_num must be positive")
        for width in (self.dim, 4 * self.dim, 16 * self.dim):
            if width % self.num_heads:
                raise ConfigError(
                    f"cgd config {self.name}: {width} channels do not split into {self.num_heads} heads"
                )
        if self.pe_kernel_input not in (64, 256):
            raise ConfigError(f"cgd config {self.name}: pe_kernel_input must be 64 or 256")
        if self.condition_input not in (16, 64):
            raise ConfigError(f"cgd config {self.name}: condition_input must be 16 or 64")
        if self.resolution not in RESOLUTIONS:
            raise ConfigError(
                f"cgd config {self.name}: resolution must be one of {RESOLUTIONS}, got {self.resolution!r}"
            )

    @property
    def variant(self) -> str:
        """``full``, ``mkcr`` (MKCR only, no NRTC), ``nrtc`` (NRTC only, no MKCR) or ``plain``."""
        if self.mkcr and self.nrtc:
            return "full"
        if self.mkcr:
            return "mkcr"
        return "nrtc" if self.nrtc else "plain"

    def replace(self, **changes: Any) -> CGDConfig:
        """A copy with some fields changed (checked like a preset)."""
        return dataclasses.replace(self, **changes)


#: Fields a preset or an override may not set (the preset's own name; the free-form extras).
_FIXED = ("name", "extra")


@lru_cache(maxsize=1)
def _presets() -> dict[str, dict[str, Any]]:
    text = resources.files("nighttrack.denoisers").joinpath("presets/cgd.yaml").read_text()
    data = yaml.safe_load(text)
    if not isinstance(data, dict):
        raise ConfigError("nighttrack/denoisers/presets/cgd.yaml: expected a mapping of presets")
    return data


def preset_names() -> list[str]:
    """Names of the stored CGDenoiser configurations."""
    return sorted(_presets())


def get_config(name: str = "official", **overrides: Any) -> CGDConfig:
    """A stored configuration by name (its overrides of the :class:`CGDConfig` defaults), with optional
    field overrides (e.g. ``mkcr=False``)."""
    presets = _presets()
    if name not in presets:
        raise UnknownNameError("cgd configuration", name, presets)
    cfg = from_mapping(
        CGDConfig,
        {**(presets[name] or {})},
        f"cgd.yaml: preset '{name}'",
        exclude=_FIXED,
        base=CGDConfig(name=name),
    )
    if overrides:
        cfg = from_mapping(
            CGDConfig, overrides, f"cgd configuration '{name}'", noun="option", exclude=_FIXED, base=cfg
        )
    return cfg

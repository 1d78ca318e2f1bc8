"""Noisy/clean training pairs in Restormer's crop layout (what the official CGDenoiser training reads).

Layout written by :func:`generate_pairs`::

    OUT/train/input_crops/000001.png   noisy
    OUT/train/target_crops/000001.png  clean (same file name)
    OUT/val/input_crops/...            validation split (the first ``round(count * val_fraction)`` pairs)
    OUT/val/target_crops/...
    OUT/pairs.json                     manifest: mode, seed, and every pair's camera and brightening

Modes: ``sidd`` (normally exposed noisy/clean pairs, like SIDD), ``enhanced`` (a dark noisy frame
brightened by a known gain or curve, its clean night version brightened the same way: the noise a
denoiser meets after an enhancer) and ``scene`` (the tracker's search region around the target of a
rendered SynthDark night scene, as the benchmark stores it (camera pipeline, JPEG), and the same crop of
the noise-free exposure: apply an enhancer to both to get the pairs the chain's denoiser sees). Pair
``i`` depends only on ``(seed, i)``, so any number of workers gives byte-identical files.

Clean targets (``clean_target``, scene mode): ``exposure`` (the default) is the noise-free exposure
through the camera's sharpening only, so a denoiser trained on it must also undo the camera's noise
reduction and block coding; ``camera`` is the same exposure through the camera exactly as the noisy
frame went (noise reduction as strong as that frame's noise asked for, the same block coding and
storage JPEG): only the noise differs, which is all a denoiser can remove.
"""

from __future__ import annotations

import logging
import math
import os
from dataclasses import dataclass, fields
from functools import lru_cache
from importlib import resources
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import yaml

from nighttrack.errors import (
    ConfigError,
    DataFormatError,
    InputContractError,
    MissingDataError,
    UnknownNameError,
)
from nighttrack.executors import fork_map
from nighttrack.io import IMAGE_EXTENSIONS, atomic_dir, atomic_write_json
from nighttrack.paths import check_output_dir, check_replaceable

from .camera import CLEAN_TARGETS, CameraModel, add_noise, jpeg_roundtrip
from .noise_params import default_camera_config, sample_camera_params
from .scenes import random_crop

log = logging.getLogger(__name__)

MODES = ("sidd", "enhanced", "scene")
MANIFEST = "pairs.json"
INPUT_DIR, TARGET_DIR = "input_crops", "target_crops"


@dataclass(frozen=True)
class SiddPairsConfig:
    """``sidd`` mode: normally exposed shots; analogue gain log-uniform in ``gain_range``."""

    gain_range: tuple[float, float]
    jpeg_quality: int


@dataclass(frozen=True)
class EnhancedPairsConfig:
    """``enhanced`` mode: light log-uniform in ``light_range``, brightened to a mean in the target range."""

    light_range: tuple[float, float]
    target_mean_range: tuple[float, float]
    curves: tuple[str, ...]
    le_iterations: int
    jpeg_quality: int


@dataclass(frozen=True)
class ScenePairsConfig:
    """``scene`` mode: crops of rendered night scenes at the tracker's crop geometry.

    ``preset``: the benchmark preset whose scenes, lights and cameras are drawn; ``frames``: frames per
    planned sequence; ``crops_per_sequence``: consecutive pairs that share one sequence (planning a scene
    costs more than rendering a frame); ``context``: pysot's context amount; ``search_ratio``: search
    region side / template context side (255 / 127); ``scale_range``: the crop's side as a multiple of the
    search region (below 1 the crop is nearer the template's view); ``shift``: the crop centre's random
    offset as a fraction of its side; ``jpeg_quality``: the storage JPEG of the noisy frame (as on disk).
    """

    preset: str
    frames: int
    crops_per_sequence: int
    context: float
    search_ratio: float
    scale_range: tuple[float, float]
    shift: float
    jpeg_quality: int


@lru_cache(maxsize=1)
def pair_presets() -> dict[str, SiddPairsConfig | EnhancedPairsConfig | ScenePairsConfig]:
    """The packaged ``pairs.yaml``, one typed config per mode; unknown keys raise :class:`ConfigError`."""
    raw = yaml.safe_load(resources.files(__package__).joinpath("pairs.yaml").read_text(encoding="utf-8"))
    out: dict[str, SiddPairsConfig | EnhancedPairsConfig | ScenePairsConfig] = {}
    for mode, cls in (
        ("sidd", SiddPairsConfig),
        ("enhanced", EnhancedPairsConfig),
        ("scene", ScenePairsConfig),
    ):
        data = raw.get(mode) or {}
        names = {f.name for f in fields(cls)}
        if set(data) != names:
            bad = sorted(set(data) ^ names)
            raise ConfigError(f"synthdark/pairs.yaml: {mode}: unknown or missing key(s) {', '.join(bad)}")
        out[mode] = cls(**{k: tuple(v) if isinstance(v, list) else v for k, v in data.items()})
    return out


def brighten(image: np.ndarray, curve: str, strength: float, iterations: int = 8) -> np.ndarray:
    """Apply a known brightening to an H x W x 3 float image in [0, 1] (returns float in [0, 1]).

    ``gain``: ``x * strength``; ``gamma``: ``x ** (1 / strength)``; ``le-curve``: ``iterations`` times
    ``x + a x (1 - x)`` with ``a = strength`` in [0, 1] (Zero-DCE's light-enhancement curve).
    """
    if curve == "gain":
        out = image * strength
    elif curve == "gamma":
        out = np.power(np.maximum(image, 0.0), 1.0 / strength)
    elif curve == "le-curve":
        out = image
        for _ in range(iterations):
            out = out + strength * out * (1.0 - out)
    else:
        raise UnknownNameError("brightening curve", curve, ("gain", "gamma", "le-curve"))
    return np.clip(out, 0.0, 1.0)


def _solve_strength(mean_in: float, target: float, curve: str, iterations: int) -> float:
    """The strength that takes a mean value ``mean_in`` to about ``target`` (closed form or bisection)."""
    mean_in = min(max(mean_in, 1e-4), 0.999)
    if curve == "gain":
        return max(1.0, target / mean_in)
    if curve == "gamma":
        return max(1.0, math.log(mean_in) / math.log(target))
    lo, hi = 0.0, 1.0
    for _ in range(30):
        mid = 0.5 * (lo + hi)
        v = mean_in
        for _ in range(iterations):
            v = v + mid * v * (1 - v)
        lo, hi = (mid, hi) if v < target else (lo, mid)
    return 0.5 * (lo + hi)


@lru_cache(maxsize=2)
def _scene(seed: int, k: int, preset: str, frames: int):
    """Sequence ``k`` of a benchmark with ``seed`` (plan, camera, renderer); cached for consecutive pairs."""
    from .generate import render_sequence
    from .presets import load_preset

    return render_sequence(seed, k, load_preset(preset), frames, None)


def search_crop(image: np.ndarray, centre: tuple[float, float], side: float, size: int) -> np.ndarray:
    """The square region of ``side`` pixels around ``centre`` (x, y) resized to ``size`` (bilinear).

    Outside the frame the border is replicated (pysot pads with the mean colour; for a denoiser's
    training crop a flat pad would teach nothing). H x W x 3 uint8 in, size x size x 3 uint8 out.
    """
    scale = size / side
    m = np.array([[scale, 0.0, size / 2 - scale * centre[0]], [0.0, scale, size / 2 - scale * centre[1]]])
    return cv2.warpAffine(image, m, (size, size), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)


def _scene_pair(index: int, size: int, seed: int, cfg: ScenePairsConfig, clean_target: str = "exposure"):
    rng = np.random.default_rng([int(seed), int(index)])
    k = index // cfg.crops_per_sequence
    plan, params, renderer = _scene(int(seed), k, cfg.preset, cfg.frames)
    t = int(rng.integers(plan.frames))
    frame = renderer.render(t)
    cam = CameraModel(params)
    raw = cam.expose(cam.unprocess(frame.day), frame.light)
    processed = cam.process(add_noise(raw, params, np.random.default_rng([int(seed), int(index), 1])))
    noisy = jpeg_roundtrip(cam.finish(processed), cfg.jpeg_quality)
    if clean_target == "camera":  # the stored frame's smoothing and coding, without the noise
        clean = jpeg_roundtrip(cam.finish(cam.process(raw), noise_from=processed), cfg.jpeg_quality)
    else:
        clean = cam.finish(cam.process(raw), noisy=False)
    w, h = plan.size
    if frame.target.box is not None:
        x, y, bw, bh = frame.target.box
    else:  # target hidden in this frame: a crop of the target's usual size at the frame centre
        x, y, bw, bh = w / 2 - 0.05 * h, h / 2 - 0.05 * h, 0.1 * h, 0.1 * h
    pad = cfg.context * (bw + bh)
    side = math.sqrt((bw + pad) * (bh + pad)) * cfg.search_ratio * rng.uniform(*cfg.scale_range)
    centre = (x + bw / 2, y + bh / 2) + rng.uniform(-cfg.shift, cfg.shift, 2) * side
    crops = [search_crop(img, (float(centre[0]), float(centre[1])), side, size) for img in (noisy, clean)]
    info = {"camera": params.to_dict(), "sequence": k, "frame": t, "light": plan.light, "side": side}
    return crops[0], crops[1], info


def make_pair(
    index: int, size: int, mode: str, seed: int, clean_target: str = "exposure"
) -> tuple[np.ndarray, np.ndarray, dict[str, Any]]:
    """Pair ``index``: (noisy BGR uint8, clean BGR uint8, its parameters), from ``(seed, index)`` only.

    ``clean_target``: one of :data:`~.camera.CLEAN_TARGETS` (``camera`` in ``scene`` mode only).
    """
    _check_clean_target(mode, clean_target)
    cfg = pair_presets()[mode]
    if isinstance(cfg, ScenePairsConfig):
        return _scene_pair(index, size, seed, cfg, clean_target)
    rng = np.random.default_rng([int(seed), int(index)])
    day = random_crop(rng, size)
    if isinstance(cfg, SiddPairsConfig):
        lo, hi = cfg.gain_range
        gain = math.exp(rng.uniform(math.log(lo), math.log(hi)))
        light = default_camera_config().exposure_target / gain  # the exposure that sets this gain
        params = sample_camera_params(rng, min(light, 1.0), jpeg_quality=cfg.jpeg_quality)
        cam = CameraModel(params)
        raw = cam.unprocess(day)  # normal exposure: the analogue gain makes up for less light
        noisy = cam.finish(cam.process(add_noise(raw, params, rng)))
        clean = cam.finish(cam.process(raw), noisy=False)
        info: dict[str, Any] = {"camera": params.to_dict()}
    else:
        lo, hi = cfg.light_range
        light = math.exp(rng.uniform(math.log(lo), math.log(hi)))
        params = sample_camera_params(rng, light, jpeg_quality=cfg.jpeg_quality)
        cam = CameraModel(params)
        raw = cam.expose(cam.unprocess(day))
        noisy_night = cam.finish(cam.process(add_noise(raw, params, rng))).astype(np.float32) / 255.0
        clean_night = cam.finish(cam.process(raw), noisy=False).astype(np.float32) / 255.0
        curve = str(cfg.curves[int(rng.integers(len(cfg.curves)))])
        target = rng.uniform(*cfg.target_mean_range)
        strength = _solve_strength(float(clean_night.mean()), target, curve, cfg.le_iterations)
        noisy = (brighten(noisy_night, curve, strength, cfg.le_iterations) * 255 + 0.5).astype(np.uint8)
        clean = (brighten(clean_night, curve, strength, cfg.le_iterations) * 255 + 0.5).astype(np.uint8)
        info = {"camera": params.to_dict(), "curve": curve, "strength": strength}
    if params.jpeg_quality:
        noisy = jpeg_roundtrip(noisy, params.jpeg_quality)
    return noisy, clean, info


def _check_clean_target(mode: str, clean_target: str) -> None:
    if clean_target not in CLEAN_TARGETS:
        raise UnknownNameError("clean target", clean_target, CLEAN_TARGETS)
    if clean_target == "camera" and mode != "scene":
        raise InputContractError(f"--clean-target camera: only with --mode scene, got --mode {mode}")


def _write_range(args: tuple[Path, int, int, int, str, int, int, str]) -> list[dict[str, Any]]:
    root, start, stop, size, mode, seed, n_val, clean_target = args
    out = []
    for i in range(start, stop):
        noisy, clean, info = make_pair(i, size, mode, seed, clean_target)
        split = "val" if i < n_val else "train"
        name = f"{i + 1:06d}.png"
        for sub, img in ((INPUT_DIR, noisy), (TARGET_DIR, clean)):
            ok, buf = cv2.imencode(".png", img)
            (root / split / sub / name).write_bytes(buf.tobytes())
        out.append({"file": f"{split}/{INPUT_DIR}/{name}", **info})
    return out


def generate_pairs(
    out: Path,
    count: int,
    size: int = 256,
    mode: str = "sidd",
    seed: int = 0,
    val_fraction: float = 0.1,
    workers: int = 1,
    overwrite: bool = False,
    clean_target: str = "exposure",
) -> Path:
    """Write ``count`` noisy/clean pairs of ``size`` x ``size`` pixels (PNG, BGR) in Restormer's layout.

    ``clean_target``: the clean side (:data:`~.camera.CLEAN_TARGETS`; ``camera`` in ``scene`` mode only).

    The folder appears complete or not at all: files are written into a temporary folder beside ``out``
    that is renamed at the end. Returns ``out``. Raises :class:`InputContractError` on bad arguments or
    an existing ``out`` (unless ``overwrite``).
    """
    out = Path(out)
    if mode not in MODES:
        raise UnknownNameError("pair mode", mode, MODES)
    _check_clean_target(mode, clean_target)
    if count < 1 or size < 16 or size % 2:
        raise InputContractError(
            f"count >= 1 and an even size >= 16 expected, got count={count}, size={size}"
        )
    if not 0.0 <= val_fraction < 1.0:
        raise InputContractError(f"val_fraction: expected [0, 1), got {val_fraction}")
    check_output_dir(out)
    if out.exists() and any(out.iterdir()):
        if not overwrite:
            raise InputContractError(f"{out}: exists and is not empty; choose another --out or pass --force")
        check_replaceable(out, MANIFEST, ("train", "val"))
    n_val = int(round(count * val_fraction))
    out.parent.mkdir(parents=True, exist_ok=True)
    with atomic_dir(out) as tmp:
        for split in ("train", "val"):
            for sub in (INPUT_DIR, TARGET_DIR):
                (tmp / split / sub).mkdir(parents=True)
        chunk = max(1, math.ceil(count / max(1, workers) / 4))
        starts = range(0, count, chunk)
        jobs = [(tmp, s, min(s + chunk, count), size, mode, seed, n_val, clean_target) for s in starts]
        records = [r for part in fork_map(_write_range, jobs, workers) for r in part]
        manifest = {
            "generator": "nighttrack.synthdark.generate_pairs",
            "mode": mode,
            "clean_target": clean_target,
            "count": count,
            "size": size,
            "seed": seed,
            "val_fraction": val_fraction,
            "train": count - n_val,
            "val": n_val,
            "pairs": records,
        }
        atomic_write_json(tmp / MANIFEST, manifest)
    log.info("wrote %d %s pairs (%d train, %d val) to %s", count, mode, count - n_val, n_val, out)
    return out


def _pair_folder(folder: Path) -> list[tuple[Path, Path]]:
    inputs, targets = folder / INPUT_DIR, folder / TARGET_DIR
    if not targets.is_dir():
        raise MissingDataError(f"{targets}: missing (expected {INPUT_DIR}/ and {TARGET_DIR}/ side by side)")
    names = sorted(p.name for p in inputs.iterdir() if p.suffix.lower() in IMAGE_EXTENSIONS)
    target_names = {p.name for p in targets.iterdir() if p.suffix.lower() in IMAGE_EXTENSIONS}
    missing = [n for n in names if n not in target_names]
    if missing:
        raise DataFormatError(f"{inputs / missing[0]}: no clean counterpart in {targets}")
    extra = sorted(target_names - set(names))
    if extra:
        raise DataFormatError(f"{targets / extra[0]}: no noisy counterpart in {inputs}")
    return [(inputs / n, targets / n) for n in names]


def read_pairs(root: str | os.PathLike, split: str = "train") -> list[tuple[Path, Path]]:
    """(noisy_path, clean_path) pairs, sorted by name, of a crop-layout folder.

    ``root`` is a split folder holding ``input_crops/`` and ``target_crops/``, or a dataset folder holding
    ``<split>/input_crops`` (ours) or ``<split>/SIDD/input_crops`` (Restormer's SIDD patches); ``split``
    is ``train`` or ``val``.
    Raises :class:`MissingDataError` / :class:`DataFormatError` naming the folder or the unpaired file.
    """
    root = Path(root)
    for folder in (root, root / split, root / split / "SIDD"):
        if (folder / INPUT_DIR).is_dir():
            return _pair_folder(folder)
    raise MissingDataError(
        f"{root}: no {INPUT_DIR}/, {split}/{INPUT_DIR}/ or {split}/SIDD/{INPUT_DIR}/ folder "
        "(Restormer crop layout)"
    )

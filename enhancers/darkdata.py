"""Dark training/validation images made from the photographs inside scikit-image (offline fallback).

Used when SynthDark (``nighttrack.synthdark``) is not available: each daylight crop is
linearised (gamma 2.2), multiplied by a random light level, given Poisson-Gaussian sensor noise,
re-encoded and quantised to 8 bits. Given a night simulator instead (SynthDark's ``simulate_night``,
which the caller passes in: a plug-in does not import another), that one darkens the crops. Both write
``<out>/dark/NAME.png`` and ``<out>/day/NAME.png`` (the daylight crop).
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from nighttrack.errors import InputContractError, MissingDataError
from nighttrack.io import atomic_write_bytes, read_image

log = logging.getLogger(__name__)

#: Natural photographs shipped inside the scikit-image wheel (no download needed).
TRAIN_PHOTOS = (
    "astronaut.png", "brick.png", "camera.png", "chelsea.png", "coins.png", "grass.png", "gravel.png",
    "hubble_deep_field.jpg", "ihc.png", "moon.png", "motorcycle_left.png", "retina.jpg", "clock_motion.png",
    "page.png", "cell.png", "microaneurysms.png",
)  # fmt: skip
#: Held out from training: the validation crops come from these only.
VAL_PHOTOS = ("coffee.png", "rocket.jpg", "motorcycle_right.png")


@dataclass(frozen=True)
class DarkeningParams:
    """The simple darkening model (ranges are sampled uniformly per image).

    Attributes:
        light: range of the linear light level (fraction of daylight).
        shot: range of the shot-noise gain a (variance a * signal, linear units).
        read: range of the read-noise standard deviation (linear units).
        gamma: display gamma used to linearise and re-encode.
    """

    light: tuple[float, float] = (0.005, 0.05)
    shot: tuple[float, float] = (1e-4, 1e-3)
    read: tuple[float, float] = (1e-3, 5e-3)
    gamma: float = 2.2


def darken(
    day_bgr: np.ndarray, rng: np.random.Generator, params: DarkeningParams | None = None
) -> np.ndarray:
    """A dark, noisy version of a daylight H x W x 3 uint8 BGR image (same shape and type)."""
    p = params or DarkeningParams()
    lin = (day_bgr.astype(np.float64) / 255.0) ** p.gamma
    light = rng.uniform(*p.light)
    sig = lin * light
    var = rng.uniform(*p.shot) * sig + rng.uniform(*p.read) ** 2
    noisy = np.clip(sig + rng.standard_normal(sig.shape) * np.sqrt(var), 0.0, 1.0)
    return np.round(noisy ** (1.0 / p.gamma) * 255.0).astype(np.uint8)


def photo_dir() -> Path:
    """The folder of scikit-image's bundled photographs."""
    import skimage.data

    return Path(skimage.data.__file__).resolve().parent


def random_crops(image: np.ndarray, count: int, size: int, rng: np.random.Generator) -> list[np.ndarray]:
    """``count`` square crops of side ``size`` at random scales (the image is upscaled if too small)."""
    import cv2

    out = []
    for _ in range(count):
        h, w = image.shape[:2]
        side = int(rng.uniform(0.4, 1.0) * min(h, w))
        side = max(side, 16)
        y = int(rng.integers(0, h - side + 1))
        x = int(rng.integers(0, w - side + 1))
        crop = image[y : y + side, x : x + side]
        out.append(
            cv2.resize(crop, (size, size), interpolation=cv2.INTER_AREA if side > size else cv2.INTER_LINEAR)
        )
    return out


#: A night simulator: ``(day BGR uint8, light level, rng) -> frame`` with the night image as ``.noisy``
#: (the signature of ``nighttrack.synthdark.simulate_night``).
NightSimulator = Callable[[np.ndarray, float, np.random.Generator], Any]


def _synthdark_night(
    night: NightSimulator, day: np.ndarray, light: float, rng: np.random.Generator
) -> np.ndarray:
    """SynthDark's noisy night frame of ``day``.

    Work-around: SynthDark's highlight handling (``CameraModel.unprocess``) reads its grey mask from
    image column 0 only and fails when that column holds highlights; a black column is put in front
    and removed after the simulation, so the mask is empty (as it is for most frames anyway).
    """
    padded = np.concatenate([np.zeros_like(day[:, :1]), day], axis=1)
    return np.ascontiguousarray(night(padded, light, rng).noisy[:, 1:])


def make_dark_set(
    out: str | Path,
    split: str = "train",
    crops_per_photo: int = 8,
    size: int = 256,
    seed: int = 0,
    simulator: str | NightSimulator = "simple",
) -> Path:
    """Write dark/day crop pairs of ``split`` (``train`` or ``val`` photos) to ``out``; returns ``out``.

    Args:
        out: output folder (``dark/`` and ``day/`` are created).
        split: ``train`` uses :data:`TRAIN_PHOTOS`, ``val`` the held-out :data:`VAL_PHOTOS`.
        crops_per_photo: random crops per photograph.
        size: crop side in pixels.
        seed: seeds crops and darkening.
        simulator: ``simple`` (:func:`darken`) or a :data:`NightSimulator`, such as
            ``nighttrack.synthdark.simulate_night`` (``nighttrack data dark-images
            --simulator synthdark`` passes it).
    """
    import cv2

    if split not in ("train", "val"):
        raise InputContractError(f"split: expected 'train' or 'val', got {split!r}")
    if not callable(simulator) and simulator != "simple":
        raise InputContractError(
            f"simulator: expected 'simple' or a night simulator such as "
            f"nighttrack.synthdark.simulate_night, got {simulator!r}"
        )
    night = simulator if callable(simulator) else None
    rng = np.random.default_rng(seed)
    names = TRAIN_PHOTOS if split == "train" else VAL_PHOTOS
    out = Path(out)
    count = 0
    for name in names:
        path = photo_dir() / name
        if not path.is_file():
            raise MissingDataError(f"{path}: scikit-image photograph not found")
        image = read_image(path)
        for i, day in enumerate(random_crops(image, crops_per_photo, size, rng)):
            if night is None:
                dark = darken(day, rng)
            else:
                dark = _synthdark_night(night, day, float(rng.uniform(0.005, 0.05)), rng)
            stem = f"{Path(name).stem}_{i:02d}"
            for sub, img in (("dark", dark), ("day", day)):
                ok, buf = cv2.imencode(".png", img)
                atomic_write_bytes(out / sub / f"{stem}.png", buf.tobytes())
            count += 1
    log.info("wrote %d %s pairs to %s", count, split, out)
    return out

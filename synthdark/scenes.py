"""Scene material: aerial-like backgrounds, target cut-outs with alpha masks, and photo crops.

All photographs come from the files inside scikit-image's wheel (``skimage.data.data_dir``), read with
OpenCV; nothing is downloaded. Procedural textures (multi-octave value noise) fill the rest. Images are
H x W x 3 uint8 BGR; masks are H x W float32 in {0, 1}.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from functools import lru_cache
from importlib import resources
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import yaml

from nighttrack.errors import MissingDataError

log = logging.getLogger(__name__)

#: Longest side of a target patch before it is scaled into the frame (pixels).
TARGET_PATCH_SIDE = 128


@lru_cache(maxsize=1)
def scene_catalog() -> dict[str, Any]:
    """The packaged ``scenes.yaml`` (photo lists and the target catalogue)."""
    text = resources.files(__package__).joinpath("scenes.yaml").read_text(encoding="utf-8")
    return yaml.load(text, Loader=getattr(yaml, "CSafeLoader", yaml.SafeLoader))


def photo_dir() -> Path:
    """Folder of the photographs shipped inside scikit-image's wheel."""
    import skimage.data

    return Path(skimage.data.data_dir)


@lru_cache(maxsize=32)
def load_photo(name: str) -> np.ndarray:
    """One scikit-image photograph as H x W x 3 uint8 BGR (grey replicated, alpha dropped)."""
    path = photo_dir() / name
    image = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if image is None:
        raise MissingDataError(f"{path}: scikit-image photograph missing (reinstall scikit-image)")
    if image.ndim == 2:
        image = cv2.cvtColor(image, cv2.COLOR_GRAY2BGR)
    elif image.shape[2] == 4:
        image = image[:, :, :3]
    if image.dtype != np.uint8:
        image = (image // 257).astype(np.uint8)
    image.setflags(write=False)
    return image


def value_noise(rng: np.random.Generator, h: int, w: int, octaves: int = 5, base: int = 4) -> np.ndarray:
    """Multi-octave value noise, H x W float32 in [0, 1] (procedural texture)."""
    out = np.zeros((h, w), dtype=np.float32)
    amp, total = 1.0, 0.0
    for k in range(octaves):
        cells = base * 2**k
        grid = rng.random((max(2, cells * h // max(h, w)) + 1, cells + 1), dtype=np.float32)
        out += amp * cv2.resize(grid, (w, h), interpolation=cv2.INTER_CUBIC)
        total += amp
        amp *= 0.5
    out /= total
    lo, hi = float(out.min()), float(out.max())
    return (out - lo) / max(hi - lo, 1e-6)


def _tint(gray: np.ndarray, colour: np.ndarray) -> np.ndarray:
    """Grey H x W (uint8, or float in [0, 1]) times twice a BGR colour -> H x W x 3 uint8 (saturating)."""
    if gray.dtype != np.uint8:
        gray = (np.clip(gray, 0.0, 1.0) * 255.0 + 0.5).astype(np.uint8)
    m = np.asarray(colour, dtype=np.float32).reshape(3, 1) * np.float32(2.0 / 255.0)
    return cv2.transform(gray[:, :, None], m)


def _texture(rng: np.random.Generator, h: int, w: int) -> np.ndarray:
    """A tiled, scaled scikit-image grey texture, H x W uint8."""
    names = scene_catalog()["textures"]
    tex = load_photo(names[int(rng.integers(len(names)))])[:, :, 0]
    scale = rng.uniform(0.5, 1.5)
    tex = cv2.resize(tex, None, fx=scale, fy=scale, interpolation=cv2.INTER_AREA)
    reps = (h // tex.shape[0] + 1, w // tex.shape[1] + 1)
    return np.tile(tex, reps)[:h, :w]


def make_background(rng: np.random.Generator, h: int, w: int) -> np.ndarray:
    """An aerial-like ground of H x W pixels, BGR uint8: tinted texture, roads, roofs and trees."""
    ground_colour = rng.choice(
        [[60, 120, 80], [90, 110, 120], [70, 100, 110], [100, 100, 100]]
    ) * rng.uniform(0.8, 1.2)
    noise = value_noise(rng, h, w)
    base = cv2.addWeighted(_texture(rng, h, w).astype(np.float32), 0.6 / 255.0, noise, 0.4, 0.0)
    img = _tint(base, ground_colour.astype(np.float32))
    road = _tint(_texture(rng, h, w), np.array([70.0, 70.0, 72.0]))
    for _ in range(int(rng.integers(1, 4))):  # straight roads with a dashed centre line
        width = int(rng.uniform(0.04, 0.09) * min(h, w))
        mask = np.zeros((h, w), np.uint8)
        p0 = (int(rng.integers(-w // 2, w + w // 2)), -10)
        p1 = (int(rng.integers(-w // 2, w + w // 2)), h + 10)
        if rng.random() < 0.5:
            p0, p1 = (-10, int(rng.integers(0, h))), (w + 10, int(rng.integers(0, h)))
        cv2.line(mask, p0, p1, 1, width)
        img[mask > 0] = road[mask > 0]
        length = float(np.hypot(p1[0] - p0[0], p1[1] - p0[1]))
        period = max(16, width)
        for a in np.arange(0.0, length, period) / length:  # dashes: half of each period painted
            b = min(a + 0.5 * period / length, 1.0)
            q0 = (int(p0[0] + a * (p1[0] - p0[0])), int(p0[1] + a * (p1[1] - p0[1])))
            q1 = (int(p0[0] + b * (p1[0] - p0[0])), int(p0[1] + b * (p1[1] - p0[1])))
            cv2.line(img, q0, q1, (200, 200, 200), max(1, width // 12))
    photos = scene_catalog()["photos"]
    for _ in range(int(rng.integers(3, 9))):  # roofs and yards: rectangles of photo or texture
        bw, bh = (int(rng.uniform(0.06, 0.2) * w), int(rng.uniform(0.06, 0.25) * h))
        x, y = int(rng.integers(0, max(1, w - bw))), int(rng.integers(0, max(1, h - bh)))
        if rng.random() < 0.5:
            src = load_photo(photos[int(rng.integers(len(photos)))])
        else:
            src = _tint(_texture(rng, bh, bw), rng.uniform(40, 140, 3).astype(np.float32))
        img[y : y + bh, x : x + bw] = cv2.resize(src, (bw, bh), interpolation=cv2.INTER_AREA)
    trees = np.zeros((h, w), np.uint8)
    for _ in range(int(rng.integers(5, 30))):
        centre = (int(rng.integers(0, w)), int(rng.integers(0, h)))
        cv2.circle(trees, centre, int(rng.uniform(0.01, 0.04) * min(h, w)) + 2, 1, -1)
    foliage = _tint(0.3 + 0.7 * value_noise(rng, h, w, base=16), np.array([30.0, 70.0, 35.0]))
    img[trees > 0] = foliage[trees > 0]
    return img


@dataclass
class Target:
    """A target cut-out: ``image`` h x w x 3 uint8 BGR, ``alpha`` h x w float32 in {0, 1}, its class."""

    name: str
    cls: str
    image: np.ndarray
    alpha: np.ndarray


def _shape_mask(kind: str, h: int, w: int, rng: np.random.Generator) -> np.ndarray:
    mask = np.zeros((h, w), np.uint8)
    if kind == "ellipse":
        cv2.ellipse(mask, (w // 2, h // 2), (int(w * 0.47), int(h * 0.47)), 0, 0, 360, 1, -1)
    else:  # rounded rectangle
        r = int(min(h, w) * rng.uniform(0.1, 0.3))
        cv2.rectangle(mask, (r, 1), (w - 1 - r, h - 2), 1, -1)
        cv2.rectangle(mask, (1, r), (w - 2, h - 1 - r), 1, -1)
        for cx, cy in ((r, r), (w - 1 - r, r), (r, h - 1 - r), (w - 1 - r, h - 1 - r)):
            cv2.circle(mask, (cx, cy), r, 1, -1)
    return mask.astype(np.float32)


def _car(rng: np.random.Generator, aspect: float) -> tuple[np.ndarray, np.ndarray]:
    """A procedural top view of a vehicle: body colour, shading, dark windows; (image, alpha)."""
    h = TARGET_PATCH_SIDE
    w = max(8, int(h / aspect))
    colour = rng.uniform(20, 235, 3).astype(np.float32)
    shade = 0.75 + 0.25 * np.cos(np.linspace(-1.3, 1.3, w))[None, :] * np.ones((h, 1))
    img = np.clip(colour[None, None, :] * shade[:, :, None], 0, 255).astype(np.uint8)
    glass = (40, 35, 30)
    cv2.rectangle(img, (int(w * 0.15), int(h * 0.18)), (int(w * 0.85), int(h * 0.32)), glass, -1)
    cv2.rectangle(img, (int(w * 0.18), int(h * 0.75)), (int(w * 0.82), int(h * 0.85)), glass, -1)
    return img, _shape_mask("roundrect", h, w, rng)


def make_target(rng: np.random.Generator, name: str | None = None) -> Target:
    """A target from the catalogue (``name``, or drawn), with crop and colour jitter."""
    entries = scene_catalog()["targets"]
    entry = next((e for e in entries if e["name"] == name), None) if name else None
    if entry is None:
        entry = entries[int(rng.integers(len(entries)))]
    if entry["kind"] == "car":
        image, alpha = _car(rng, float(entry.get("aspect", rng.uniform(1.8, 2.4))))
    else:
        src = load_photo(entry["file"])
        H, W = src.shape[:2]
        x0, y0, x1, y1 = (np.asarray(entry["crop"]) + rng.uniform(-0.02, 0.02, 4)).clip(0, 1)
        crop = src[
            int(y0 * H) : max(int(y1 * H), int(y0 * H) + 8), int(x0 * W) : max(int(x1 * W), int(x0 * W) + 8)
        ]
        scale = TARGET_PATCH_SIDE / max(crop.shape[:2])
        image = cv2.resize(crop, None, fx=scale, fy=scale, interpolation=cv2.INTER_AREA)
        h, w = image.shape[:2]
        if entry["kind"] == "silhouette":
            m = load_photo(entry["mask_file"])[:, :, 0]
            alpha = (cv2.resize(m, (w, h), interpolation=cv2.INTER_AREA) < 128).astype(np.float32)
        else:
            alpha = _shape_mask(entry["kind"], h, w, rng)
    gain = rng.uniform(0.8, 1.2, 3).astype(np.float32)
    image = np.clip(image.astype(np.float32) * gain, 0, 255).astype(np.uint8)
    return Target(entry["name"], entry["class"], image, alpha)


def random_crop(rng: np.random.Generator, size: int) -> np.ndarray:
    """A size x size BGR crop of a scikit-image photo, a tinted grey photo, a background or a texture,

    randomly scaled, flipped and rotated by multiples of 90 degrees (training-pair sources)."""
    cat = scene_catalog()
    kind = rng.random()
    if kind < 0.55:
        src = load_photo(cat["photos"][int(rng.integers(len(cat["photos"])))])
    elif kind < 0.7:
        grey = load_photo(cat["grey_photos"][int(rng.integers(len(cat["grey_photos"])))])[:, :, 0]
        src = _tint(grey, rng.uniform(90, 160, 3).astype(np.float32))
    else:
        src = make_background(rng, size * 2, size * 2)
    scale = rng.uniform(0.6, 1.6) * size / min(src.shape[:2]) * rng.uniform(1.0, 2.5)
    scale = max(scale, size / min(src.shape[:2]))
    img = cv2.resize(
        src, None, fx=scale, fy=scale, interpolation=cv2.INTER_AREA if scale < 1 else cv2.INTER_CUBIC
    )
    y = int(rng.integers(0, img.shape[0] - size + 1))
    x = int(rng.integers(0, img.shape[1] - size + 1))
    crop = img[y : y + size, x : x + size]
    if rng.random() < 0.5:
        crop = crop[:, ::-1]
    return np.ascontiguousarray(np.rot90(crop, int(rng.integers(4))))

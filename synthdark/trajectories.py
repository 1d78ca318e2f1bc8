"""Smooth random motion: target paths, camera pan/zoom/rotation, scale and aspect curves.

All functions are vectorised over frames and return float64 arrays with one row per frame (30 fps).
"""

from __future__ import annotations

import numpy as np


def smooth_noise(rng: np.random.Generator, n: int, sigma_frames: float, dims: int = 1) -> np.ndarray:
    """n x dims stationary Gaussian noise, zero mean and unit variance (per sample, over the process, not
    re-normalised per sequence: a short sequence changes as slowly as a long one), low-pass filtered
    with a Gaussian of ``sigma_frames`` frames."""
    pad = int(3 * sigma_frames) + 1
    white = rng.standard_normal((n + 2 * pad, dims))
    k = np.exp(-0.5 * (np.arange(-pad, pad + 1) / max(sigma_frames, 1e-3)) ** 2)
    k /= np.sqrt(np.sum(k**2))  # unit variance of the filtered process
    return np.stack([np.convolve(white[:, d], k, mode="valid") for d in range(dims)], axis=1)[:n]


def burst_envelope(rng: np.random.Generator, n: int, bursts: int, peak: float, width: float) -> np.ndarray:
    """Speed multiplier per frame: 1 with ``bursts`` smooth bumps up to ``peak`` lasting ~``width`` frames."""
    bump = np.zeros(n)
    t = np.arange(n)
    for _ in range(bursts):  # overlapping bursts do not add up: the speed never exceeds peak x
        c = rng.uniform(0.15 * n, 0.9 * n)
        bump = np.maximum(bump, np.exp(-0.5 * ((t - c) / max(width / 2.0, 1.0)) ** 2))
    return 1.0 + (peak - 1.0) * bump


def target_path(
    rng: np.random.Generator,
    n: int,
    start: np.ndarray,
    speed: float,
    bounds: tuple[float, float, float, float],
    speed_envelope: np.ndarray | None = None,
    turn_sigma: float = 20.0,
) -> np.ndarray:
    """n x 2 world positions: a smooth random walk at ``speed`` px/frame, reflected inside ``bounds``.

    Args:
        start: (x, y) at frame 0.
        bounds: (x0, y0, x1, y1) of the allowed region.
        speed_envelope: per-frame speed multiplier (e.g. :func:`burst_envelope`).
        turn_sigma: smoothness of the heading changes, in frames.
    """
    heading = rng.uniform(0, 2 * np.pi) + 1.2 * np.cumsum(smooth_noise(rng, n, turn_sigma)[:, 0]) / turn_sigma
    v = speed * (speed_envelope if speed_envelope is not None else np.ones(n))
    step = np.stack([np.cos(heading), np.sin(heading)], axis=1) * v[:, None]
    step[0] = 0.0
    pos = start[None, :] + np.cumsum(step, axis=0)
    lo = np.array(bounds[:2], dtype=np.float64)
    span = np.array(bounds[2:], dtype=np.float64) - lo
    rel = np.mod(pos - lo, 2 * span)  # reflect at the walls
    return lo + np.where(rel > span, 2 * span - rel, rel)


def follow(path: np.ndarray, gain: float, jitter: np.ndarray | None = None) -> np.ndarray:
    """A camera centre that follows ``path`` (n x 2) with first-order lag ``gain`` in (0, 1], plus jitter."""
    out = np.empty_like(path)
    out[0] = path[0]
    for i in range(1, len(path)):
        out[i] = out[i - 1] + gain * (path[i] - out[i - 1])
    return out if jitter is None else out + jitter


def log_curve(rng: np.random.Generator, n: int, amplitude: float, sigma_frames: float) -> np.ndarray:
    """exp(amplitude * smooth noise) anchored at 1 on frame 0 (a multiplicative scale/aspect/zoom curve)."""
    c = smooth_noise(rng, n, sigma_frames)[:, 0]
    return np.exp(amplitude * (c - c[0]))

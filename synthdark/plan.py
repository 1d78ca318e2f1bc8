"""What one SynthDark sequence will show: scene, target, motion, occluders, distractors, lights.

:func:`plan_sequence` draws everything from one generator. Which challenges are *attempted*
(fast motion, small target, viewpoint change, occlusion, illumination change) is drawn with the preset's
probabilities; the attribute flags written to disk are computed afterwards from what was rendered
(:mod:`.attributes`), so an attempted occlusion that misses is not flagged.

World coordinates are pixels of the background image; the camera maps them to the frame.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from . import trajectories as tr
from .presets import Preset
from .scenes import Target, make_background, make_target, value_noise

#: Side of an occluder patch before it is scaled into the world (pixels).
OCCLUDER_PATCH_SIDE = 96


@dataclass
class Layer:
    """A world-static or moving patch: image h x w x 3 BGR uint8, alpha h x w {0, 1}, per-frame pose.

    ``pos`` n x 2 world centre, ``scale`` n (world pixels per patch pixel along x), ``aspect`` n (y scale
    relative to x), ``angle`` n (radians).
    """

    image: np.ndarray
    alpha: np.ndarray
    pos: np.ndarray
    scale: np.ndarray
    aspect: np.ndarray
    angle: np.ndarray


@dataclass
class Lights:
    """Illumination relative to the sequence's light level (1 = the level the camera exposes for).

    ``ambient`` n per-frame factor of the ambient light (sky glow; exposure ramps); ``pools`` k x 3 (world
    x, y, sigma in world pixels); ``amplitude`` n x k per-frame pool strength (flicker); ``colour`` k x 3
    linear **RGB** colour of each lamp; ``ambient_colour`` 3 linear RGB of the ambient light (its level
    included). A pool is a lamp's light on the ground (wide) or the lamp head itself (narrow, saturating).
    """

    ambient: np.ndarray
    pools: np.ndarray
    amplitude: np.ndarray
    colour: np.ndarray = field(default_factory=lambda: np.ones((0, 3)))
    ambient_colour: np.ndarray = field(default_factory=lambda: np.ones(3))


@dataclass
class SequencePlan:
    """Everything needed to render a sequence (see the module docstring)."""

    name: str
    cls: str
    frames: int
    size: tuple[int, int]  # (width, height) of the frames
    light: float
    background: np.ndarray
    target: Layer
    distractors: list[Layer]
    occluders: list[Layer]
    camera_pos: np.ndarray  # n x 2 world point at the frame centre
    camera_zoom: np.ndarray  # n frame pixels per world pixel
    camera_angle: np.ndarray  # n radians
    lights: Lights
    attempted: dict[str, bool] = field(default_factory=dict)
    tilt: np.ndarray | None = None  # 3 x 3 homography top-down frame -> oblique frame, None = from above

    def camera_matrix(self, t: int) -> np.ndarray:
        """2 x 3 affine world -> frame at frame ``t``."""
        w, h = self.size
        z, a = self.camera_zoom[t], self.camera_angle[t]
        r = z * np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
        return np.hstack([r, (np.array([w / 2, h / 2]) - r @ self.camera_pos[t])[:, None]])


def _occluder_patch(rng: np.random.Generator, side: int) -> tuple[np.ndarray, np.ndarray]:
    """A foliage blob or a sign board: (image side x side BGR, alpha side x side {0, 1})."""
    import cv2

    if rng.random() < 0.6:
        n = value_noise(rng, side, side, octaves=4, base=3)
        yy, xx = np.mgrid[:side, :side] / (side - 1) - 0.5
        alpha = ((n * 0.5 + 0.75 - 2.2 * np.hypot(xx, yy)) > 0.35).astype(np.float32)
        g = 0.4 + 0.6 * value_noise(rng, side, side, base=12)
        image = np.clip(g[:, :, None] * np.array([35.0, 85.0, 40.0]) * rng.uniform(0.7, 1.3), 0, 255)
        return image.astype(np.uint8), alpha
    alpha = np.ones((side, side), np.float32)
    image = np.full((side, side, 3), rng.uniform(30, 200, 3), dtype=np.float32)
    image *= (0.85 + 0.15 * value_noise(rng, side, side))[:, :, None]
    cv2.rectangle(
        image,
        (side // 8, side // 8),
        (side - side // 8, side - side // 8),
        (230, 230, 230),
        max(1, side // 20),
    )
    return np.clip(image, 0, 255).astype(np.uint8), alpha


def _lamp_colours(rng: np.random.Generator, preset: Preset, k: int) -> np.ndarray:
    """k x 3 linear RGB lamp colours: one dominant kind per sequence (often), else each lamp its own."""
    kinds = list(preset.lamp_palette)
    p = np.array([preset.lamp_palette[c] for c in kinds], dtype=np.float64)
    p /= p.sum()
    if rng.random() < preset.dominant_lamp:
        picks = np.full(k, int(rng.choice(len(kinds), p=p)))
    else:
        picks = rng.choice(len(kinds), size=k, p=p)
    return np.array([preset.lamp_colours[kinds[i]] for i in picks], dtype=np.float64).reshape(k, 3)


def _plan_lights(
    rng: np.random.Generator,
    preset: Preset,
    iv: bool,
    pos: np.ndarray,
    world: tuple[int, int],
    n: int,
    h: int,
) -> Lights:
    """Night lighting: dim ambient, coloured street lamps with steep fall-off and their bright heads.

    Every sequence gets scenery lamps anywhere in the world, some of them near the target's path; an
    illumination-change sequence adds stronger lamps along the path, exposure ramps and flicker.
    """
    ambient = np.ones(n)
    k_s = int(rng.integers(preset.scenery_lamps[0], preset.scenery_lamps[1] + 1))
    near = rng.random(k_s) < preset.lamp_near_path
    spots = pos[(rng.uniform(0, 1, k_s) * (n - 1)).astype(int)] + rng.normal(0, 0.25 * h, (k_s, 2))
    anywhere = np.column_stack([rng.uniform(0, world[0], k_s), rng.uniform(0, world[1], k_s)])
    centres = np.where(near[:, None], spots, anywhere)
    sigma = rng.uniform(*preset.lamp_sigma, k_s) * h
    gains = rng.uniform(*preset.scenery_lamp_gain, k_s)
    amplitude = np.tile(gains, (n, 1))
    pools = np.column_stack([centres, sigma])
    if iv:
        k = int(rng.integers(preset.lamps[0], preset.lamps[1] + 1))
        when = (rng.uniform(0.1, 1.0, k) * (n - 1)).astype(int)
        path_centres = pos[when] + rng.normal(0, 0.05 * h, (k, 2))
        path_pools = np.column_stack([path_centres, rng.uniform(*preset.lamp_sigma, k) * h])
        path_amp = np.tile(rng.uniform(*preset.pool_gain, k), (n, 1))
        if rng.random() < preset.ramp:
            t0, t1 = sorted(rng.uniform(0.2, 1.0, 2) * n)
            ratio = rng.uniform(*(preset.ramp_dim if rng.random() < 0.5 else preset.ramp_bright))
            ambient = np.interp(np.arange(n), [t0, max(t1, t0 + 10)], [1.0, ratio])
        if rng.random() < preset.flicker:
            j = int(rng.integers(k))
            period = rng.uniform(*preset.flicker_period)
            path_amp[:, j] *= 0.5 + 0.5 * (np.sin(2 * np.pi * np.arange(n) / period) > 0)
        pools = np.vstack([pools, path_pools])
        amplitude = np.hstack([amplitude, path_amp])
    colour = _lamp_colours(rng, preset, len(pools))
    # the lamp heads: narrow, very bright spots at some pool centres (they saturate, as in real footage)
    heads = rng.random(len(pools)) < preset.lamp_heads
    head_pools = np.column_stack([pools[heads, :2], np.full(int(heads.sum()), preset.lamp_head_sigma * h)])
    head_amp = amplitude[:, heads] * rng.uniform(*preset.lamp_head_gain, int(heads.sum()))
    pools = np.vstack([pools, head_pools])
    amplitude = np.hstack([amplitude, head_amp])
    colour = np.vstack([colour, colour[heads]])
    level = rng.uniform(*preset.ambient_level)
    ambient_colour = level * np.asarray(preset.ambient_colour, dtype=np.float64)
    return Lights(ambient, pools, amplitude, colour, ambient_colour)


def _layer(target: Target, pos, scale, aspect, angle) -> Layer:
    return Layer(target.image, target.alpha, pos, scale, aspect, angle)


def plan_sequence(
    rng: np.random.Generator, name_hint: str, preset: Preset, frames: int, light: float
) -> SequencePlan:
    """Draw one sequence from ``rng`` with the preset's probabilities and ranges (see ``presets.yaml``)."""
    w, h = preset.size
    n = frames
    attempt = {k: bool(rng.random() < preset.challenges[k]) for k in ("FM", "LR", "VC", "OCC", "IV")}
    world = (int(w * preset.world_scale), int(h * preset.world_scale))
    background = make_background(rng, world[1], world[0])
    target = make_target(rng)
    side = max(target.image.shape[:2])
    side_px = rng.uniform(*(preset.target_side_small if attempt["LR"] else preset.target_side)) * h
    margin = 0.2 * min(world)
    bounds = (margin, margin, world[0] - margin, world[1] - margin)
    start = np.array(
        [rng.uniform(bounds[0] + w / 2, bounds[2] - w / 2), rng.uniform(bounds[1] + h / 2, bounds[3] - h / 2)]
    )
    speed = rng.uniform(*preset.speed) * h
    envelope = None
    if attempt["FM"]:
        bursts = int(rng.integers(preset.fast_bursts[0], preset.fast_bursts[1] + 1))
        peak = max(rng.uniform(*preset.fast_speed) * h / speed, 1.0)
        envelope = tr.burst_envelope(rng, n, bursts, peak, preset.burst_frames)
    pos = tr.target_path(rng, n, start, speed, bounds, envelope)
    scale = side_px / side * tr.log_curve(rng, n, preset.scale_change, 40)
    if attempt["VC"]:
        aspect = tr.log_curve(rng, n, rng.uniform(*preset.vc_aspect_change), 30)
        swing = np.deg2rad(rng.uniform(*preset.vc_rotation_deg))
        angle = rng.uniform(0, 2 * np.pi) + swing * np.sin(np.linspace(0, rng.uniform(0.5, 1.5) * np.pi, n))
    else:
        aspect = tr.log_curve(rng, n, preset.still_aspect_change, 40)
        wobble = np.deg2rad(preset.still_rotation_deg)
        angle = rng.uniform(0, 2 * np.pi) + wobble * tr.smooth_noise(rng, n, 40)[:, 0]
    tlayer = _layer(target, pos, scale, aspect, angle)

    # camera: follows the target with lag, pans, zooms and rotates a little
    lag = preset.camera_follow_fast if attempt["FM"] else preset.camera_follow
    cam_pos = tr.follow(pos, lag, preset.camera_jitter * h * tr.smooth_noise(rng, n, 50, dims=2))
    zoom = tr.log_curve(rng, n, preset.zoom_change, 60)
    cam_angle = np.deg2rad(preset.camera_rotation_deg) * tr.smooth_noise(rng, n, 80)[:, 0]

    distractors = []
    for _ in range(int(rng.integers(preset.distractors[0], preset.distractors[1] + 1))):
        twin = make_target(rng, target.name)
        dstart = start + rng.uniform(-0.4, 0.4, 2) * np.array([w, h])
        dpos = tr.target_path(rng, n, dstart, speed * rng.uniform(0.5, 1.2), bounds)
        dscale = scale[0] * rng.uniform(0.8, 1.2) * tr.log_curve(rng, n, 0.1, 40)
        distractors.append(_layer(twin, dpos, dscale, np.ones(n), np.full(n, rng.uniform(0, 2 * np.pi))))

    occluders = []
    if attempt["OCC"]:
        for _ in range(int(rng.integers(preset.occluders[0], preset.occluders[1] + 1))):
            t_occ = int(rng.uniform(*preset.occlusion_time) * n)
            full = rng.random() < preset.full_occlusion
            factor = rng.uniform(*(preset.full_occluder_size if full else preset.partial_occluder_size))
            size = side_px / zoom[t_occ] * factor
            centre = pos[t_occ] + (0 if full else rng.uniform(-0.45, 0.45, 2) * side_px)
            img, alpha = _occluder_patch(rng, OCCLUDER_PATCH_SIDE)
            where = np.repeat(centre[None], n, 0)
            occluders.append(
                Layer(img, alpha, where, np.full(n, size / OCCLUDER_PATCH_SIDE), np.ones(n), np.zeros(n))
            )

    lights = _plan_lights(rng, preset, attempt["IV"], pos, world, n, h)
    tilt = None
    if rng.random() < preset.oblique:  # an oblique view: the near (bottom) side magnified
        import cv2

        k = rng.uniform(*preset.oblique_squeeze) / 2
        src = np.float32([[0, 0], [w, 0], [w * (1 - k), h], [w * k, h]])
        dst = np.float32([[0, 0], [w, 0], [w, h], [0, h]])
        tilt = cv2.getPerspectiveTransform(src, dst)
    return SequencePlan(
        name=name_hint,
        cls=target.cls,
        frames=n,
        size=(w, h),
        light=light,
        background=background,
        target=tlayer,
        distractors=distractors,
        occluders=occluders,
        camera_pos=cam_pos,
        camera_zoom=zoom,
        camera_angle=cam_angle,
        lights=lights,
        attempted=attempt,
        tilt=tilt,
    )

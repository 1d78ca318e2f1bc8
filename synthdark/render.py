"""Render a :class:`~.plan.SequencePlan` frame by frame: daylight frame, light map, visible target mask.

Per frame: one warp of the background, small warps of each patch into its own region of interest
(target, distractors, occluders), a light map computed on a coarse grid and resized. The target's
ground truth is the axis-aligned box of its *visible* mask (alpha > 0.5, not covered by an occluder,
inside the frame): x = first column, w = last column - first column + 1 (same for y, h), 0-based pixels.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from .plan import Layer, SequencePlan

#: The light map is computed on a grid this many pixels apart, then resized.
LIGHT_GRID_STRIDE = 8


@dataclass
class TargetStats:
    """What was rendered of the target in one frame (pixels, 0-based frame coordinates).

    Attributes:
        box: (x, y, w, h) of the visible mask, or None when nothing is visible.
        visible: visible pixels (in the frame and not occluded).
        in_frame: target pixels inside the frame before occlusion.
        projected: target area in pixels including any part outside the frame.
        occluded: in-frame target pixels covered by an occluder.
        light: mean light factor over the visible (else in-frame) target pixels (1 = base level).
        angle: target rotation in radians (world), aspect: its y/x stretch.
    """

    box: tuple[int, int, int, int] | None
    visible: int
    in_frame: int
    projected: float
    occluded: int
    light: float
    angle: float
    aspect: float


@dataclass
class RenderedFrame:
    """One rendered frame: ``day`` H x W x 3 BGR uint8, ``light`` H x W x 3 float32 linear RGB, target stats.

    ``mask`` (H x W bool, the visible target) is kept only when asked for.
    """

    day: np.ndarray
    light: np.ndarray
    target: TargetStats
    mask: np.ndarray | None = None


def _layer_matrix(layer: Layer, t: int, camera: np.ndarray) -> np.ndarray:
    """2 x 3 affine patch pixel -> frame pixel at frame t."""
    h, w = layer.alpha.shape
    s, a, ang = layer.scale[t], layer.aspect[t], layer.angle[t]
    c, si = np.cos(ang), np.sin(ang)
    lin = np.array([[c, -si], [si, c]]) @ np.diag([s, s * a])
    world = np.hstack([lin, (layer.pos[t] - lin @ np.array([(w - 1) / 2, (h - 1) / 2]))[:, None]])
    return camera[:, :2] @ world + np.hstack([np.zeros((2, 2)), camera[:, 2:]])


def _warp_into_roi(layer: Layer, m: np.ndarray, size: tuple[int, int]):
    """Warp a patch into the frame region it covers: (x0, y0, image ROI, mask ROI) or None when outside."""
    h, w = layer.alpha.shape
    corners = np.array([[0, 0, 1], [w, 0, 1], [0, h, 1], [w, h, 1]], dtype=np.float64) - [0.5, 0.5, 0]
    pts = corners @ m.T
    x0, y0 = np.floor(pts.min(axis=0)).astype(int)
    x1, y1 = np.ceil(pts.max(axis=0)).astype(int) + 1
    x0, y0, x1, y1 = max(x0, 0), max(y0, 0), min(x1, size[0]), min(y1, size[1])
    if x1 <= x0 or y1 <= y0:
        return None
    mr = m.copy()
    mr[:, 2] -= (x0, y0)
    roi = (x1 - x0, y1 - y0)
    img = cv2.warpAffine(layer.image, mr, roi, flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    alpha = cv2.warpAffine(layer.alpha, mr, roi, flags=cv2.INTER_LINEAR, borderValue=0.0)
    return x0, y0, img, alpha > 0.5


class Renderer:
    """Renders frames of one plan; frames can be rendered in any order."""

    def __init__(self, plan: SequencePlan):
        self.plan = plan
        w, h = plan.size
        s = LIGHT_GRID_STRIDE
        gx, gy = np.meshgrid(
            np.arange(0, w + s, s, dtype=np.float64), np.arange(0, h + s, s, dtype=np.float64)
        )
        self._grid = np.stack([gx, gy], axis=-1)  # coarse frame coordinates
        self._grid_shape = gx.shape
        # a reflected border, once, so that the per-frame warp can use the cheaper constant border
        self._pad = (w, h)
        self._background = cv2.copyMakeBorder(plan.background, h, h, w, w, cv2.BORDER_REFLECT)

    def light_map(self, t: int, camera: np.ndarray) -> np.ndarray:
        """H x W x 3 float32 linear **RGB** light at frame t: ambient(t) + coloured lamps (Gaussian pools).

        Pools narrower than the coarse grid (lamp heads) are drawn at full resolution around their centre.
        """
        plan, lights = self.plan, self.plan.lights
        w, h = plan.size
        s = LIGHT_GRID_STRIDE
        coarse = np.empty(self._grid_shape + (3,), dtype=np.float64)
        coarse[:] = lights.ambient[t] * lights.ambient_colour
        inv = cv2.invertAffineTransform(camera)
        zoom = float(np.sqrt(abs(np.linalg.det(camera[:, :2]))))
        wide = lights.pools[:, 2] * zoom >= s
        if wide.any():
            pools = lights.pools[wide]
            world = self._grid @ inv[:, :2].T + inv[:, 2]
            d2 = ((world[:, :, None, :] - pools[None, None, :, :2]) ** 2).sum(-1)
            weight = lights.amplitude[t, wide] * np.exp(-0.5 * d2 / pools[:, 2] ** 2)
            coarse += weight @ lights.colour[wide]
        big = cv2.resize(coarse.astype(np.float32), (self._grid_shape[1] * s, self._grid_shape[0] * s))
        big = np.ascontiguousarray(big[:h, :w])
        for j in np.flatnonzero(~wide):  # lamp heads: a few pixels, drawn where they are
            cx, cy = camera[:, :2] @ lights.pools[j, :2] + camera[:, 2]
            r = lights.pools[j, 2] * zoom
            x0, x1 = int(max(cx - 4 * r, 0)), int(min(cx + 4 * r + 2, w))
            y0, y1 = int(max(cy - 4 * r, 0)), int(min(cy + 4 * r + 2, h))
            if x1 <= x0 or y1 <= y0:
                continue
            yy, xx = np.mgrid[y0:y1, x0:x1]
            spot = lights.amplitude[t, j] * np.exp(
                -0.5 * ((xx - cx) ** 2 + (yy - cy) ** 2) / max(r, 0.5) ** 2
            )
            big[y0:y1, x0:x1] += (spot[:, :, None] * lights.colour[j]).astype(np.float32)
        return big

    def render(self, t: int, keep_mask: bool = False, with_target: bool = True) -> RenderedFrame:
        """Frame ``t``: daylight image, light map, target stats (``with_target=False``: scene only)."""
        plan = self.plan
        w, h = plan.size
        cam = plan.camera_matrix(t)
        padded = cam.copy()
        padded[:, 2] -= cam[:, :2] @ np.array(self._pad, dtype=np.float64)
        day = cv2.warpAffine(self._background, padded, (w, h), flags=cv2.INTER_LINEAR)
        for layer in plan.distractors:
            got = _warp_into_roi(layer, _layer_matrix(layer, t, cam), (w, h))
            if got:
                x0, y0, img, m = got
                roi = day[y0 : y0 + m.shape[0], x0 : x0 + m.shape[1]]
                roi[m] = img[m]
        light = self.light_map(t, cam)
        tl = plan.target
        mt = _layer_matrix(tl, t, cam)
        projected = float(tl.alpha.sum() * abs(np.linalg.det(mt[:, :2])))
        got = _warp_into_roi(tl, mt, (w, h)) if with_target else None
        target = np.zeros((h, w), bool)  # in-frame target pixels
        if got:
            x0, y0, img, m = got
            roi = day[y0 : y0 + m.shape[0], x0 : x0 + m.shape[1]]
            roi[m] = img[m]
            target[y0 : y0 + m.shape[0], x0 : x0 + m.shape[1]] = m
        hidden = np.zeros((h, w), bool)  # occluder pixels, drawn over everything
        for layer in plan.occluders:
            occ = _warp_into_roi(layer, _layer_matrix(layer, t, cam), (w, h))
            if occ:
                ox, oy, oimg, om = occ
                roi = day[oy : oy + om.shape[0], ox : ox + om.shape[1]]
                roi[om] = oimg[om]
                hidden[oy : oy + om.shape[0], ox : ox + om.shape[1]] |= om
        if plan.tilt is not None:  # oblique view: warp the top-down frame and its masks
            tilt = plan.tilt
            day = cv2.warpPerspective(
                day, tilt, (w, h), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REFLECT
            )
            light = cv2.warpPerspective(
                light, tilt, (w, h), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REFLECT
            )
            nearest = dict(flags=cv2.INTER_NEAREST, borderValue=0)
            target = cv2.warpPerspective(target.view(np.uint8), tilt, (w, h), **nearest).view(bool)
            hidden = cv2.warpPerspective(hidden.view(np.uint8), tilt, (w, h), **nearest).view(bool)
            cx, cy = mt @ np.array([(tl.alpha.shape[1] - 1) / 2, (tl.alpha.shape[0] - 1) / 2, 1.0])
            projected *= abs(np.linalg.det(tilt)) / abs(tilt[2] @ np.array([cx, cy, 1.0])) ** 3
        visible = target & ~hidden
        n_target, n_visible = int(target.sum()), int(visible.sum())
        box = None
        level = light.mean(axis=2) if light.ndim == 3 else light  # the light's strength, colour aside
        lit = float(level[h // 2, w // 2])
        if n_visible:
            ys, xs = np.nonzero(visible)
            box = (int(xs.min()), int(ys.min()), int(xs.max() - xs.min()) + 1, int(ys.max() - ys.min()) + 1)
            lit = float(level[visible].mean())
        elif n_target:
            lit = float(level[target].mean())
        stats = TargetStats(
            box,
            n_visible,
            n_target,
            projected,
            n_target - n_visible,
            lit,
            float(tl.angle[t]),
            float(tl.aspect[t]),
        )
        visible_mask = visible if keep_mask else None
        return RenderedFrame(day=day, light=light, target=stats, mask=visible_mask)

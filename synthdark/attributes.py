"""UAVDark135 attribute flags (VC, FM, LR, OCC, IV) computed from what was rendered.

The flags follow the UAV123 / UAVDark135 definitions, with pixel thresholds given at 1280 x 720 and
scaled to the frame (motion with the diagonal, area with the area); the numbers are in ``presets.yaml``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from .render import TargetStats

#: UAVDark135's attribute order (the order of the flags in each attribute file).
ATTRIBUTES = ("VC", "FM", "LR", "OCC", "IV")


@dataclass(frozen=True)
class SequenceStatistics:
    """Per-sequence summary of the rendered target (what the flags are decided on).

    Attributes:
        max_motion: largest centre displacement between consecutive labelled frames (pixels).
        min_area: smallest labelled box area (pixels).
        max_aspect_change: largest factor between a box's aspect ratio and frame 0's.
        max_rotation_deg: largest rotation against frame 0 (degrees).
        max_occlusion: largest fraction of the in-frame target hidden by occluders.
        light_ratio: max / min of the light on the target over frames where it is in view.
        absent_frames: frames whose ground truth is NaN.
    """

    max_motion: float
    min_area: float
    max_aspect_change: float
    max_rotation_deg: float
    max_occlusion: float
    light_ratio: float
    absent_frames: int

    def to_dict(self) -> dict[str, float]:
        return {k: float(v) for k, v in self.__dict__.items()}


def ground_truth(stats: Sequence[TargetStats], nan_visible_fraction: float) -> np.ndarray:
    """N x 4 float (x, y, w, h) boxes of the visible masks; NaN rows for hidden or out-of-view frames.

    A frame is NaN when its visible pixels are fewer than ``nan_visible_fraction`` of the target's
    projected area (fully occluded, out of view, or only a sliver left).
    """
    gt = np.full((len(stats), 4), np.nan)
    for i, s in enumerate(stats):
        if s.box is not None and s.visible >= max(1.0, nan_visible_fraction * s.projected):
            gt[i] = s.box
    return gt


def sequence_statistics(stats: Sequence[TargetStats], gt: np.ndarray) -> SequenceStatistics:
    """Summarise the rendered target of one sequence (see :class:`SequenceStatistics`)."""
    valid = ~np.isnan(gt[:, 0])
    centres = gt[:, :2] + gt[:, 2:] / 2
    both = valid[1:] & valid[:-1]
    motion = np.linalg.norm(np.diff(centres, axis=0), axis=1)[both]
    area = (gt[:, 2] * gt[:, 3])[valid]
    ratio = (gt[:, 2] / gt[:, 3])[valid]
    aspect_change = np.maximum(ratio / ratio[0], ratio[0] / ratio) if len(ratio) else np.ones(1)
    angle = np.array([s.angle for s in stats])
    rotation = np.abs(np.rad2deg(np.angle(np.exp(1j * (angle - angle[0])))))
    occ = np.array([s.occluded / s.in_frame if s.in_frame else 0.0 for s in stats])
    lit = np.array([s.light for s in stats if s.in_frame > 0])
    return SequenceStatistics(
        max_motion=float(motion.max()) if len(motion) else 0.0,
        min_area=float(area.min()) if len(area) else 0.0,
        max_aspect_change=float(aspect_change.max()),
        max_rotation_deg=float(rotation.max()),
        max_occlusion=float(occ.max()),
        light_ratio=float(lit.max() / max(lit.min(), 1e-6)) if len(lit) else 1.0,
        absent_frames=int((~valid).sum()),
    )


def attribute_flags(
    summary: SequenceStatistics, size: tuple[int, int], rules: dict[str, Any]
) -> dict[str, bool]:
    """The five UAVDark135 flags for a sequence of frames ``size`` = (width, height)."""
    rw, rh = rules["reference_size"]
    w, h = size
    motion_scale = float(np.hypot(w, h) / np.hypot(rw, rh))
    area_scale = float(w * h / (rw * rh))
    return {
        "VC": summary.max_aspect_change >= rules["vc_aspect_ratio"]
        or summary.max_rotation_deg >= rules["vc_rotation_deg"],
        "FM": summary.max_motion > rules["fm_pixels"] * motion_scale,
        "LR": summary.min_area < rules["lr_pixels"] * area_scale,
        "OCC": summary.max_occlusion >= rules["occ_fraction"],
        "IV": summary.light_ratio >= rules["iv_ratio"],
    }

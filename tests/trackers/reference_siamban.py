"""An independent, straightforward reference of SiamBAN's tracker (written from hqucv/siamban's behaviour).

Loops over the points instead of vectorisation; pysot's padded-canvas crop (:func:`ref_crop`); the
head's full forward every frame (template kernels recomputed, per-level exp(loc_scale * loc) and the
softmax level fusion written out). Used only to check ``nighttrack.trackers.siamban`` box for box.
"""

from __future__ import annotations

import math

import torch

from .reference_pysot import ref_crop, ref_window


def ref_points(score_size, stride=8):
    """(x, y) per point in (row, col) order: -(S // 2) * stride + stride * k."""
    ori = -(score_size // 2) * stride
    return [(ori + stride * j, ori + stride * i) for i in range(score_size) for j in range(score_size)]


def ref_head(head, zs, xs):
    """MultiBAN's forward written out: per level cls / exp(scale * loc), then softmax-weighted sums."""
    cls, loc = [], []
    for i, (z, x) in enumerate(zip(zs, xs)):
        level = getattr(head, f"box{i + 2}")
        cls.append(level.cls(z, x))
        loc.append(torch.exp(level.loc(z, x) * head.loc_scale[i]))
    if not head.weighted:
        return sum(cls) / len(cls), sum(loc) / len(loc)
    n = len(cls)
    ec = [math.exp(float(head.cls_weight[i])) for i in range(n)]
    el = [math.exp(float(head.loc_weight[i])) for i in range(n)]
    c = sum(cls[i] * (ec[i] / sum(ec)) for i in range(n))
    lo = sum(loc[i] * (el[i] / sum(el)) for i in range(n))
    return c, lo


def _sz(w, h):
    pad = (w + h) * 0.5
    return math.sqrt((w + pad) * (h + pad))


class RefSiamBAN:
    """SiamBAN's tracker, step by step. ``p`` is a BANParams; ``net`` a SiamBANModel (its modules used)."""

    def __init__(self, net, p):
        self.net, self.p = net, p
        self.S = (p.instance_size - p.exemplar_size) // p.stride + 1 + p.base_size
        self.points = ref_points(self.S, p.stride)
        self.window = ref_window(self.S, 1)

    def init(self, img, bbox):
        x, y, w, h = bbox
        self.center = [x + (w - 1) / 2, y + (h - 1) / 2]
        self.size = [w, h]
        wz = w + self.p.context_amount * (w + h)
        hz = h + self.p.context_amount * (w + h)
        s_z = round(math.sqrt(wz * hz))
        self.avg = img.reshape(-1, 3).mean(axis=0)
        self.z = ref_crop(img, self.center, self.p.exemplar_size, s_z, self.avg)

    @torch.no_grad()
    def track(self, img):
        p = self.p
        w, h = self.size
        wz = w + p.context_amount * (w + h)
        hz = h + p.context_amount * (w + h)
        s_z = math.sqrt(wz * hz)
        scale_z = p.exemplar_size / s_z
        s_x = s_z * (p.instance_size / p.exemplar_size)
        x = ref_crop(img, self.center, p.instance_size, round(s_x), self.avg)
        cls, loc = ref_head(self.net.head, self.net.features(self.z), self.net.features(x))
        S = self.S
        best_val, best_pen, best_score, best_box = -1e30, 0, 0, None
        for i in range(S):
            for j in range(S):
                k = i * S + j
                bg, fg = float(cls[0, 0, i, j]), float(cls[0, 1, i, j])
                m = max(bg, fg)
                score = math.exp(fg - m) / (math.exp(bg - m) + math.exp(fg - m))
                px, py = self.points[k]
                left, top = float(loc[0, 0, i, j]), float(loc[0, 1, i, j])
                right, bottom = float(loc[0, 2, i, j]), float(loc[0, 3, i, j])
                x1, y1, x2, y2 = px - left, py - top, px + right, py + bottom
                cx, cy, pw, ph = (x1 + x2) / 2, (y1 + y2) / 2, x2 - x1, y2 - y1
                sc = _sz(pw, ph) / _sz(w * scale_z, h * scale_z)
                sc = max(sc, 1 / sc)
                rc = (w / h) / (pw / ph)
                rc = max(rc, 1 / rc)
                pen = math.exp(-(rc * sc - 1) * p.penalty_k)
                val = pen * score * (1 - p.window_influence) + self.window[k] * p.window_influence
                if val > best_val:
                    best_val, best_pen, best_score, best_box = val, pen, score, (cx, cy, pw, ph)
        bx, by, bw, bh = (v / scale_z for v in best_box)
        lr = best_pen * best_score * p.lr
        cx, cy = bx + self.center[0], by + self.center[1]
        nw, nh = w * (1 - lr) + bw * lr, h * (1 - lr) + bh * lr
        H, W = img.shape[:2]
        cx, cy = max(0, min(cx, W)), max(0, min(cy, H))
        nw, nh = max(10, min(nw, W)), max(10, min(nh, H))
        self.center, self.size = [cx, cy], [nw, nh]
        return [cx - nw / 2, cy - nh / 2, nw, nh], best_score

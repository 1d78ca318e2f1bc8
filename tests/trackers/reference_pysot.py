"""An independent, straightforward reference of pysot's SiamRPNTracker (written from trackers.md §3).

Loops instead of vectorisation; a full padded uint8 canvas for the crop (as the official code builds
it); the network's full forward (template kernels recomputed every frame, as pysot does). Used only to
check ``nighttrack.trackers.siamrpn`` box for box.
"""

from __future__ import annotations

import math

import cv2
import numpy as np
import torch


def ref_crop(im, pos, model_sz, original_sz, avg):
    c = (original_sz + 1) / 2
    xmin = math.floor(pos[0] - c + 0.5)
    ymin = math.floor(pos[1] - c + 0.5)
    xmax, ymax = xmin + original_sz - 1, ymin + original_sz - 1
    left, top = int(max(0, -xmin)), int(max(0, -ymin))
    right = int(max(0, xmax - im.shape[1] + 1))
    bottom = int(max(0, ymax - im.shape[0] + 1))
    r, cols = im.shape[:2]
    canvas = np.zeros((r + top + bottom, cols + left + right, 3), np.uint8)
    canvas[top : top + r, left : left + cols] = im
    for ch in range(3):  # float written into uint8: truncated
        if top:
            canvas[0:top, left : left + cols, ch] = avg[ch]
        if bottom:
            canvas[r + top :, left : left + cols, ch] = avg[ch]
        if left:
            canvas[:, 0:left, ch] = avg[ch]
        if right:
            canvas[:, cols + left :, ch] = avg[ch]
    patch = canvas[ymin + top : ymax + top + 1, xmin + left : xmax + left + 1]
    if model_sz != original_sz:
        patch = cv2.resize(patch, (model_sz, model_sz))
    return torch.from_numpy(patch.transpose(2, 0, 1)[None].astype(np.float32))


def ref_anchors(score_size, stride=8, ratios=(0.33, 0.5, 1, 2, 3), scales=(8,)):
    rows = []
    for r in ratios:
        ws = int(math.sqrt(stride * stride / r))
        hs = int(ws * r)
        for s in scales:
            for i in range(score_size):
                for j in range(score_size):
                    cx = -(score_size // 2) * stride + stride * j
                    cy = -(score_size // 2) * stride + stride * i
                    rows.append((cx, cy, ws * s, hs * s))
    return rows


def ref_window(score_size, anchor_num):
    h = [0.5 - 0.5 * math.cos(2 * math.pi * k / (score_size - 1)) for k in range(score_size)]
    return [h[i] * h[j] for _ in range(anchor_num) for i in range(score_size) for j in range(score_size)]


def _sz(w, h):
    pad = (w + h) * 0.5
    return math.sqrt((w + pad) * (h + pad))


class RefSiamRPN:
    """pysot's tracker, step by step. ``p`` is an RPNParams; ``net`` a SiamRPNModel (full forward used)."""

    def __init__(self, net, p):
        self.net, self.p = net, p
        self.S = (p.instance_size - p.exemplar_size) // p.stride + 1 + p.base_size
        self.anchors = ref_anchors(self.S, p.stride, p.ratios, p.scales)
        self.window = ref_window(self.S, len(p.ratios) * len(p.scales))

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
        zf, xf = self.net.features(self.z), self.net.features(x)
        cls, loc = self.net.rpn_head(zf, xf)  # the full forward: kernels recomputed
        A, S = len(self.anchors) // (self.S * self.S), self.S
        best_val, best_pen, best_score, best_box = -1e30, 0, 0, None
        for a in range(A):
            for i in range(S):
                for j in range(S):
                    k = a * S * S + i * S + j
                    bg, fg = float(cls[0, a, i, j]), float(cls[0, A + a, i, j])
                    m = max(bg, fg)
                    score = math.exp(fg - m) / (math.exp(bg - m) + math.exp(fg - m))
                    ax, ay, aw, ah = self.anchors[k]
                    cx = float(loc[0, a, i, j]) * aw + ax
                    cy = float(loc[0, A + a, i, j]) * ah + ay
                    pw = math.exp(float(loc[0, 2 * A + a, i, j])) * aw
                    ph = math.exp(float(loc[0, 3 * A + a, i, j])) * ah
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

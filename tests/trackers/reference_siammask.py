"""An independent, step-by-step reference of pysot's SiamMaskTracker (written from trackers.md §2.7 and
the official behaviour), on top of the SiamRPN reference of :mod:`reference_pysot`.

Loops for the anchor search; the padded-canvas crop; the network's full forward every frame (template
features recomputed, the mask head's coarse output computed and dropped, as pysot does); the refine
written out window by window; the mask warped back with the official arithmetic (crop box from
cx - s_x / 2, the (W - 1) / W scale of ``_crop_back``); contour, minimum-area rectangle, corners; the
RPN box's corners when the mask is empty. Used only to check ``nighttrack.trackers.siammask``.
"""

from __future__ import annotations

import math

import cv2
import numpy as np
import torch
import torch.nn.functional as F

from .reference_pysot import RefSiamRPN, _sz, ref_crop


def ref_refine(refine, feats, corr, i, j):
    """pysot's Refine at location (row i, col j), its windows cut from zero-padded maps."""
    f0, f1, f2 = feats
    p0 = F.pad(f0, [16, 16, 16, 16])[:, :, 4 * i : 4 * i + 61, 4 * j : 4 * j + 61]
    p1 = F.pad(f1, [8, 8, 8, 8])[:, :, 2 * i : 2 * i + 31, 2 * j : 2 * j + 31]
    p2 = F.pad(f2, [4, 4, 4, 4])[:, :, i : i + 15, j : j + 15]
    p3 = corr[:, :, i, j].reshape(1, -1, 1, 1)
    out = refine.deconv(p3)
    out = refine.post0(F.interpolate(refine.h2(out) + refine.v2(p2), size=(31, 31), mode="nearest"))
    out = refine.post1(F.interpolate(refine.h1(out) + refine.v1(p1), size=(61, 61), mode="nearest"))
    out = refine.post2(F.interpolate(refine.h0(out) + refine.v0(p0), size=(127, 127), mode="nearest"))
    return out.reshape(127, 127)


def ref_axis_aligned(poly):
    """pysot's get_axis_aligned_bbox of 8 numbers, then (cx - (w - 1) / 2, cy - (h - 1) / 2, w, h)."""
    xs, ys = [poly[k] for k in range(0, 8, 2)], [poly[k] for k in range(1, 8, 2)]
    cx, cy = sum(xs) / 4, sum(ys) / 4
    x1, x2, y1, y2 = min(xs), max(xs), min(ys), max(ys)
    a1 = math.hypot(poly[0] - poly[2], poly[1] - poly[3]) * math.hypot(poly[2] - poly[4], poly[3] - poly[5])
    a2 = (x2 - x1) * (y2 - y1)
    s = math.sqrt(a1 / a2)
    w, h = s * (x2 - x1) + 1, s * (y2 - y1) + 1
    return [cx - (w - 1) / 2, cy - (h - 1) / 2, w, h]


class RefSiamMask(RefSiamRPN):
    """pysot's SiamMaskTracker. ``p`` a MaskParams; ``net`` a SiamMaskModel (full forwards used)."""

    @torch.no_grad()
    def track(self, img):
        p = self.p
        w, h = self.size
        wz = w + p.context_amount * (w + h)
        hz = h + p.context_amount * (w + h)
        s_z = math.sqrt(wz * hz)
        scale_z = p.exemplar_size / s_z
        s_x = round(s_z * (p.instance_size / p.exemplar_size))
        crop_box = [self.center[0] - s_x / 2, self.center[1] - s_x / 2, s_x, s_x]
        x = ref_crop(img, self.center, p.instance_size, s_x, self.avg)
        net = self.net
        zf = net.neck(net.backbone(self.z)[-1])
        feats = net.backbone(x)
        xf = net.neck(feats[-1])
        cls, loc = net.rpn_head(zf, xf)
        _, corr = net.mask_head(zf, xf)
        A, S = len(self.anchors) // (self.S * self.S), self.S
        best_val, best = -1e30, None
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
                        best_val, best = val, (pen, score, (cx, cy, pw, ph), i, j)
        pen, score, box, bi, bj = best
        bx, by, bw, bh = (v / scale_z for v in box)
        lr = pen * score * p.lr
        cx, cy = bx + self.center[0], by + self.center[1]
        nw, nh = w * (1 - lr) + bw * lr, h * (1 - lr) + bh * lr
        H, W = img.shape[:2]
        cx, cy = max(0, min(cx, W)), max(0, min(cy, H))
        nw, nh = max(10, min(nw, W)), max(10, min(nh, H))
        self.center, self.size = [cx, cy], [nw, nh]
        bbox = [cx - nw / 2, cy - nh / 2, nw, nh]

        mask = torch.sigmoid(ref_refine(net.refine_head, feats[:-1], corr, bi, bj)).numpy()
        s = crop_box[2] / p.instance_size
        sub_box = [
            crop_box[0] + (bj - p.base_size / 2) * p.stride * s,
            crop_box[1] + (bi - p.base_size / 2) * p.stride * s,
            s * p.exemplar_size,
            s * p.exemplar_size,
        ]
        s = 127 / sub_box[2]
        back = [-sub_box[0] * s, -sub_box[1] * s, W * s, H * s]
        a, b = (W - 1) / back[2], (H - 1) / back[3]
        mapping = np.array([[a, 0, -a * back[0]], [0, b, -b * back[1]]], np.float64)
        in_img = cv2.warpAffine(
            mask, mapping, (W, H), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT, borderValue=0
        )
        binary = (in_img > p.mask_threshold).astype(np.uint8)
        contours, _ = cv2.findContours(binary, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
        areas = [cv2.contourArea(c) for c in contours]
        if contours and max(areas) > 100:
            polygon = cv2.boxPoints(cv2.minAreaRect(contours[int(np.argmax(areas))].reshape(-1, 2)))
        else:
            x0, y0 = cx - nw / 2, cy - nh / 2
            polygon = np.array([[x0, y0], [x0 + nw, y0], [x0 + nw, y0 + nh], [x0, y0 + nh]])
        return bbox, polygon.reshape(-1).tolist(), score, in_img


@torch.no_grad()
def calibrate(net, z, x, threshold=0.15):
    """Random weights made trackable: BatchNorm statistics from one template / search pair (so activations
    stay O(1) and nothing overflows), and the last refine conv rescaled so the mask logits spread around
    logit(threshold) at the centre cell (the binary mask then has real contours)."""
    for m in net.modules():
        if isinstance(m, torch.nn.BatchNorm2d):
            m.reset_running_stats()
            m.momentum = None
    net.train()
    out = net.track(x, net.template(z))
    net.eval()
    for m in net.modules():
        if isinstance(m, torch.nn.BatchNorm2d):
            m.momentum = 0.1
    s = out["cls"].shape[-1]
    logits = net.refine(out, s // 2, s // 2)
    gain = 1.5 / float(logits.std())
    post = net.refine_head.post2
    post.weight.mul_(gain)
    post.bias.add_(math.log(threshold / (1 - threshold)) - float(logits.mean()) * gain)
    return net

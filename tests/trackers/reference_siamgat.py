"""An independent, straightforward reference of SiamGAT's official tracker (written from its behaviour).

Loops instead of vectorisation: the template mask cell by cell, the graph attention one search location
at a time (softmax over the template locations by hand), the track step with scalar loops over the maps,
the crop from ``reference_pysot.ref_crop`` (a full padded uint8 canvas). The GoogLeNet convolutions and
the CAR head are the network's own modules (plain convolutions); everything SiamGAT adds around them is
recomputed here. Used only to check ``nighttrack.trackers.siamgat`` box for box.
"""

from __future__ import annotations

import math

import cv2
import numpy as np
import torch

from .reference_pysot import ref_crop

SCORE_SIZE, STRIDE, OFFSET, INSTANCE, EXEMPLAR = 25, 8, 45, 287, 127


def ref_mask(roi, size, rounding="truncate"):
    """size x size 0/1 mask of one (x1, y1, x2, y2) template box: cell v = (corner + 1 - 13 + 4) / 8 - 1."""
    cells = []
    for v in roi:
        f = (float(v) + 1 - 13 + 8 / 2) / 8 - 1
        if rounding == "round":
            f = float(np.round(f))  # half to even, as torch.round
        cells.append(int(f))  # towards zero
    x1, y1, x2, y2 = cells
    m = np.zeros((size, size), np.float32)
    for i in range(size):
        for j in range(size):
            if max(0, y1) <= i < min(y2, 12) and max(0, x1) <= j < min(x2, 12):
                m[i, j] = 1
    return m


def ref_attention(att, zf, xf):
    """The graph attention union for batch 1, one search location at a time."""
    q = att.query(xf)[0].reshape(xf.shape[1], -1).double().numpy()  # C x Nx
    s = att.support(zf)[0].reshape(zf.shape[1], -1).double().numpy()  # C x Nz
    gz = att.g(zf)[0].reshape(zf.shape[1], -1).double().numpy()
    msg = np.zeros_like(q)
    for i in range(q.shape[1]):
        e = s.T @ q[:, i]
        w = np.exp(e - e.max())
        w /= w.sum()
        msg[:, i] = gz @ w
    msg_t = torch.from_numpy(msg).float().reshape(1, -1, xf.shape[2], xf.shape[3])
    return att.fi(torch.cat([msg_t, att.g(xf)], 1))


def ref_network(net, z, roi, x, rounding="truncate"):
    """cls / loc / cen of the official model for one template (with its box) and one search crop."""
    bb = net.backbone
    fz = bb.features(z)
    mask = torch.from_numpy(ref_mask(roi, fz.shape[-1], rounding))
    zf = bb.channel_reduce(fz * mask)
    fx = bb.features(x)[:, :, 4:-4, 4:-4]
    xf = bb.channel_reduce(fx)
    cls, loc, cen = net.car_head(ref_attention(net.attention, zf, xf))
    return {"cls": cls, "loc": loc, "cen": cen}


def _sz(a, b):
    pad = (a + b) * 0.5
    return math.sqrt((a + pad) * (b + pad))


def ref_step(state, out, p, img_shape):
    """One official track step from the maps: state (cx, cy, w, h) -> new state."""
    cx0, cy0, w, h = state
    s_z = math.sqrt((w + 0.5 * (w + h)) * (h + 0.5 * (w + h)))
    scale_z = EXEMPLAR / s_z
    S = SCORE_SIZE
    up = (S - 1) * STRIDE + 1
    cls = (torch.softmax(out["cls"], 1)[0, 1].numpy() + np.float32(0.05)).astype(np.float32)
    cen = out["cen"][0, 0].numpy()
    cen = (cen - cen.min()) / (cen.max() - cen.min())
    lrtbs = out["loc"][0].numpy()

    def pen(bw, bh):
        sc = _sz(bw, bh) / _sz(w * scale_z, h * scale_z)
        rc = (w / h) / (bw / bh)
        return math.exp(-(max(rc, 1 / rc) * max(sc, 1 / sc) - 1) * p.penalty_k)

    hann = [0.5 - 0.5 * math.cos(2 * math.pi * k / (S - 1)) for k in range(S)]
    p_score = np.zeros((S, S))
    hp = np.zeros((S, S))
    for i in range(S):
        for j in range(S):
            v = pen(lrtbs[0, i, j] + lrtbs[2, i, j], lrtbs[1, i, j] + lrtbs[3, i, j]) * cls[i, j] * cen[i, j]
            p_score[i, j] = v
            hp[i, j] = v * (1 - p.window_influence) + hann[i] * hann[j] * p.window_influence
    hp_up = cv2.resize(hp, (up, up), interpolation=cv2.INTER_CUBIC)
    p_up = cv2.resize(p_score, (up, up), interpolation=cv2.INTER_CUBIC)
    cls_up = cv2.resize(cls, (up, up), interpolation=cv2.INTER_CUBIC)
    lrtbs_hw = np.ascontiguousarray(lrtbs.transpose(1, 2, 0))
    lt_up = cv2.resize(lrtbs_hw, (up, up), interpolation=cv2.INTER_CUBIC)
    r_hp, c_hp = divmod(int(np.argmax(hp_up)), up)
    ratio = up / (S - 1)
    r = min(max(int(round(r_hp / ratio)), 0), S - 1)
    c = min(max(int(round(c_hp / ratio)), 0), S - 1)
    reg = [min(max(float(v), 12), 55) for v in lrtbs[:, r, c]]
    left, top = int(min(c_hp, reg[0]) / 2), int(min(r_hp, reg[1]) / 2)
    right, bottom = int(min(up - c_hp, reg[2]) / 2), int(min(up - r_hp, reg[3]) / 2)
    best, r_up, c_up = -np.inf, 0, 0
    for i in range(up):  # the masked map (zero outside the box), first maximum in row-major order
        for j in range(up):
            inside = r_hp - top <= i <= r_hp + bottom and c_hp - left <= j <= c_hp + right
            v = p_up[i, j] if inside else 0.0
            if v > best:
                best, r_up, c_up = v, i, j
    ncx = (c_up + OFFSET - (INSTANCE - 1) / 2) / scale_z + cx0
    ncy = (r_up + OFFSET - (INSTANCE - 1) / 2) / scale_z + cy0
    l_, t_, r_, b_ = lt_up[r_up, c_up]
    aw, ah = (l_ + r_) / scale_z, (t_ + b_) / scale_z
    lr = pen(aw, ah) * cls_up[r_up, c_up] * p.lr
    nw, nh = lr * aw + (1 - lr) * w, lr * ah + (1 - lr) * h
    H, W = img_shape
    return (min(max(ncx, 0), W), min(max(ncy, 0), H), min(max(nw, 0), W), min(max(nh, 0), H))


def ref_track_sequence(net, frames, box, p, rounding="truncate"):
    """The official tracker over a sequence; returns the (x, y, w, h) boxes (cx - w / 2 output)."""
    x, y, w, h = box
    cx, cy = x + (w - 1) / 2, y + (h - 1) / 2
    avg = frames[0].reshape(-1, 3).mean(axis=0)
    s_z = round(math.sqrt((w + 0.5 * (w + h)) * (h + 0.5 * (w + h))))
    z = ref_crop(frames[0], (cx, cy), EXEMPLAR, s_z, avg)
    scale, c = EXEMPLAR / s_z, (EXEMPLAR - 1) / 2
    roi = (c - w * scale / 2, c - h * scale / 2, c + w * scale / 2, c + h * scale / 2)
    state, boxes = (cx, cy, w, h), []
    for f in frames[1:]:
        cx, cy, w, h = state
        s_z = math.sqrt((w + 0.5 * (w + h)) * (h + 0.5 * (w + h)))
        xc = ref_crop(f, (cx, cy), INSTANCE, round(s_z * INSTANCE / EXEMPLAR), avg)
        with torch.no_grad():
            out = ref_network(net, z, roi, xc, rounding)
        state = ref_step(state, out, p, f.shape[:2])
        cx, cy, w, h = state
        boxes.append((cx - w / 2, cy - h / 2, w, h))
    return boxes

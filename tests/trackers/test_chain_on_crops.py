"""The chain on the crops: template once at init, search every frame, stage orders, channel order."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from nighttrack.trackers import build_tracker

from nighttrack.chain import build_chain
from nighttrack.errors import InputContractError
from nighttrack.stage import Stage

from .helpers import synthetic_sequence


class Recorder(Stage):
    """Records (name, kind of crop by size, mean of channel 0) of every call; optionally brightens."""

    def __init__(self, name, log, gain=1.0):
        super().__init__()
        self.name, self.log, self.gain = name, log, gain

    def process(self, x):
        self.log.append((self.name, x.shape[-1], float(x[:, 0].mean())))
        return (x * self.gain).clamp(0, 1)


@pytest.fixture()
def seq():
    return synthetic_sequence(4)


def test_template_once_search_every_frame(seq):
    calls = []
    chain = build_chain(Recorder("enh", calls), Recorder("dns", calls))
    t = build_tracker("siamrpnpp", variant="alex-narrow", preprocess=chain)
    frames, boxes = seq
    t.init(frames[0], boxes[0])
    assert [(n, s) for n, s, _ in calls] == [("enh", 127), ("dns", 127)]
    for f in frames[1:]:
        t.track(f)
    assert [(n, s) for n, s, _ in calls[2:]] == [("enh", 287), ("dns", 287)] * 3


@pytest.mark.parametrize(
    "order,template,search",
    [
        ("paper", ["enh", "dns"], ["enh", "dns"]),
        ("cgdenoiser-siamrpn", ["dns", "enh"], ["enh", "dns"]),
        ("cgdenoiser-other", ["dns", "enh"], ["dns", "enh"]),
    ],
)
def test_stage_orders(order, template, search):
    chain = build_chain(Recorder("enh", []), Recorder("dns", []), stage_order=order)
    assert chain.names("template") == template and chain.names("search") == search


def test_unknown_stage_order():
    with pytest.raises(InputContractError, match="stage_order: expected one of paper, cgdenoiser-siamrpn"):
        build_chain(stage_order="official")


def test_channel_order_switch_reaches_the_stage(seq):
    frames, boxes = seq
    blue = np.zeros_like(frames[0])
    blue[..., 0] = 200  # BGR: blue only
    for order, first_channel_mean in (("rgb", 0.0), ("bgr", 200 / 255)):
        calls = []
        t = build_tracker(
            "siamrpnpp",
            variant="alex-narrow",
            preprocess=build_chain(Recorder("e", calls), channel_order=order),
        )
        t.init(blue, boxes[0])
        assert calls[0][2] == pytest.approx(first_channel_mean, abs=1e-3)  # channel 0 seen by the stage


def test_chain_changes_what_the_network_sees(seq):
    frames, boxes = seq
    torch.manual_seed(0)
    plain = build_tracker("siamrpnpp", variant="alex-narrow")
    bright = build_tracker("siamrpnpp", variant="alex-narrow", preprocess=build_chain(Recorder("e", [], 2.0)))
    bright.net.load_state_dict(plain.net.state_dict())
    seen = {}
    for name, t in (("plain", plain), ("bright", bright)):
        t.init(frames[0], boxes[0])
        x = t.crop(frames[1], t.center, 287, 200, "search")
        seen[name] = x
    assert seen["bright"].mean() > 1.5 * seen["plain"].mean() and seen["bright"].max() <= 255

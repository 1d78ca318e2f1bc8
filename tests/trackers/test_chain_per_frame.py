"""The chain's per-frame path: stage calls per frame (spy stages), the template branch once per sequence,
and the one-copy uint8 patch conversion giving exactly the values of the float path."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from nighttrack.trackers import build_tracker

from nighttrack.chain import StageChain, build_chain
from nighttrack.errors import InputContractError
from nighttrack.stage import Stage

from .helpers import synthetic_sequence


class Spy(Stage):
    """Counts its calls by crop side and returns a brightened copy (so the output is a new tensor)."""

    def __init__(self, name: str):
        super().__init__()
        self.name = name
        self.calls: list[int] = []

    def process(self, x: torch.Tensor) -> torch.Tensor:
        self.calls.append(int(x.shape[-1]))
        return (x * 1.1).clamp(0, 1)


def test_stage_calls_per_frame_and_template_once_per_sequence(monkeypatch):
    enh, dns = Spy("enh"), Spy("dns")
    tracker = build_tracker(
        "siamrpnpp", variant="alex-narrow", weights="random", preprocess=build_chain(enh, dns)
    )
    template_calls = []
    original = tracker.net.template
    monkeypatch.setattr(tracker.net, "template", lambda z: template_calls.append(1) or original(z))
    frames, boxes = synthetic_sequence(5)
    for _ in range(2):  # two sequences: init resets, so the template stages run once per sequence
        enh.calls.clear(), dns.calls.clear()
        tracker.init(frames[0], boxes[0])
        assert enh.calls == [127] and dns.calls == [127]
        for i, frame in enumerate(frames[1:], start=1):
            tracker.track(frame)
            # exactly one call of each stage per frame, on the search crop
            assert enh.calls[1:] == [287] * i and dns.calls[1:] == [287] * i
    assert len(template_calls) == 2  # the template branch of the network: once per sequence


@pytest.mark.parametrize("channel_order", ["rgb", "bgr"])
def test_run_patch_equals_the_float_path(channel_order):
    rng = np.random.default_rng(0)
    patch = rng.integers(0, 256, (9, 7, 3), dtype=np.uint8)
    chain = StageChain([Spy("a"), Spy("b")], channel_order=channel_order)
    as_float = torch.from_numpy(np.ascontiguousarray(patch.transpose(2, 0, 1))[None].astype(np.float32))
    expected = chain(as_float)
    out = chain.run_patch(patch)
    assert out.dtype == torch.float32 and out.shape == (1, 3, 9, 7)
    assert torch.equal(out, expected)
    assert torch.equal(as_float, torch.from_numpy(patch.transpose(2, 0, 1)[None].astype(np.float32)))
    cl = chain.run_patch(patch[1:, 1:], memory_format=torch.channels_last)  # a strided view of the patch
    assert cl.is_contiguous(memory_format=torch.channels_last) and torch.equal(cl, expected[:, :, 1:, 1:])


def test_run_patch_without_stages_is_the_plain_conversion_and_checks_its_input():
    patch = np.arange(5 * 4 * 3, dtype=np.uint8).reshape(5, 4, 3)
    out = StageChain().run_patch(patch, "search")
    assert torch.equal(out, torch.from_numpy(patch.transpose(2, 0, 1)[None].astype(np.float32)))
    with pytest.raises(InputContractError, match="uint8"):
        StageChain([Spy("a")]).run_patch(patch.astype(np.float32))


def test_tracker_crop_without_a_chain_matches_the_float_conversion():
    tracker = build_tracker("siamrpnpp", variant="alex-narrow", weights="random")
    frames, boxes = synthetic_sequence(2)
    tracker.init(frames[0], boxes[0])
    from nighttrack.crop import get_subwindow

    patch = get_subwindow(frames[1], tracker.center, 287, 300, tracker._avg)
    x = tracker.crop(frames[1], tracker.center, 287, 300, "search")
    assert torch.equal(x, torch.from_numpy(patch.transpose(2, 0, 1)[None].astype(np.float32)))

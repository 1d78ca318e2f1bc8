"""Generated from the family tables: every registered plug-in of every kind against its contract.

One test per row of ``TRACKERS``, ``ENHANCERS`` and ``DENOISERS`` (a new row is tested without a new
test): the row's data (options dataclass, presets, weights, default, filter, official order) and a
build on tiny inputs (random weights, seconds in all). Enhancers also have their own generated stage
tests in ``tests/enhancers/test_stage_contract.py``.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import torch
from nighttrack.enhancers import ENHANCERS, build_enhancer
from nighttrack.trackers import TRACKERS, build_tracker, list_variants

from nighttrack.chain import STAGE_ORDERS
from nighttrack.config import from_mapping
from nighttrack.denoisers import DENOISERS, build_denoiser
from nighttrack.registry import resolve

KINDS = {"tracker": TRACKERS, "enhancer": ENHANCERS, "denoiser": DENOISERS}
ROWS = [(kind, name) for kind, table in KINDS.items() for name in table.names()]

#: Options that make a row's network small (the contract does not depend on the size).
TINY = {
    "cgd": {"config": "tiny"},
    "cgd-mkcr": {"config": "tiny"},
    "cgd-nrtc": {"config": "tiny"},
    "dncnn": {"depth": 3, "features": 8},
    "restormer": {"dim": 8, "num_blocks": (1, 1, 1, 1), "num_refinement_blocks": 1},
}


@pytest.mark.parametrize(("kind", "name"), ROWS)
def test_row_data_is_consistent(kind, name):
    entry = KINDS[kind].entry(name)
    assert entry.kind == kind and entry.name == name and entry.help
    assert callable(entry.resolve())
    cls = entry.options_class()
    if cls is not None:  # every default is written once, in the dataclass: it builds from nothing
        assert dataclasses.is_dataclass(cls)
        from_mapping(cls, {}, f"{kind} {name}")
    if entry.presets:
        assert entry.preset_path().is_file()
    table = entry.weights_table()
    defaults = entry.default_weights
    for default in defaults.values() if isinstance(defaults, dict) else [defaults]:
        assert default is None or default in table, f"{name}: default {default} is not registered"
    for spec in entry.weights:
        assert spec.name.split("/")[0] in (name, name.split("-")[0]) and spec.file
        assert spec.url or spec.bundled, f"{spec.name}: neither a source nor bundled"
    if entry.filter is not None:
        assert callable(resolve(entry.filter))
    if kind == "tracker":
        assert entry.official_order in STAGE_ORDERS
        assert (entry.network is None) == (entry.tracker is None)


def _stage(kind, name):
    entry = KINDS[kind].entry(name)
    options = dict(TINY.get(name, {}))
    build = build_enhancer if kind == "enhancer" else build_denoiser
    if entry.weights or name in ("dncnn", "restormer"):
        return build(name, weights="random", **options)
    return build(name, **options)


@pytest.mark.parametrize(("kind", "name"), [r for r in ROWS if r[0] != "tracker"])
def test_every_stage_keeps_the_contract_on_a_tiny_crop(kind, name):
    torch.manual_seed(0)
    stage = _stage(kind, name).eval()
    x = torch.rand(1, 3, 20, 17) * 0.4
    with torch.inference_mode():
        y = stage(x)
    assert y.shape == x.shape and y.dtype == x.dtype
    assert torch.isfinite(y).all() and float(y.min()) >= 0 and float(y.max()) <= 1
    assert getattr(stage, "name", name) in (name, KINDS[kind].canonical(name))


#: Variants built for speed, tried in this order before a family's first variant.
SMALL_VARIANTS = ("alex-narrow", "tiny", "r50-l3-narrow")


def _smallest_variant(name):
    variants = list_variants(name)
    small = [v for v in SMALL_VARIANTS if v in variants]
    return (small or variants or [None])[0]


@pytest.mark.parametrize("name", TRACKERS.names())
def test_every_tracker_tracks_a_tiny_sequence(name):
    torch.manual_seed(0)
    entry = TRACKERS.entry(name)
    variant = _smallest_variant(name)
    kwargs = {"variant": variant, "weights": "random", **TINY.get(name, {})} if entry.network else {}
    tracker = build_tracker(name, precision="fp32", **kwargs)
    rng = np.random.default_rng(0)
    frames = [rng.integers(0, 255, (64, 80, 3), dtype=np.uint8) for _ in range(3)]
    tracker.init(frames[0], (30, 20, 16, 12))
    for frame in frames[1:]:
        result = tracker.track(frame)
        assert len(result.box) == 4 and np.all(np.isfinite(result.box)) and np.isfinite(result.score)
    if entry.network is not None:  # what it was built from is known at construction
        assert tracker.variant == variant and tracker.preset

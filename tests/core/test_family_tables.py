"""Generated from the family tables: every registered plug-in of every kind against its contract.

One test per row of ``TRACKERS``, ``ENHANCERS``, ``DENOISERS`` and the benchmark formats ``FORMATS``
(a new row is tested without a new test): the row's data (options dataclass, presets, weights, default,
filter, official order) and a build on tiny inputs (random weights, seconds in all); for a benchmark
format, its reader, detector and sample, and its sample read back through ``load_benchmark``. Enhancers
also have their own generated stage tests in ``tests/enhancers/test_stage_contract.py``.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
import torch
from nighttrack.benchmarks import FORMATS, detect_format, known_kinds, load_benchmark
from nighttrack.enhancers import ENHANCERS, build_enhancer
from nighttrack.trackers import TRACKERS, build_tracker, list_variants

from nighttrack.chain import STAGE_ORDERS
from nighttrack.config import from_mapping
from nighttrack.denoisers import DENOISERS, build_denoiser
from nighttrack.errors import ConfigError, DataFormatError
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
    cls = entry.options_class()  # every row has one; every default is written once there
    assert cls is not None and dataclasses.is_dataclass(cls), f"{kind} {name}: no options dataclass"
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


def _stage(kind, name, **extra):
    entry = KINDS[kind].entry(name)
    options = {**TINY.get(name, {}), **extra}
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


def _misspelt(cls) -> tuple[str, str | None]:
    """A bogus option for ``cls`` and the field it misspells (``None`` for a class without fields)."""
    names = [f.name for f in dataclasses.fields(cls)]
    if not names:
        return "latnt", None
    field = max(names, key=len)
    return field[:-1] + "q", field


@pytest.mark.parametrize(("kind", "name"), ROWS)
def test_every_row_rejects_a_misspelt_option_in_one_line_naming_the_right_one(kind, name):
    entry = KINDS[kind].entry(name)
    bogus, meant = _misspelt(entry.options_class())
    with pytest.raises(ConfigError) as info:
        if kind == "tracker":
            kwargs = {"variant": _smallest_variant(name), "weights": "random"} if entry.network else {}
            build_tracker(name, precision="fp32", **kwargs, **{bogus: 1})
        else:
            _stage(kind, name, **{bogus: 1})
    message = str(info.value)
    assert "\n" not in message and bogus in message
    assert (f"did you mean '{meant}'?" in message) if meant else "takes no options" in message


def _variant_presets():
    """(tracker, variant) of every variant in the tracker family tables."""
    return [(n, v) for n in TRACKERS.names() if TRACKERS.entry(n).network for v in list_variants(n)]


@pytest.mark.parametrize(("name", "variant"), _variant_presets())
def test_every_tracker_variant_builds_with_each_of_its_presets(name, variant):
    from nighttrack.trackers import list_presets
    from nighttrack.trackers.presets import load_variant

    entry = TRACKERS.entry(name)
    base = build_tracker(name, variant=variant, weights="random", precision="fp32")
    for preset in list_presets(name, variant):
        spec = load_variant(
            name, variant, preset
        )  # presets hold test-time params; the network is the variant's
        assert spec.model == load_variant(name, variant).model
        tracker = resolve(entry.tracker)(
            base.net, spec.params, None, "cpu", "fp32", False, variant=variant, preset=preset
        )
        assert tracker.preset == preset and isinstance(tracker.params, entry.options_class())


def _stage_presets():
    """(kind, name, preset options) for every stage row and each of its stored configurations."""
    from nighttrack.denoisers.config import preset_names

    out = []
    for kind in ("enhancer", "denoiser"):
        for name in KINDS[kind].names():
            cls = KINDS[kind].entry(name).options_class()
            fields = {f.name for f in dataclasses.fields(cls)}
            if "config" in fields:  # the CGD rows: one build per stored configuration
                out += [(kind, name, {"config": c}) for c in preset_names()]
            else:
                out.append((kind, name, dict(TINY.get(name, {}))))
    return out


@pytest.mark.parametrize(("kind", "name", "options"), _stage_presets())
def test_every_stage_row_builds_with_each_of_its_configurations(kind, name, options):
    build = build_enhancer if kind == "enhancer" else build_denoiser
    entry = KINDS[kind].entry(name)
    learned = bool(entry.weights) or name in ("dncnn", "restormer")
    stage = build(name, weights="random", **options) if learned else build(name, **options)
    assert getattr(stage, "name", name) in (name, KINDS[kind].canonical(name))


SHARED_WEIGHTS = Path(__file__).resolve().parents[3] / "shared" / "weights"


def _defaults():
    """(kind, name, variant, registered weights) of every row's default weights."""
    out = []
    for kind, table in KINDS.items():
        for entry in table.entries():
            d = entry.default_weights
            for variant, weights in d.items() if isinstance(d, dict) else [(None, d)]:
                if weights is not None:
                    out.append((kind, entry.name, variant, weights))
    return out


@pytest.mark.parametrize(("kind", "name", "variant", "weights"), _defaults())
def test_every_rows_default_weights_load_strictly(kind, name, variant, weights):
    entry = KINDS[kind].entry(name)
    spec = entry.weights_table()[weights]
    if not spec.bundled and not (SHARED_WEIGHTS / spec.file).is_file():
        pytest.skip(f"{spec.file} is not bundled and not in {SHARED_WEIGHTS}")
    if kind == "tracker":
        tracker = build_tracker(name, variant=variant, precision="fp32")  # weights=None: the default
        assert tracker.variant == variant
        return
    if kind == "denoiser" and entry.kwargs.get("variant", "full") != variant:
        return  # an ablation row builds its own variant's default (its own parametrization)
    build = build_enhancer if kind == "enhancer" else build_denoiser
    stage = build(name)
    source = str(getattr(stage, "weights_source", getattr(stage, "weights_path", "")))
    assert source.endswith(spec.file), (source, spec.file)


# Benchmark formats: one row per on-disk format in ``FORMATS`` (benchmarks/family.py), each with a sample.

FORMAT_ROWS = FORMATS.names()


@pytest.mark.parametrize("name", FORMAT_ROWS)
def test_every_benchmark_format_row_is_consistent(name):
    entry = FORMATS.entry(name)
    assert entry.kind == "benchmark format" and entry.name == name and entry.help
    assert callable(entry.resolve()) and callable(resolve(entry.detect)) and callable(resolve(entry.sample))
    assert entry.check is None or callable(resolve(entry.check))
    assert set(entry.benchmarks) <= {*known_kinds(), "SynthDark"}, f"{name}: unknown benchmark kind"
    assert entry.layout_name and entry.expects.format(name="x") == entry.expects.replace("{name}", "x")


@pytest.mark.parametrize("name", FORMAT_ROWS)
def test_every_benchmark_format_reads_its_sample(name, tmp_path):
    entry = FORMATS.entry(name)
    path = resolve(entry.sample)(tmp_path)
    row, where = detect_format(path)
    assert row.name == name, f"the sample of {name} is claimed first by the {row.name} row (order)"
    bench = load_benchmark(path)
    assert bench.layout == entry.layout_name and len(bench) >= 1 and bench.names() == sorted(bench.names())
    for seq in bench:
        assert len(seq.frames) == len(seq.groundtruth) >= 2 and seq.groundtruth.shape[1] == 4
        assert np.isfinite(seq.groundtruth[0]).all() and (seq.groundtruth[0, 2:] > 0).all()
        frame = seq.frame(0)
        assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3  # BGR uint8


def test_a_folder_in_no_format_lists_what_each_row_looks_for(tmp_path):
    (tmp_path / "empty").mkdir()
    with pytest.raises(DataFormatError) as err:
        load_benchmark(tmp_path / "empty")
    message = str(err.value)
    assert "\n" not in message and "unknown benchmark layout" in message
    for entry in FORMATS.entries():
        assert entry.expects.format(name="empty") in message

"""A broken SynthDark cache (interrupted, a file deleted, another generator version) is caught."""

from __future__ import annotations

import copy
import json
import logging
import shutil
from pathlib import Path

import pytest
from nighttrack.synthdark import cache
from nighttrack.synthdark import generate as gen
from nighttrack.synthdark import presets as presets_mod

from nighttrack.errors import DataFormatError


def _tiny_presets() -> dict:
    tiny = copy.deepcopy(presets_mod.raw_presets())
    tiny["mini"].update(sequences=2, frames=3, size=[96, 64])
    return tiny


@pytest.fixture
def tiny_mini(monkeypatch):
    """The ``mini`` preset shrunk to 2 sequences of 3 small frames."""
    tiny = _tiny_presets()
    monkeypatch.setattr(presets_mod, "raw_presets", lambda: tiny)
    return tiny


@pytest.fixture(scope="module")
def _generated(tmp_path_factory):
    with pytest.MonkeyPatch.context() as mp:
        tiny = _tiny_presets()
        mp.setattr(presets_mod, "raw_presets", lambda: tiny)
        return gen.default_benchmark(tmp_path_factory.mktemp("cache"))


@pytest.fixture
def cached(tmp_path, tiny_mini, _generated):
    """A private copy of a default cache generated once for the module."""
    return Path(shutil.copytree(_generated, tmp_path / "synthdark-mini"))


def _first(root):
    return json.loads((root / "synthdark.json").read_text())["sequences"][0]["name"]


def test_complete_cache_has_no_problems(cached):
    assert cache.verify_benchmark_cache(cached, preset="mini", seed=0) == []


@pytest.mark.parametrize(
    "damage, words",
    [
        (lambda r, s: (r / "data_seq" / s / "00002.jpg").unlink(), "1 of 3 frames missing (first 00002.jpg)"),
        (lambda r, s: (r / "day" / "data_seq" / s / "00003.jpg").write_bytes(b""), "1 empty frames"),
        (lambda r, s: (r / "anno" / f"{s}.txt").unlink(), "anno"),
        (lambda r, s: (r / "day" / "anno" / f"{s}.txt").write_text("1,2,3,4\n"), "1 lines for 3 frames"),
        (lambda r, s: (r / "anno" / "att" / f"{s}.txt").unlink(), "missing"),
        (lambda r, s: (r / "synthdark.json").write_text("{trunc"), "synthdark.json: unreadable"),
        (lambda r, s: (r / "data_seq" / "extra9").mkdir(), "extra9: not in the manifest"),
    ],
)
def test_damage_is_detected(cached, damage, words):
    damage(cached, _first(cached))
    problems = cache.verify_benchmark_cache(cached, preset="mini", seed=0)
    assert problems and any(words in p for p in problems), problems


def test_damaged_cache_is_regenerated(cached, caplog):
    name = _first(cached)
    (cached / "data_seq" / name / "00002.jpg").unlink()
    words = f"{cached / 'data_seq' / name}: 1 of 3 frames missing"
    with caplog.at_level(logging.WARNING):
        assert gen.default_benchmark(cached.parent) == cached
    assert "outdated or damaged" in caplog.text and words in caplog.text
    assert cache.verify_benchmark_cache(cached, preset="mini", seed=0) == []


def test_other_generator_version_is_a_problem(cached, monkeypatch):
    manifest = json.loads((cached / "synthdark.json").read_text())
    version = cache.GENERATOR_VERSION
    manifest["version"] = version + 1
    (cached / "synthdark.json").write_text(json.dumps(manifest))
    (problem,) = cache.verify_benchmark_cache(cached)
    assert f"generator version {version + 1}, this is version {version}" in problem
    monkeypatch.setattr(cache, "GENERATOR_VERSION", version + 1)  # as if the generator changed
    assert cache.verify_benchmark_cache(cached) == []


def test_changed_preset_values_are_a_problem(cached, tiny_mini):
    tiny_mini["mini"]["jpeg_quality"] = 55
    assert any("preset 'mini' have changed" in p for p in cache.verify_benchmark_cache(cached, preset="mini"))


def test_interrupted_generation_is_cleaned_and_regenerated(cached):
    # a SIGKILL during generation leaves the temporary folder and no cache (the rename never happened)
    base = cached.parent
    leftover = base / ".synthdark-mini.k1ll3d"
    (leftover / "synthdark-mini" / "data_seq").mkdir(parents=True)
    shutil.rmtree(cached)
    problems = cache.verify_benchmark_cache(cached)
    assert any("not generated" in p for p in problems)
    assert any(str(leftover) in p and "interrupted" in p for p in problems)
    assert gen.default_benchmark(base) == cached
    assert not leftover.exists() and cache.verify_benchmark_cache(cached) == []
    assert (base / ".synthdark-mini.lock").is_file()  # the lock file is not a leftover


def test_leftover_beside_a_complete_cache_is_removed_without_regenerating(cached):
    stamp = (cached / "synthdark.json").stat().st_mtime_ns
    (cached.parent / ".synthdark-mini.old").mkdir()
    assert gen.default_benchmark(cached.parent) == cached
    assert not (cached.parent / ".synthdark-mini.old").exists()
    assert (cached / "synthdark.json").stat().st_mtime_ns == stamp


def test_damaged_folder_given_by_path_is_one_line_with_the_command(tmp_path, tiny_mini):
    bm = pytest.importorskip("nighttrack.benchmarks")
    out = gen.generate_benchmark(tmp_path / "night", "mini", sequences=2, frames=3, size=(96, 64), seed=4)
    assert len(bm.load_benchmark(out)) == 2
    (out / "data_seq" / _first(out) / "00001.jpg").unlink()
    with pytest.raises(DataFormatError, match="damaged SynthDark benchmark") as info:
        bm.load_benchmark(out)
    message = str(info.value)
    assert "\n" not in message and "00001.jpg" in message
    assert f"nighttrack data synth-benchmark --out {out} --preset mini --seed 4 --sequences 2" in message
    assert "--size 96x64" in message and message.endswith("--force")


def test_old_version_given_by_path_is_read_with_a_warning(tmp_path, tiny_mini, caplog):
    bm = pytest.importorskip("nighttrack.benchmarks")
    out = gen.generate_benchmark(tmp_path / "night", "mini", sequences=1, frames=3, size=(96, 64))
    manifest = json.loads((out / "synthdark.json").read_text())
    manifest["version"] = 1
    (out / "synthdark.json").write_text(json.dumps(manifest))
    with caplog.at_level(logging.WARNING):
        assert len(bm.load_benchmark(out)) == 1
    assert (
        "generator version 1" in caplog.text
        and "regenerate it: nighttrack data synth-benchmark" in caplog.text
    )

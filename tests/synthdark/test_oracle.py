"""The oracle frames between night frames and their noise-free copy (``study headroom``'s conditions)."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from nighttrack.benchmarks import load_benchmark
from nighttrack.synthdark import generate as gen
from nighttrack.synthdark import oracle

from nighttrack.errors import DataFormatError, InputContractError, MissingDataError


def test_swap_planes_takes_one_part_from_each():
    rng = np.random.default_rng(0)
    night, clean = (rng.integers(90, 160, (16, 24, 3), dtype=np.uint8) for _ in range(2))  # no clipping
    ycc = lambda im: cv2.cvtColor(im, cv2.COLOR_BGR2YCrCb).astype(int)  # noqa: E731
    for keep, clean_planes in (("luma", [0]), ("chroma", [1, 2])):
        mixed = ycc(oracle.swap_planes(night, clean, keep))
        night_planes = [c for c in range(3) if c not in clean_planes]
        # YCrCb -> BGR -> YCrCb rounds each plane by a few levels at most
        assert np.abs(mixed[..., clean_planes] - ycc(clean)[..., clean_planes]).max() <= 4
        assert np.abs(mixed[..., night_planes] - ycc(night)[..., night_planes]).max() <= 4
    with pytest.raises(ValueError, match="shapes"):
        oracle.swap_planes(night, clean[:8], "luma")


def test_variants_are_benchmarks_between_night_and_clean(tmp_path):
    bench = gen.generate_benchmark(tmp_path / "b", sequences=1, frames=3, seed=0, size=(96, 64))
    with pytest.raises(MissingDataError, match="synth-clean-copy"):
        oracle.write_variant(bench, "luma", tmp_path / "none")
    gen.write_clean_copy(bench)
    seq = next((bench / "data_seq").iterdir()).name
    read = lambda root: cv2.imread(str(root / "data_seq" / seq / "00002.jpg")).astype(np.float64)  # noqa: E731
    night, clean = read(bench), read(bench / "clean")
    err = lambda a, b: np.abs(a - b).mean()  # noqa: E731
    for variant in oracle.VARIANTS:
        out = tmp_path / variant
        assert oracle.write_variant(bench, variant, out) == 3
        frame = read(out)
        assert err(frame, clean) < err(night, clean)  # part of the way to the clean copy
        assert len(load_benchmark(out).sequences) == 1  # an evaluable benchmark folder
    with pytest.raises(InputContractError, match="expected one of luma, chroma, coded"):
        oracle.write_variant(bench, "lumen", tmp_path / "x")
    with pytest.raises(MissingDataError, match="synthdark.json"):
        oracle.write_variant(tmp_path / "none", "luma", tmp_path / "y")


def test_an_unreadable_clean_frame_is_named_and_no_variant_folder_is_left(tmp_path):
    bench = gen.generate_benchmark(tmp_path / "b", sequences=1, frames=2, seed=0, size=(64, 48))
    gen.write_clean_copy(bench)
    seq = next((bench / "data_seq").iterdir()).name
    broken = bench / "clean" / "data_seq" / seq / "00002.jpg"
    broken.write_bytes(b"not a jpeg")
    out = tmp_path / "frames" / "luma"
    with pytest.raises(DataFormatError, match="00002.jpg: missing or not a readable image") as info:
        oracle.write_variant(bench, "luma", out)
    assert str(broken) in str(info.value)
    assert not out.exists() and list((tmp_path / "frames").iterdir()) == []  # complete or absent


def test_a_folder_with_files_is_not_overwritten(tmp_path):
    bench = gen.generate_benchmark(tmp_path / "b", sequences=1, frames=2, seed=0, size=(64, 48))
    gen.write_clean_copy(bench)
    out = tmp_path / "mine"
    out.mkdir()
    (out / "keep.txt").write_text("mine")
    with pytest.raises(InputContractError, match="exists and is not empty"):
        oracle.write_variant(bench, "coded", out)
    assert [p.name for p in out.iterdir()] == ["keep.txt"]
    (out / "keep.txt").unlink()  # an empty folder is replaced
    assert oracle.write_variant(bench, "coded", out) == 2

"""``nighttrack bench --part denoisers``: our official fp32 stage matches the eager reference pipeline
within the parity bound, every row is timed, ``--data`` scores fp32 and bf16, and bad sizes are one line."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from nighttrack.commands.bench_parts import run_part
from nighttrack.commands.bench_parts.denoisers import PARITY_BOUND
from nighttrack.errors import InputContractError


@pytest.mark.slow  # the official network at 256 x 256: about 2.5 s a call on a 2-core CPU
def test_official_fp32_stage_matches_the_reference_and_rows_are_timed(tmp_path, capsys):
    rng = np.random.default_rng(0)
    for split_dir in ("input_crops", "target_crops"):
        (tmp_path / "val" / split_dir).mkdir(parents=True)
    for i in range(2):  # two noisy/clean pairs for --data
        clean = rng.integers(40, 200, (32, 32, 3), dtype=np.uint8)
        noisy = np.clip(clean + rng.normal(0, 12, clean.shape), 0, 255).astype(np.uint8)
        cv2.imwrite(str(tmp_path / "val" / "target_crops" / f"{i}.png"), clean)
        cv2.imwrite(str(tmp_path / "val" / "input_crops" / f"{i}.png"), noisy)
    args = ["--sizes", "37", "--stages", "official:official,small:native", "--precisions", "fp32"]
    result = run_part("denoisers", [*args, "--repeats", "1", "--warmup", "0", "--data", str(tmp_path)])
    text = capsys.readouterr().out
    rows = {row["stage"]: row for row in result["rows"]}
    assert set(rows) == {"reference", "official/official/fp32", "small/native/fp32"}
    fp32 = rows["official/official/fp32"]
    assert fp32["max_abs_diff"] <= PARITY_BOUND and "max|d| vs ref" in text
    assert "max_abs_diff" not in rows["small/native/fp32"], "only the official stage has a reference"
    assert all(row["ms"] > 0 and row["ratio"] > 0 and row["size"] == 37 for row in rows.values())
    assert result["gemm"]["fp32"] > 0 and 50.0 < result["network_gflop"] < 70.0
    quality = {row["precision"]: row for row in result["quality"]}
    assert set(quality) == {"fp32", "bf16"} and all(row["images"] == 2 for row in quality.values())
    assert abs(quality["fp32"]["psnr"] - quality["bf16"]["psnr"]) < 1.0 and quality["fp32"]["psnr"] > 10.0


def test_bad_sizes_are_one_line():
    with pytest.raises(InputContractError, match="--sizes takes integers"):
        run_part("denoisers", ["--sizes", "12,x"])
    with pytest.raises(InputContractError, match="--stages takes configuration:resolution"):
        run_part("denoisers", ["--sizes", "12", "--stages", "official"])

"""``nighttrack bench --part gpu``: without CUDA a one-line error; its CGD and chain tables, run on the
CPU on tiny sizes, time every variant, keep a failing one as its row's error and give the ratios."""

from __future__ import annotations

import pytest
import torch

from nighttrack.cli import main
from nighttrack.commands.bench_parts import gpu, part_parser


def test_gpu_part_defaults_to_cuda_and_takes_the_scripts_options():
    args = part_parser("gpu").parse_args(["--quick", "--no-compile", "--cgd-weights", "w.safetensors"])
    assert args.device == "cuda" and args.repeats == 50 and args.warmup == 10 and args.frames == 60
    assert args.quick and args.no_compile and args.cgd_weights == "w.safetensors"


@pytest.mark.skipif(torch.cuda.is_available(), reason="this machine has CUDA")
def test_gpu_part_without_cuda_is_one_line(capsys):
    assert main(["bench", "--part", "gpu", "--quick"]) == 2
    err = capsys.readouterr().err.strip()
    assert "needs a CUDA device" in err and "not available" in err and len(err.splitlines()) == 1


def test_gpu_part_on_a_cpu_device_is_one_line(capsys):
    assert main(["bench", "--part", "gpu", "--device", "cpu", "--quick"]) == 2
    err = capsys.readouterr().err.strip()
    assert "needs a CUDA device" in err and "--device cpu" in err and len(err.splitlines()) == 1


def test_cgd_table_times_each_variant_and_keeps_a_failure_as_its_row():
    rows = gpu.bench_cgd("cpu", repeats=2, warmup=0, compiled=False, size=32, precisions=("fp32", "fp16"))
    by = {(r["mode"], r["precision"]): r for r in rows}
    assert set(by) == {("eager", "fp32"), ("eager", "fp16")}
    assert by["eager", "fp32"]["ms"] > 0 and by["eager", "fp32"]["vs_reference"] == pytest.approx(1.0)
    assert "fp16 needs a CUDA device" in by["eager", "fp16"]["error"] and "ms" not in by["eager", "fp16"]
    table = gpu.format_rows(rows)
    assert "1.00x ref" in table and "failed: InputContractError" in table


def test_chain_table_gives_the_ratio_to_the_tracker_step():
    chains = {gpu.TRACKER_PART: {}, "chain dce": {"enhancer": "dce"}, "chain broken": {"enhancer": "nosuch"}}
    rows = gpu.bench_chain("cpu", frames=4, warmup=1, precisions=("fp32",), chains=chains)
    by = {r["part"]: r for r in rows}
    assert by[gpu.TRACKER_PART]["ms"] > 0 and "vs_tracker" not in by[gpu.TRACKER_PART]
    assert by["chain dce"]["ms"] > 0 and by["chain dce"]["vs_tracker"] > 0
    assert "nosuch" in by["chain broken"]["error"]
    assert "x tracker" in gpu.format_rows(rows)

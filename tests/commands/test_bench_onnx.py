"""``nighttrack bench --backend onnxruntime``: torch vs ONNX Runtime per stage and for the chain, one run."""

from __future__ import annotations

import json

import pytest

from nighttrack.cli import main
from tests.commands.bench_fixture import make_benchmark

pytest.importorskip("onnx")
pytest.importorskip("onnxruntime")
pytest.importorskip("nighttrack.trackers")


def test_bench_prints_torch_vs_onnxruntime_ratios(tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("NIGHTTRACK_HOME", str(tmp_path / "home"))  # the on-the-fly export goes here
    bench = make_benchmark(tmp_path, sequences=1, frames=4)
    out = tmp_path / "bench.json"
    argv = ["bench", "--tracker", "siamrpnpp", "--variant", "alex-narrow", "--tracker-weights", "random",
            "--enhancer", "gamma", "--denoiser", "cgd", "--denoiser-weights", "random",
            "--denoiser-option", "config=tiny", "--backend", "onnxruntime", "--benchmark", str(bench),
            "--frames", "4", "--repeats", "1", "--warmup", "0", "--json", str(out)]  # fmt: skip
    assert main(argv) == 0, capsys.readouterr().err
    text = capsys.readouterr().out
    assert "torch vs ONNX Runtime" in text and "torch / ORT" in text
    r = json.loads(out.read_text())
    rows = r["backends"]["comparison"]
    assert {"cgd search", "gamma search", "chain search", "tracker network", "tracker step"} <= set(rows)
    assert all(row["ratio"] > 0 for row in rows.values())
    assert r["backends"]["onnxruntime"]["run_name"].endswith("_ort") and r["backend"] == "torch"
    assert list((tmp_path / "home" / "onnx").iterdir())  # exported into the cache on first use


def test_bench_with_an_export_folder_times_the_tracker_alone_too(tmp_path, capsys, monkeypatch):
    """``--onnx-dir`` holds the chain's export; the tracker-alone pass must not be checked against it."""
    monkeypatch.setenv("NIGHTTRACK_HOME", str(tmp_path / "home"))
    bench = make_benchmark(tmp_path, sequences=1, frames=4)
    chain = ["--tracker", "siamrpnpp", "--variant", "alex-narrow", "--tracker-weights", "random",
             "--enhancer", "gamma", "--denoiser", "cgd", "--denoiser-weights", "random",
             "--denoiser-option", "config=tiny"]  # fmt: skip
    folder = tmp_path / "onnx"
    assert main(["export", *chain, "--out", str(folder)]) == 0, capsys.readouterr().err
    out = tmp_path / "bench.json"
    argv = ["bench", *chain, "--backend", "onnxruntime", "--onnx-dir", str(folder), "--benchmark", str(bench),
            "--frames", "4", "--repeats", "1", "--warmup", "0", "--json", str(out)]  # fmt: skip
    assert main(argv) == 0, capsys.readouterr().err
    parts = json.loads(out.read_text())["backends"]["onnxruntime"]["per_frame"]["parts"]
    assert len(parts) == 2 and all(q["frame_cpu_ms"] > 0 for q in parts.values())

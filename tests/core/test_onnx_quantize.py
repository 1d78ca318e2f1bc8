"""int8 export (ONNX Runtime static quantization, QDQ) and the backend interface, on the tiny chain.

A toy benchmark stands in for a SynthDark split: its ``synthdark.json`` names the generator and a seed,
which :func:`nighttrack.synthdark.split_of` reads.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

pytest.importorskip("onnx")
pytest.importorskip("onnxruntime")
pytest.importorskip("nighttrack.trackers")

from nighttrack import onnx_backend as ob  # noqa: E402
from nighttrack.errors import InputContractError  # noqa: E402
from nighttrack.pipeline import RunSpec  # noqa: E402
from tests.commands.bench_fixture import make_benchmark  # noqa: E402
from tests.core.runner_fixtures import TINY_CHAIN as TINY  # noqa: E402

GENERATOR = "nighttrack.synthdark.generate_benchmark"


def synth_split(root, seed: int, sequences: int = 3, frames: int = 8):
    bench = make_benchmark(root, name=f"sd-s{seed}", sequences=sequences, frames=frames)
    (bench / "synthdark.json").write_text(json.dumps({"generator": GENERATOR, "seed": seed}))
    return bench


@pytest.fixture(autouse=True)
def _cache(tmp_path, monkeypatch):
    monkeypatch.setenv("NIGHTTRACK_HOME", str(tmp_path / "home"))


@pytest.fixture(scope="module")
def quantized(tmp_path_factory):
    """The tiny chain exported with int8 copies, calibrated on a toy tuning split (seed 406)."""
    import torch
    from nighttrack.benchmarks import load_benchmark

    from nighttrack.onnx_quantize import Calibration

    torch.set_num_threads(1)  # as in the tests: the digest is over the crops' bits
    root = tmp_path_factory.mktemp("q")
    seqs = load_benchmark(synth_split(root, 406)).sequences
    cal = Calibration(seqs[:2], seqs[2:], crops=3, source={"seed": 406, "split": "tuning"}, stride=3)
    out = root / "export"
    return out, ob.export_chain(RunSpec(**TINY), out, quantize="int8", calibration=cal), cal


def test_quantized_files_are_qdq_with_per_channel_weights(quantized):
    import onnx

    out, manifest, _ = quantized
    for entry in manifest["networks"]:
        files = entry["int8"]["files"]
        assert len(files) == len(entry["files"]) and all(f["val_psnr_db"] > 0 for f in files)
        for f in files:
            model = onnx.load(str(out / f["file"]))
            ops = {n.op_type for n in model.graph.node}
            assert {"QuantizeLinear", "DequantizeLinear"} <= ops, f["file"]
            inits = {i.name: i for i in model.graph.initializer}
            per_channel = [
                n for n in model.graph.node
                if n.op_type == "DequantizeLinear" and n.input[0] in inits
                and inits[n.input[0]].data_type == onnx.TensorProto.INT8 and len(inits[n.input[1]].dims) == 1
                and inits[n.input[1]].dims[0] > 1
            ]  # fmt: skip
            assert per_channel, f"{f['file']}: no per-channel int8 weights"


def test_manifest_records_the_calibration_and_its_digest(quantized):
    from nighttrack.onnx_common import networks_of
    from nighttrack.onnx_quantize import digest, record_crops

    out, manifest, cal = quantized
    record = manifest["quantization"]["calibration"]
    assert record["seed"] == 406 and record["split"] == "tuning"
    assert record["sequences"] == [s.name for s in cal.sequences]
    assert manifest["quantization"]["validation"]["sequences"] == [s.name for s in cal.val_sequences]
    tracker = RunSpec(**TINY).build_tracker()
    nets, _ = networks_of(tracker)
    crops = record_crops(tracker, nets, cal.sequences, cal.crops, cal.stride, cal.track_frames)
    assert record["sha256"] == digest(crops)  # the same crops again: the digest identifies them
    on_disk = json.loads((out / "manifest.json").read_text())["quantization"]["calibration"]
    assert on_disk["sha256"] == digest(crops)


def test_int8_chain_runs_through_the_backend(quantized, tmp_path):
    from nighttrack.benchmarks import load_benchmark

    from nighttrack.loop import run_sequence

    out, _, _ = quantized
    seq = load_benchmark(make_benchmark(tmp_path, sequences=1, frames=4)).sequences[0]
    spec = RunSpec(**{**TINY, "precision": "int8"}, backend="onnxruntime", onnx_dir=str(out))
    assert spec.resolved_precision == "int8" and spec.run_name.endswith("_int8_ort")
    tracker = spec.build_tracker()
    assert isinstance(tracker.net, ob.OrtTrackerNet) and tracker.net.ort_track.precision == "int8"
    stages = ob.chain_stages(tracker)
    assert all(isinstance(s.net, ob.OrtStageNet) and s.net.ort_net.precision == "int8" for s in stages)
    boxes, _ = run_sequence(tracker, seq)
    assert boxes.shape == (4, 4) and np.isfinite(boxes).all()
    record = spec.describe(tracker)
    assert record["precision"] == "int8" and record["precision_record"]["resolved"] == "int8"
    # the fp32 files of the same folder still run with --precision fp32
    fp32 = spec.replace(precision="fp32").build_tracker()
    assert fp32.net.ort_track.precision == "fp32"


def test_calibration_refuses_a_held_out_split(tmp_path, capsys):
    from nighttrack.cli import main

    held = synth_split(tmp_path, 2027)
    argv = ["export", "--tracker", "siamrpnpp", "--variant", "alex-narrow", "--tracker-weights", "random",
            "--out", str(tmp_path / "e"), "--quantize", "int8", "--calibration", str(held)]  # fmt: skip
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "seed 2027 is the held-out split" in err
    assert not (tmp_path / "e" / "manifest.json").exists()
    plain = make_benchmark(tmp_path, name="plain")  # not a generated SynthDark split: refused too
    assert main([*argv[:-1], str(plain)]) == 2
    assert "not a generated SynthDark folder" in capsys.readouterr().err


def test_backend_interface():
    from nighttrack.backends import BACKENDS, get_backend

    assert set(BACKENDS) == {"torch", "onnxruntime"}
    for name in BACKENDS:
        backend = get_backend(name)
        assert backend.name == name and "fp32" in backend.precisions
        backend.check()
    assert "int8" in get_backend("onnxruntime").precisions and "int8" not in get_backend("torch").precisions
    with pytest.raises(InputContractError, match="backend: expected one of torch, onnxruntime"):
        get_backend("tensorrt")
    with pytest.raises(InputContractError, match="precision: expected one of"):
        RunSpec(**{**TINY, "precision": "int8"})  # int8 is the onnxruntime backend's
    with pytest.raises(InputContractError, match="needs --onnx-dir"):
        RunSpec(**{**TINY, "precision": "int8"}, backend="onnxruntime").build_tracker()
    spec = RunSpec(**TINY, backend="onnxruntime")
    assert get_backend("onnxruntime").resolved_precision(spec) == spec.resolved_precision == "fp32"


def test_ort_networks_keep_the_reference_weights(tmp_path):
    spec = RunSpec(**TINY)
    torch_tracker = spec.build_tracker()
    tracker = spec.replace(backend="onnxruntime").build_tracker()
    assert isinstance(tracker.net, ob.OrtModule) and "template" not in vars(tracker.net.reference)
    want = torch_tracker.net.state_dict()
    got = tracker.net.state_dict()
    assert list(got) == list(want) and all((got[k] == want[k]).all() for k in want)
    assert tracker.net.reference is not tracker.net and tracker.net.training is False


def test_export_and_bench_commands_with_int8(tmp_path, capsys):
    """``export --quantize int8`` then ``bench --onnx-dir``: the torch / ORT fp32 / ORT int8 table."""
    from nighttrack.cli import main

    split = synth_split(tmp_path, 406, sequences=2, frames=6)
    chain = ["--tracker", "siamrpnpp", "--variant", "alex-narrow", "--tracker-weights", "random",
             "--enhancer", "dce", "--enhancer-weights", "random"]  # fmt: skip
    folder = tmp_path / "onnx"
    argv0 = ["export", *chain, "--quantize", "int8", "--calibration", str(split),
             "--calibration-crops", "2", "--calibration-val", "1"]  # fmt: skip
    assert main([*argv0, "--out", str(folder)]) == 0, capsys.readouterr().err
    text = capsys.readouterr().out
    assert "enhancer-dce_132x132.int8.onnx" in text and "(seed 406, tuning split)" in text
    out = tmp_path / "bench.json"
    bench = make_benchmark(tmp_path, sequences=1, frames=4)
    argv = ["bench", *chain, "--backend", "onnxruntime", "--onnx-dir", str(folder), "--benchmark", str(bench),
            "--frames", "4", "--repeats", "2", "--warmup", "0", "--json", str(out)]  # fmt: skip
    assert main(argv) == 0, capsys.readouterr().err
    assert "PSNR int8 vs fp32" in capsys.readouterr().out
    only = tmp_path / "only-dce"  # --int8-networks: the tracker's branches keep their fp32 files
    assert main([*argv0, "--out", str(only), "--int8-networks", "enhancer"]) == 0, capsys.readouterr().err
    manifest = json.loads((only / "manifest.json").read_text())
    assert [e["role"] for e in manifest["networks"] if e.get("int8")] == ["enhancer"]
    assert main([*argv0, "--out", str(tmp_path / "x"), "--int8-networks", "tracker"]) == 2
    assert "--int8-networks: expected some of" in capsys.readouterr().err
    q = json.loads(out.read_text())["backends"]["int8"]
    assert {"enhancer-dce 132x132", "template-siamrpnpp 127x127"} <= set(q["networks"])
    for row in q["networks"].values():
        assert row["ort_int8_ms"] > 0 and row["torch_fp32_ms"] > 0 and row["psnr_ort_fp32_vs_torch_db"] > 60
    assert q["chain_step"]["ort_int8_ms"] > 0 and q["calibration"]["seed"] == 406

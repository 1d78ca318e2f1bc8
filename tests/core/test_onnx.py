"""ONNX export (each network kind, max abs difference <= 1e-4) and ONNX Runtime as a backend.

Tiny configurations: SiamRPN++ alex-narrow with random weights, DCE++ with random weights, CGD ``tiny``;
every test skips when onnx / onnxruntime are not installed (``pip install 'nighttrack[onnx]'``).
"""

from __future__ import annotations

import builtins
import json

import numpy as np
import pytest

pytest.importorskip("onnx")
pytest.importorskip("onnxruntime")
pytest.importorskip("nighttrack.trackers")

from nighttrack import onnx_backend as ob  # noqa: E402
from nighttrack.errors import MissingPackageError  # noqa: E402
from nighttrack.pipeline import RunSpec  # noqa: E402
from tests.core.runner_fixtures import TINY_CHAIN as TINY  # noqa: E402


@pytest.fixture(autouse=True)
def _cache(tmp_path, monkeypatch):
    monkeypatch.setenv("NIGHTTRACK_HOME", str(tmp_path / "home"))


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    """One export of the tiny chain (enhancer, denoiser, template and track branches), shared."""
    out = tmp_path_factory.mktemp("export")
    return out, ob.export_chain(RunSpec(**TINY), out)


def test_export_writes_every_network_within_tolerance(exported):
    out, manifest = exported
    roles = [e["role"] for e in manifest["networks"]]
    assert roles == ["enhancer", "denoiser", "template", "track"]
    assert manifest["crop_sizes"]["template"] == 127 and manifest["skipped"] == []
    for entry in manifest["networks"]:
        assert len(entry["weights_sha256"]) == 64
        for f in entry["files"]:
            assert (out / f["file"]).is_file() and len(f["sha256"]) == 64
            assert f["max_abs_diff"]["real"] <= ob.TOLERANCE and f["max_abs_diff"]["random"] <= ob.TOLERANCE
            assert all(i["dtype"] == "float32" and len(i["shape"]) == 4 for i in f["inputs"] + f["outputs"])
    track = manifest["networks"][3]["files"][0]
    assert [i["name"] for i in track["inputs"]] == ["search", "kernel0", "kernel1"]
    assert [o["name"] for o in track["outputs"]] == ["cls", "loc"]
    assert json.loads((out / "manifest.json").read_text())["networks"][0]["name"] == "dce"


def test_ort_chain_gives_the_torch_boxes(exported, tmp_path):
    from nighttrack.benchmarks import load_benchmark

    from nighttrack.loop import run_sequence
    from tests.commands.bench_fixture import make_benchmark

    out, _ = exported
    seq = load_benchmark(make_benchmark(tmp_path, sequences=1, frames=4)).sequences[0]
    spec = RunSpec(**TINY)
    torch_boxes, _ = run_sequence(spec.build_tracker(), seq)
    ort_spec = spec.replace(backend="onnxruntime", onnx_dir=str(out))
    tracker = ort_spec.build_tracker()
    ort_boxes, _ = run_sequence(tracker, seq)
    assert np.abs(torch_boxes - ort_boxes).max() <= 0.01
    assert ort_spec.run_name.endswith("_ort") and ort_spec.resolved_precision == "fp32"
    # the manifest of an ORT run names the same weights as the torch run's
    assert ort_spec.describe(tracker)["state_sha256"] == spec.describe()["state_sha256"]
    assert "backend" not in spec.describe()  # torch manifests unchanged: old results folders still match


def test_an_ort_tracker_from_the_cache_hashes_each_network_once(exported, monkeypatch):
    from nighttrack import manifest, onnx_export, ort_runtime

    calls = []

    def counting(module):
        calls.append(type(module).__name__)
        return manifest.state_digest(module)

    monkeypatch.setattr(ort_runtime, "state_digest", counting)
    monkeypatch.setattr(onnx_export, "state_digest", counting)
    _, exported_manifest = exported
    spec = RunSpec(**TINY).replace(backend="onnxruntime")  # through the cache: exported on first use
    spec.build_tracker()
    calls.clear()
    spec.build_tracker()  # from the cache: one hash per network for the key and the files' check
    assert len(calls) == len(exported_manifest["networks"])


def test_sampled_latent_is_an_input_and_matches_torch(tmp_path):
    pytest.importorskip("nighttrack.denoisers")
    from nighttrack.denoisers import build_denoiser

    stage = build_denoiser("cgd", weights="random", config="tiny", latent="sample", seed=3).eval()
    tracker = RunSpec(tracker="siamrpnpp", variant="alex-narrow", tracker_weights="random",
                        precision="fp32").build_tracker()  # fmt: skip
    net = ob.Network("denoiser", "cgd", stage.net, "forward", sampled=True)
    import torch

    x = torch.rand(1, 3, 64, 64)
    net.calls.append((x,))
    entry = ob.export_network(net, tmp_path, ob.DEFAULT_OPSET, dynamic=False)
    assert [i["name"] for i in entry["files"][0]["inputs"]][:2] == ["image", "z_x"]
    ort_net = ob.OrtNetwork(entry, tmp_path)
    state = stage.net.generator.get_state()
    with torch.inference_mode():
        want = stage(x)
    stage.net.generator.set_state(state)
    ob.attach_stage(stage, ort_net, sampled=True)
    assert isinstance(stage.net, ob.OrtStageNet)
    with torch.inference_mode():
        got = stage(x)
    assert (got - want).abs().max() <= ob.TOLERANCE
    del tracker


def test_dynamic_export_runs_other_sizes(tmp_path):
    from nighttrack.enhancers import build_enhancer

    stage = build_enhancer("dce", weights="random").eval()
    net = ob.Network("enhancer", "dce", stage.net, "forward")
    import torch

    net.calls += [(torch.rand(1, 3, 132, 132),), (torch.rand(1, 3, 264, 264),)]
    entry = ob.export_network(net, tmp_path, ob.DEFAULT_OPSET, dynamic=True)
    assert entry["dynamic"] and len(entry["files"]) == 1
    assert entry["files"][0]["inputs"][0]["shape"][2:] == ["height", "width"]


def test_stages_that_cannot_be_exported_say_why_in_one_line():
    pytest.importorskip("nighttrack.denoisers")
    from nighttrack.enhancers import build_enhancer

    from nighttrack.denoisers import build_denoiser

    gamma = build_enhancer("gamma")
    reason = ob.stage_reason(gamma)
    assert reason.startswith("enhancer gamma: no network") and "\n" not in reason
    ens = build_denoiser("cgd", weights="random", config="tiny", latent="ensemble:2")
    reason = ob.stage_reason(ens)
    assert "latent=ensemble:2" in reason and "\n" not in reason
    assert ob.stage_reason(build_denoiser("cgd", weights="random", config="tiny")) is None


def test_missing_packages_give_one_line(monkeypatch):
    real = builtins.__import__

    def no_onnx(name, *args, **kwargs):
        if name.split(".")[0] in ("onnx", "onnxruntime"):
            raise ModuleNotFoundError(f"No module named {name!r}", name=name)
        return real(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_onnx)
    with pytest.raises(MissingPackageError) as info:
        RunSpec(tracker="siamrpnpp", backend="onnxruntime")
    text = str(info.value)
    assert "\n" not in text and "pip install 'nighttrack[onnx]'" in text


def test_cli_missing_packages_exit_2(monkeypatch, capsys):
    from nighttrack.cli import main

    def missing(what="--backend onnxruntime"):
        raise MissingPackageError(f"{what} needs the packages onnx and onnxruntime: {ob.INSTALL_HINT}")

    monkeypatch.setattr(ob, "require_onnx", missing)
    assert main(["track", "x.mp4", "--init", "1,1,5,5", "--backend", "onnxruntime"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "nighttrack[onnx]" in err


def test_export_command_reports_skipped_stage(tmp_path, capsys):
    from nighttrack.cli import main

    out = tmp_path / "exp"
    argv = ["export", "--tracker", "siamrpnpp", "--variant", "alex-narrow", "--tracker-weights", "random",
            "--enhancer", "gamma", "--out", str(out)]  # fmt: skip
    assert main(argv) == 0, capsys.readouterr().err
    text = capsys.readouterr().out
    assert "not exported: enhancer gamma: no network" in text and "template-siamrpnpp_127x127.onnx" in text
    manifest = json.loads((out / "manifest.json").read_text())
    assert [e["role"] for e in manifest["networks"]] == ["template", "track"]


def test_cached_export_folder_gets_normal_permissions(monkeypatch):
    """The cache folder is a renamed temporary folder: it gets mkdir's 0777 & ~umask, not mkdtemp's 0700."""
    import os
    from types import SimpleNamespace

    from nighttrack import onnx_export as oe

    def fake_export(spec, out, **kwargs):  # the real export is tested above; only the folder matters here
        (out / oe.MANIFEST).write_text("{}")

    monkeypatch.setattr(oe, "cache_key", lambda *args: "0" * 64)
    monkeypatch.setattr(oe, "export_chain", fake_export)
    old = os.umask(0o022)
    try:
        folder = oe.cached_export(SimpleNamespace(run_name="tiny"), tracker=None)
    finally:
        os.umask(old)
    assert (folder / oe.MANIFEST).is_file() and folder.stat().st_mode & 0o777 == 0o755
    assert [p.name for p in folder.parent.iterdir()] == [folder.name]  # no temporary folder left

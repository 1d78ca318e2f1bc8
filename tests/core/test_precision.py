"""``nighttrack.precision``: ``auto`` chosen by what the CPU can do, tested on fake CPUs (none assumed)."""

from __future__ import annotations

import json
import logging

import numpy as np
import pytest
import torch
from torch import nn

from nighttrack import precision as P
from nighttrack.chain import StageChain
from nighttrack.errors import InputContractError
from nighttrack.manifest import write_manifest
from nighttrack.pipeline import RunSpec

AMX_CPUINFO = """processor\t: 0
vendor_id\t: GenuineIntel
model name\t: Intel(R) Xeon(R) Platinum 8480+
physical id\t: 0
core id\t\t: 0
flags\t\t: fpu sse avx avx2 avx512f avx512_bf16 avx512_fp16 amx_bf16 amx_tile amx_int8

processor\t: 1
vendor_id\t: GenuineIntel
model name\t: Intel(R) Xeon(R) Platinum 8480+
physical id\t: 0
core id\t\t: 1
flags\t\t: fpu sse avx avx2 avx512f avx512_bf16 avx512_fp16 amx_bf16 amx_tile amx_int8
"""


@pytest.fixture(autouse=True)
def _fresh_log():
    P.reset_logged()
    yield
    P.reset_logged()


def use_cpu(monkeypatch, label: str) -> P.CPUInfo:
    """Make every precision decision of this test see a fake CPU of that label."""
    info = P.fake_cpu(label)
    monkeypatch.setattr(P, "cpu_info", lambda: info)
    return info


def test_parse_cpuinfo_reads_model_vendor_flags_and_cores():
    parsed = P.parse_cpuinfo(AMX_CPUINFO)
    assert parsed["model"] == "Intel(R) Xeon(R) Platinum 8480+" and parsed["vendor"] == "GenuineIntel"
    assert parsed["flags"] == {"avx2", "avx512f", "avx512_bf16", "avx512_fp16", "amx_bf16", "amx_tile"}
    assert parsed["cores"] == 2
    info = P.CPUInfo(parsed["model"], parsed["vendor"], "AVX512", parsed["flags"], 2, 2, "x86_64")
    assert info.label == "AMX" and info.native_bf16 and P.has_native_bf16(info)


def test_benchmark_header_names_the_cpu_kind():
    amd, amx = P.fake_cpu("AVX2"), P.fake_cpu("AMX")
    assert "(AVX2, native bf16: no)" in amd.header(1) and amd.header(1).endswith("1 torch thread")
    assert "(AMX, native bf16: yes)" in amx.header(4) and amx.header(4).endswith("4 torch threads")
    n = torch.get_num_threads()
    assert amd.header().endswith(f"{n} torch thread" + ("s" if n != 1 else ""))
    assert amd.header(1).startswith(f"CPU: {amd.model} ") and torch.__version__ in amd.header(1)


def test_real_cpu_info_is_detected_not_assumed():
    info = P.cpu_info()
    assert info.capability == torch.backends.cpu.get_cpu_capability()
    assert info.threads >= 1 and info.model
    assert info.flags <= set(P.CPU_FLAGS)
    assert P.resolve_precision("auto", "cpu", info) == ("bf16" if info.native_bf16 else "fp32")


@pytest.mark.parametrize(
    ("label", "expected"), [("AVX2", "fp32"), ("AVX-512", "fp32"), ("AVX-512 BF16", "bf16"), ("AMX", "bf16")]
)
def test_auto_on_cpu_is_bf16_only_with_native_bf16(monkeypatch, label, expected):
    use_cpu(monkeypatch, label)
    assert P.resolve_precision("auto", "cpu") == expected
    assert P.has_native_bf16() is (expected == "bf16")
    # an explicit request is kept, whatever the CPU
    assert [P.resolve_precision(p, "cpu") for p in ("fp32", "bf16", "fp16")] == ["fp32", "bf16", "fp16"]


@pytest.mark.parametrize(("bf16", "expected"), [(True, "bf16"), (False, "fp16")])
def test_auto_on_cuda_mocked(monkeypatch, bf16, expected):
    use_cpu(monkeypatch, "AVX2")
    monkeypatch.setattr(torch.cuda, "is_available", lambda: True)
    monkeypatch.setattr(torch.cuda, "is_bf16_supported", lambda including_emulation=True: bf16)
    assert P.resolve_precision("auto", "cuda") == expected
    assert P.resolve_precision("auto", "cuda:1") == expected
    assert P.precisions_for("cuda") == (
        {"fp32": True, "fp16": True, "bf16": True} if bf16 else {"fp32": True, "fp16": True}
    )


def test_explicit_bf16_on_avx2_warns_once_per_process(monkeypatch, caplog):
    use_cpu(monkeypatch, "AVX2")
    caplog.set_level(logging.INFO, logger="nighttrack.precision")
    for _ in range(50):
        assert P.resolve_precision("bf16", "cpu") == "bf16"
    chain = StageChain([nn.Identity()], precision="bf16")
    for _ in range(5):
        chain(torch.rand(1, 3, 8, 8) * 255)
    warnings = [r for r in caplog.records if r.levelno == logging.WARNING]
    assert len(warnings) == 1
    text = warnings[0].getMessage()
    assert "emulated" in text and "20x slower" in text and "AVX2" in text
    assert P.EMULATED_BF16_SLOWDOWN == 20.0


def test_no_warning_for_bf16_on_amx_and_auto_logged_once(monkeypatch, caplog):
    use_cpu(monkeypatch, "AMX")
    caplog.set_level(logging.INFO, logger="nighttrack.precision")
    for _ in range(10):
        P.resolve_precision("bf16", "cpu")
        P.resolve_precision("auto", "cpu")
    assert not [r for r in caplog.records if r.levelno >= logging.WARNING]
    infos = [r.getMessage() for r in caplog.records if r.levelno == logging.INFO]
    assert len(infos) == 1 and "auto -> bf16" in infos[0] and "AMX" in infos[0]


def test_bad_names_are_input_contract_errors():
    with pytest.raises(
        InputContractError, match="precision: expected one of auto, fp32, bf16, fp16, got 'int8'"
    ):
        P.resolve_precision("int8")
    with pytest.raises(InputContractError, match="cgd precision"):
        P.check_precision("fp64", "cgd precision")
    with pytest.raises(InputContractError, match="fake_cpu label"):
        P.fake_cpu("SSE2")
    with pytest.raises(InputContractError, match="fp16 needs a CUDA device"):
        P.autocast("cpu", "fp16")
    assert P.torch_dtype("bf16") is torch.bfloat16 and P.DTYPES["fp16"] is torch.float16


def test_precision_record_for_the_manifest(monkeypatch):
    use_cpu(monkeypatch, "AVX2")
    rec = P.precision_record("auto", "cpu")
    assert rec["requested"] == "auto" and rec["resolved"] == "fp32" and not rec["emulated"]
    assert rec["cpu_capability"] == "AVX2" and rec["torch_cpu_capability"] == "AVX2"
    assert rec["native_bf16"] is False
    assert P.precision_record("bf16", "cpu")["emulated"] is True
    use_cpu(monkeypatch, "AMX")
    rec = P.precision_record("auto", "cpu")
    assert rec["resolved"] == "bf16" and rec["cpu_capability"] == "AMX" and not rec["emulated"]
    json.dumps(rec)


class DtypeProbe(nn.Module):
    """A stage that records the dtype its convolution computes in (bf16 under a bf16 autocast)."""

    name = "probe"

    def __init__(self):
        super().__init__()
        self.conv = nn.Conv2d(3, 3, 1)
        self.seen: list[torch.dtype] = []

    def forward(self, x):
        y = self.conv(x)
        self.seen.append(y.dtype)
        return x


def test_chain_auto_runs_bf16_on_amx_and_fp32_on_avx2(monkeypatch):
    crop = torch.rand(1, 3, 16, 16) * 255
    use_cpu(monkeypatch, "AVX2")
    probe = DtypeProbe()
    StageChain([probe])(crop)  # auto is the default
    assert probe.seen == [torch.float32]
    use_cpu(monkeypatch, "AMX")
    probe = DtypeProbe()
    out = StageChain([probe])(crop)
    assert probe.seen == [torch.bfloat16] and out.dtype == torch.float32


def test_spec_run_name_and_manifest_record_follow_the_resolved_precision(monkeypatch, tmp_path):
    use_cpu(monkeypatch, "AVX2")
    spec = RunSpec(tracker="identity")
    assert spec.precision == "auto" and spec.resolved_precision == "fp32" and spec.run_name == "identity"
    record = spec.describe()
    assert record["precision"] == "fp32"  # the numbers come from fp32: the same chain as a fp32 run
    assert record["precision_record"]["requested"] == "auto"
    assert record["precision_record"]["cpu_capability"] == "AVX2"
    run = tmp_path / "run"
    write_manifest(run, record)
    manifest = json.loads((run / "manifest.json").read_text())
    assert manifest["chain"]["precision_record"]["resolved"] == "fp32"
    # the same chain on another machine is the same chain (the CPU is not part of it) ...
    write_manifest(
        run, {**record, "precision_record": {**record["precision_record"], "cpu_capability": "AMX"}}
    )
    use_cpu(monkeypatch, "AMX")
    amx = RunSpec(tracker="identity")
    assert amx.resolved_precision == "bf16" and amx.run_name == "identity_bf16"
    # ... but one that runs in another precision is not
    with pytest.raises(InputContractError, match="precision"):
        write_manifest(run, amx.describe())


def test_tracker_auto_runs_bf16_on_amx(monkeypatch):
    pytest.importorskip("nighttrack.trackers")
    from nighttrack.trackers import build_tracker

    frame = np.random.default_rng(0).integers(0, 255, (160, 160, 3), dtype=np.uint8)
    box = (60.0, 60.0, 30.0, 30.0)
    seen: list[torch.dtype] = []

    def hook(module, args, out):
        seen.append(out.dtype)

    use_cpu(monkeypatch, "AVX2")
    fp32 = build_tracker("siamrpnpp", variant="alex-narrow", weights="random")
    assert fp32.precision == "auto" and fp32.resolved_precision == "fp32"
    use_cpu(monkeypatch, "AMX")
    tracker = build_tracker("siamrpnpp", variant="alex-narrow", weights="random")
    assert tracker.resolved_precision == "bf16"
    conv = next(m for m in tracker.net.modules() if isinstance(m, nn.Conv2d))
    conv.register_forward_hook(hook)
    tracker.init(frame, box)
    result = tracker.track(frame)
    assert seen and set(seen) == {torch.bfloat16}
    assert np.isfinite(result.box).all()
    with pytest.raises(InputContractError, match="fp16 needs a CUDA device"):
        build_tracker("siamrpnpp", variant="alex-narrow", weights="random", precision="fp16")


def test_denoiser_stage_inherits_its_callers_precision_and_resolves_only_an_explicit_auto(monkeypatch):
    pytest.importorskip("nighttrack.denoisers")
    from nighttrack.denoisers import build_denoiser

    seen: list[torch.dtype] = []
    use_cpu(monkeypatch, "AMX")
    torch.manual_seed(0)
    stage = build_denoiser("cgd", weights="random", config="tiny")
    assert stage.precision is None  # no autocast of its own: the caller's (the chain's) precision
    conv = next(m for m in stage.net.modules() if isinstance(m, nn.Conv2d))
    conv.register_forward_hook(lambda m, a, out: seen.append(out.dtype))
    x = torch.rand(1, 3, 32, 32)
    with torch.no_grad():
        stage(x)
    assert set(seen) == {torch.float32}  # on AMX too: nothing asked for bf16
    seen.clear()
    with torch.no_grad():
        StageChain([stage], precision="bf16")(x * 255)
    assert set(seen) == {torch.bfloat16}
    seen.clear()
    stage.precision = "auto"  # a stage run on its own may open its own autocast
    with torch.no_grad():
        out = stage(x)
    assert set(seen) == {torch.bfloat16} and out.dtype == torch.float32
    seen.clear()
    use_cpu(monkeypatch, "AVX2")
    with torch.no_grad():
        stage(x)
    assert set(seen) == {torch.float32}


def test_fp32_switches_an_outer_autocast_off():
    probe = DtypeProbe()
    with torch.autocast("cpu", dtype=torch.bfloat16):
        StageChain([probe], precision="fp32")(torch.rand(1, 3, 8, 8) * 255)
        StageChain([probe], precision="bf16")(torch.rand(1, 3, 8, 8) * 255)
    assert probe.seen == [torch.float32, torch.bfloat16]


def _probe_first_conv(module: nn.Module, seen: list[torch.dtype]) -> None:
    conv = next(m for m in module.modules() if isinstance(m, nn.Conv2d))
    conv.register_forward_hook(lambda m, a, out: seen.append(out.dtype))


@pytest.mark.parametrize(
    ("requested", "dtype", "suffix"),
    [("fp32", torch.float32, ""), ("bf16", torch.bfloat16, "_bf16"), ("auto", torch.bfloat16, "_bf16")],
)
def test_a_runs_precision_is_what_every_network_computes_in(monkeypatch, requested, dtype, suffix):
    """On a (faked) AMX CPU, the tracker, the enhancer and CGD each compute in the run's precision,
    and the run name and the manifest record say the same."""
    pytest.importorskip("nighttrack.trackers")
    use_cpu(monkeypatch, "AMX")
    from tests.core.runner_fixtures import TINY_CHAIN

    spec = RunSpec(**{**TINY_CHAIN, "precision": requested})
    tracker = spec.build_tracker()
    chain = tracker.preprocess
    enhancer, denoiser = chain.search_stages
    seen = {"tracker": [], "enhancer": [], "cgd": []}
    _probe_first_conv(tracker.net, seen["tracker"])
    _probe_first_conv(enhancer.net, seen["enhancer"])
    _probe_first_conv(denoiser.net, seen["cgd"])
    frame = np.random.default_rng(0).integers(0, 255, (160, 160, 3), dtype=np.uint8)
    tracker.init(frame, (60.0, 60.0, 30.0, 30.0))
    tracker.track(frame)
    for name, dtypes in seen.items():
        assert dtypes and set(dtypes) == {dtype}, name
    name = spec.run_name  # config=tiny is not the default: the options' digest, then the precision
    assert name.startswith("siamrpnpp-alex-narrow+dce+cgd_opts-") and name.endswith(suffix)
    assert name.endswith("_bf16") == (suffix == "_bf16")
    record = spec.describe(tracker)
    assert record["precision"] == spec.resolved_precision == ("fp32" if requested == "fp32" else "bf16")
    assert record["precision_record"]["requested"] == requested
    assert tracker.resolved_precision == chain.precision == denoiser.precision == spec.resolved_precision


def test_a_stage_precision_option_cannot_contradict_the_run(monkeypatch):
    from nighttrack.errors import ConfigError

    use_cpu(monkeypatch, "AMX")
    spec = RunSpec(
        tracker="identity", denoiser="cgd", denoiser_weights="random",
        denoiser_options={"config": "tiny", "precision": "bf16"}, precision="fp32",
    )  # fmt: skip
    with pytest.raises(ConfigError, match="denoiser option precision=bf16: the run's precision"):
        spec.build_stages()
    same = spec.replace(precision="auto")  # auto is bf16 here: no contradiction
    assert same.build_stages()[1].precision == "bf16"

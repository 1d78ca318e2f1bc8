"""The CUDA path of the chain (run where a CUDA device is present; skipped elsewhere).

Nothing in the chain, the stages or the tracker may assume the CPU: the same chain on ``cuda`` gives the
CPU's boxes (fp32, to float rounding), seeded CGD latents are the same samples on both devices, and the
GPU benchmark (``nighttrack bench --part gpu``) runs.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

pytestmark = [
    pytest.mark.gpu,
    pytest.mark.skipif(not torch.cuda.is_available(), reason="needs a CUDA device"),
]

ROOT = Path(__file__).resolve().parents[2]


def _spec(device: str):
    from nighttrack.pipeline import RunSpec

    return RunSpec(
        tracker="siamrpnpp",
        variant="alex-narrow",
        tracker_weights="random",
        enhancer="dce",
        denoiser="cgd",
        denoiser_weights="random",
        denoiser_options={"config": "tiny"},
        device=device,
        precision="fp32",
    )


def _frames(n: int = 4) -> tuple[list[np.ndarray], tuple[float, float, float, float]]:
    rng = np.random.default_rng(0)
    frames = [rng.integers(0, 60, (120, 160, 3), dtype=np.uint8) for _ in range(n)]
    for i, f in enumerate(frames):
        f[40:70, 50 + 2 * i : 80 + 2 * i] = 200
    return frames, (50.0, 40.0, 30.0, 30.0)


def test_chain_on_cuda_matches_cpu():
    frames, box = _frames()
    boxes = {}
    for device in ("cpu", "cuda"):
        tracker = _spec(device).build_tracker()
        assert next(tracker.net.parameters()).device.type == device
        tracker.init(frames[0], box)
        boxes[device] = np.array([tracker.track(f).box for f in frames[1:]])
    np.testing.assert_allclose(boxes["cuda"], boxes["cpu"], atol=0.05)


@pytest.mark.parametrize("precision", ["fp16", "bf16"])
def test_chain_on_cuda_runs_in_half_precisions(precision):
    frames, box = _frames()
    tracker = _spec("cuda").replace(precision=precision).build_tracker()
    tracker.init(frames[0], box)
    for f in frames[1:]:
        assert np.all(np.isfinite(tracker.track(f).box))


def test_stage_crop_conversion_on_cuda_equals_cpu():
    chain = _spec("cpu").build_chain()
    patch = np.random.default_rng(1).integers(0, 256, (31, 29, 3), dtype=np.uint8)
    cpu = chain.run_patch(patch, "search", "cpu")
    gpu = chain.to("cuda").run_patch(patch, "search", "cuda")
    assert gpu.device.type == "cuda"
    torch.testing.assert_close(gpu.cpu(), cpu, atol=1e-3, rtol=0)


def test_seeded_cgd_latents_are_the_same_samples_on_cuda():
    from nighttrack.denoisers import build_denoiser

    x = torch.rand(1, 3, 32, 32)
    outs = {}
    for device in ("cpu", "cuda"):
        stage = build_denoiser(
            "cgd", weights="random", config="tiny", latent="sample", seed=3, precision="fp32"
        )
        outs[device] = stage.to(device).eval()(x.to(device)).cpu()
    torch.testing.assert_close(outs["cuda"], outs["cpu"], atol=1e-4, rtol=0)


def test_bench_part_gpu_quick():
    out = subprocess.run(
        [sys.executable, "-m", "nighttrack", "bench", "--part", "gpu", "--quick"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=1800,
    )
    assert out.returncode == 0, out.stderr[-2000:]
    assert "CGD official 256" in out.stdout and "tracker step" in out.stdout

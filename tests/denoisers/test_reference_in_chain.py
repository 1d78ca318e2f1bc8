import pytest
import torch

from nighttrack.chain import StageChain
from nighttrack.denoisers import build_denoiser


@pytest.mark.parametrize("name", ["nlm", "bilateral", "unsharp"])
def test_reference_denoisers_move_and_run_in_a_chain(name):
    # nn.Module.to() goes through Module._apply: a stage must not shadow it.
    stage = build_denoiser(name).to("cpu", torch.float32)
    torch.manual_seed(0)
    crop = torch.rand(1, 3, 40, 40) * 255
    out = StageChain([stage])(crop)
    assert out.shape == crop.shape
    assert 0.0 <= float(out.min()) and float(out.max()) <= 255.0
    assert float((out - crop).abs().mean()) > 0.5  # it really filtered the noise-like crop

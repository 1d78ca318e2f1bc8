import numpy as np
import pytest
import torch
from nighttrack.enhancers import ENHANCERS, build_enhancer, list_enhancers
from nighttrack.enhancers.classical import (
    ClaheEnhancer,
    ClaheOptions,
    GammaEnhancer,
    GammaOptions,
    adaptive_gamma,
    adaptive_gamma_values,
    clahe,
    clahe_rgb_uint8,
    gamma_correct,
)

from nighttrack.errors import ConfigError, InputContractError, UnknownNameError
from tests.enhancers.helpers import synthetic_dark


def test_registry_names_and_unknown_name():
    names = list_enhancers()  # the table's rows, sorted (a row added by docs/extending.md included)
    assert names == sorted(ENHANCERS.names()) and {"none", "dce", "gamma", "clahe"} <= set(names)
    with pytest.raises(UnknownNameError, match=f"valid: {', '.join(names)}; did you mean 'dce'"):
        build_enhancer("dcee")
    with pytest.raises(ConfigError, match="enhancer gamma options: unknown option.*gama"):
        build_enhancer("gamma", gama=2)
    with pytest.raises(ConfigError, match="expected a number"):
        build_enhancer("gamma", gamma="x")


@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
def test_gamma_function_and_module_agree(dtype):
    x = synthetic_dark().to(dtype)
    fixed = build_enhancer("gamma", mode="fixed", gamma=0.4)
    assert torch.equal(fixed(x), gamma_correct(x, 0.4))
    assert torch.allclose(gamma_correct(x, 0.4), x.pow(0.4))
    assert torch.equal(GammaEnhancer(GammaOptions())(x), adaptive_gamma(x))
    assert fixed(x).dtype == dtype


def test_adaptive_gamma_reaches_target_mean_per_image():
    x = torch.cat([torch.full((1, 3, 8, 8), 0.1), torch.full((1, 3, 8, 8), 0.3)])
    g = adaptive_gamma_values(x, target=0.45)
    assert g.shape == (2,) and float(g[0]) < float(g[1]) < 1
    y = adaptive_gamma(x, target=0.45)
    assert y.mean((1, 2, 3)).tolist() == pytest.approx([0.45, 0.45], abs=1e-5)
    bright = torch.full((1, 3, 4, 4), 0.8)  # max_gamma 1: never darkens
    assert torch.allclose(adaptive_gamma(bright), bright)
    with pytest.raises(InputContractError, match="target"):
        adaptive_gamma(x, target=1.5)


def test_clahe_function_module_and_opencv_8bit_agree():
    x = synthetic_dark(64, 80)
    ours = clahe(x, 2.0, 8)
    assert torch.equal(ClaheEnhancer(ClaheOptions(2.0, 8))(x), ours)
    assert torch.equal(build_enhancer("clahe")(x), ours)
    img = (x[0].permute(1, 2, 0).numpy() * 255 + 0.5).astype(np.uint8)
    ref = clahe_rgb_uint8(img, 2.0, 8).astype(np.float32) / 255
    diff = np.abs(ours[0].permute(1, 2, 0).numpy() - ref)
    assert diff.mean() < 3 / 255  # float Lab vs 8-bit Lab: quantisation differences only
    assert float(ours.std()) > float(x.std())  # more contrast


def test_classical_take_no_weights_and_bad_options():
    with pytest.raises(InputContractError, match="takes no weights"):
        build_enhancer("clahe", weights="x.pth")
    with pytest.raises(InputContractError, match="gamma mode"):
        build_enhancer("gamma", mode="auto")
    with pytest.raises(ConfigError, match="clahe options: option clip_limit must be > 0, got 0"):
        build_enhancer("clahe", clip_limit=0.0)  # its documented range, checked where options are read
    assert torch.equal(build_enhancer("none")(synthetic_dark()), synthetic_dark())


def test_stage_contract_errors():
    stage = build_enhancer("gamma")
    with pytest.raises(InputContractError, match="NaN or Inf"):
        stage(torch.full((1, 3, 4, 4), float("nan")))
    with pytest.raises(InputContractError, match="divide by 255"):
        stage(torch.full((1, 3, 4, 4), 200.0))
    with pytest.raises(InputContractError, match="N x 3 x H x W"):
        stage(torch.rand(1, 4, 4, 4))

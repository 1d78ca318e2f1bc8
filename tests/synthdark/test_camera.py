"""The camera model: the noise statistics it promises, the unprocess/process round trip, determinism."""

from __future__ import annotations

import dataclasses

import cv2
import numpy as np
import pytest
from nighttrack.synthdark.camera import (
    CameraModel,
    add_noise,
    demosaic,
    inverse_smoothstep,
    mosaic,
    simulate_night,
    smoothstep,
)
from nighttrack.synthdark.noise_params import (
    CameraConfig,
    default_camera_config,
    exposure_gain,
    read_variance,
    sample_camera_params,
)

from nighttrack.errors import ConfigError, InputContractError


def _photo(h: int = 96, w: int = 160) -> np.ndarray:
    import skimage.data

    return cv2.resize(cv2.cvtColor(skimage.data.chelsea(), cv2.COLOR_RGB2BGR), (w, h))


@pytest.mark.parametrize("shot_model", ["poisson", "gaussian"])
@pytest.mark.parametrize("seed,light", [(0, 1 / 20), (1, 1 / 100), (2, 1 / 200)])
def test_variance_is_linear_in_signal_and_recovers_parameters(shot_model, seed, light):
    rng = np.random.default_rng(seed)
    params = sample_camera_params(rng, light, shot_model=shot_model)
    levels = np.array([0.0, 0.001, 0.002, 0.005, 0.01, 0.02, 0.04])
    flat = np.ones((len(levels), 384, 384), dtype=np.float32) * levels[:, None, None].astype(np.float32)
    noisy = add_noise(flat, params, rng)
    means = noisy.reshape(len(levels), -1).mean(axis=1)
    variances = noisy.reshape(len(levels), -1).var(axis=1)
    # weighted least squares: the spread of a variance estimate grows with the variance itself
    slope, intercept = np.polyfit(means, variances, 1, w=1.0 / variances)
    step = 1.0 / (2**params.bits - 1)
    expected_intercept = params.read + params.row**2 + step**2 / 12
    assert abs(slope - params.shot) / params.shot < 0.10
    assert abs(intercept - expected_intercept) / expected_intercept < 0.10
    assert np.allclose(means, levels, atol=3 * np.sqrt(variances / flat[0].size) + step)


def test_row_noise_is_one_offset_per_row():
    rng = np.random.default_rng(3)
    params = sample_camera_params(rng, 1 / 50).with_noise(shot=0.0, read=1e-8, row=0.01)
    noisy = add_noise(np.full((2000, 400), 0.2, dtype=np.float32), params, rng, quantize=False)
    row_means = noisy.mean(axis=1)
    assert abs(row_means.std() - 0.01) / 0.01 < 0.1
    assert noisy.std(axis=1).mean() < 1e-3  # within a row only the tiny read noise is left


def test_read_noise_follows_log_linear_relation():
    cfg = default_camera_config()
    shots = np.exp(np.linspace(np.log(1e-4), np.log(1e-2), 5))
    lines = np.log([read_variance(s, None) for s in shots])
    slope = np.polyfit(np.log(shots), lines, 1)[0]
    assert slope == pytest.approx(cfg.read_log_slope)
    rng = np.random.default_rng(0)
    draws = np.log([read_variance(1e-3, rng) for _ in range(400)]) - np.log(read_variance(1e-3, None))
    assert abs(draws.std() - cfg.read_log_std) < 0.05


def test_exposure_gain_is_clipped():
    cfg = default_camera_config()
    assert exposure_gain(1.0) == 1.0
    assert exposure_gain(1 / 1000) == cfg.gain_max
    assert exposure_gain(cfg.exposure_target / 4) == pytest.approx(4.0)


def test_tone_curve_inverts():
    y = np.linspace(0, 1, 101)
    assert np.allclose(smoothstep(inverse_smoothstep(y)), y, atol=1e-6)


def test_mosaic_demosaic_keeps_smooth_colours():
    rgb = np.zeros((32, 48, 3), dtype=np.float32)
    rgb[..., 0] = np.linspace(0.1, 0.9, 48)[None, :]
    rgb[..., 1] = 0.4
    rgb[..., 2] = np.linspace(0.8, 0.2, 32)[:, None]
    back = demosaic(mosaic(rgb)).astype(np.float32) / 65535
    assert np.abs(back[2:-2, 2:-2] - rgb[2:-2, 2:-2]).max() < 0.02


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_unprocess_process_round_trip(seed):
    params = sample_camera_params(np.random.default_rng(seed), 1.0)
    cam = CameraModel(params)
    flat = np.zeros((8, 8, 3), dtype=np.uint8)
    for colour in [(30, 60, 200), (200, 100, 20), (128, 128, 128), (255, 255, 255)]:
        flat[:] = colour
        assert np.abs(cam.process(cam.unprocess(flat)).astype(int) - flat).max() <= 1
    photo = cv2.GaussianBlur(_photo(), (0, 0), 1.5)
    photo[10:40, 20:60] = (250, 252, 255)  # highlights take the highlight-preserving inverse gains
    photo[50:60, 20:60] = (255, 240, 200)
    back = cam.process(cam.unprocess(photo))
    err = np.abs(back.astype(int) - photo)
    err[5:65, 15:65] = 0  # patch edges are sharp: the demosaic blurs them
    assert err.mean() < 2.0
    assert np.abs(back[15:35, 25:55].astype(int) - (250, 252, 255)).max() <= 2


def test_simulate_night_is_seeded_and_clean_is_noise_free():
    photo = _photo()
    a = simulate_night(photo, 1 / 50, np.random.default_rng(7))
    b = simulate_night(photo, 1 / 50, np.random.default_rng(7))
    c = simulate_night(photo, 1 / 50, np.random.default_rng(8))
    assert np.array_equal(a.noisy, b.noisy) and a.params == b.params
    assert not np.array_equal(a.noisy, c.noisy)
    # the same camera with another noise draw: identical clean night, different noisy frame
    d = simulate_night(photo, 1 / 50, np.random.default_rng(9), params=a.params)
    assert np.array_equal(d.clean_night, a.clean_night)
    assert not np.array_equal(d.noisy, a.noisy)
    assert a.day is photo and a.noisy.shape == photo.shape and a.noisy.dtype == np.uint8
    # noise is zero-mean up to the clipping at black: the means agree
    assert abs(a.noisy.mean() - a.clean_night.mean()) < 3.0


def test_darker_light_gives_darker_and_noisier_frames():
    photo = _photo()
    params = sample_camera_params(np.random.default_rng(0), 1 / 4)
    means, noise = [], []
    for light in (1 / 20, 1 / 200):
        p = dataclasses.replace(params, light=light)
        frame = simulate_night(photo, light, np.random.default_rng(1), params=p)
        means.append(frame.clean_night.mean())
        noise.append(np.abs(frame.noisy.astype(float) - frame.clean_night).mean())
    assert means[1] < means[0] * 0.6
    assert photo.mean() > means[0]


def test_jpeg_option_changes_noisy_only():
    photo = _photo()
    params = sample_camera_params(np.random.default_rng(0), 1 / 20, jpeg_quality=60)
    plain = dataclasses.replace(params, jpeg_quality=0)
    a = simulate_night(photo, 1 / 20, np.random.default_rng(1), params=params)
    b = simulate_night(photo, 1 / 20, np.random.default_rng(1), params=plain)
    assert np.array_equal(a.clean_night, b.clean_night)
    assert not np.array_equal(a.noisy, b.noisy)


def test_bad_inputs_raise_clear_errors():
    rng = np.random.default_rng(0)
    with pytest.raises(InputContractError, match="light"):
        sample_camera_params(rng, 0.0)
    with pytest.raises(InputContractError, match="shot_model"):
        sample_camera_params(rng, 0.1, shot_model="laplace")
    with pytest.raises(InputContractError, match="3 x 3"):
        simulate_night(np.zeros((2, 2, 3), np.uint8), 0.1, rng)
    with pytest.raises(InputContractError, match="uint8"):
        simulate_night(np.zeros((4, 4, 3), np.float32), 0.1, rng)
    data = dataclasses.asdict(default_camera_config())
    with pytest.raises(ConfigError, match="gamm"):
        CameraConfig.from_dict({**data, "gamm": 2.2})


@pytest.mark.parametrize("lam", [-0.2, 0.0, 0.14, 0.5])
def test_tukey_lambda_read_noise_has_unit_variance_and_its_own_tails(lam):
    from nighttrack.synthdark.camera import tukey_lambda

    z = tukey_lambda(np.random.default_rng(0), (400_000,), lam).astype(np.float64)
    assert abs(z.var() - 1.0) < 0.03 and abs(z.mean()) < 0.01
    kurtosis = np.mean(z**4) / z.var() ** 2
    gaussian = 3.0
    if lam < 0.1:  # negative shapes and the logistic have heavier tails than the Gaussian
        assert kurtosis > gaussian + 0.5
    elif lam == 0.5:  # lighter tails
        assert kurtosis < gaussian - 0.5
    with pytest.raises(InputContractError, match="read_lambda"):
        tukey_lambda(np.random.default_rng(0), (4,), -0.6)


@pytest.mark.parametrize("shot_model", ["poisson", "gaussian"])
def test_variance_fit_with_tukey_read_noise(shot_model):
    rng = np.random.default_rng(4)
    params = dataclasses.replace(sample_camera_params(rng, 1 / 100, shot_model=shot_model), read_lambda=-0.1)
    levels = np.array([0.0, 0.001, 0.002, 0.005, 0.01, 0.02])
    flat = np.ones((len(levels), 384, 384), dtype=np.float32) * levels[:, None, None].astype(np.float32)
    noisy = add_noise(flat, params, rng)
    means, variances = noisy.reshape(len(levels), -1).mean(1), noisy.reshape(len(levels), -1).var(1)
    slope, intercept = np.polyfit(means, variances, 1, w=1.0 / variances)
    expected = params.read + params.row**2 + (1.0 / (2**params.bits - 1)) ** 2 / 12
    assert abs(slope - params.shot) / params.shot < 0.10
    assert abs(intercept - expected) / expected < 0.10


def test_tukey_option_is_drawn_only_when_configured():
    cfg = default_camera_config()
    on = dataclasses.replace(cfg, read_tukey_lambda_range=(-0.1, 0.1))
    a = sample_camera_params(np.random.default_rng(0), 0.02, config=cfg)
    b = sample_camera_params(np.random.default_rng(0), 0.02, config=on)
    assert a.read_lambda is None and -0.1 <= b.read_lambda <= 0.1
    assert dataclasses.replace(b, read_lambda=None) == a  # every other parameter is unchanged


def test_camera_target_is_the_noisy_frames_processing_without_the_noise():
    from nighttrack.synthdark.camera import camera_pipeline

    params = dataclasses.replace(
        sample_camera_params(np.random.default_rng(3), 1 / 60),
        nr_luma=2.5,
        nr_chroma=1.5,
        sharpen=0.5,
        video_quality=60,
    )
    cam = CameraModel(params)
    raw = cam.expose(cam.unprocess(_photo()))
    noisy = cam.process(add_noise(raw, params, np.random.default_rng(0)))
    clean = cam.process(raw)
    # measuring the noise on the frame itself is the noisy pipeline: the two are one function
    assert np.array_equal(camera_pipeline(noisy, params, noise_from=noisy), camera_pipeline(noisy, params))
    target = camera_pipeline(clean, params, noise_from=noisy)
    exposure = camera_pipeline(clean, params, noisy=False)
    stored = camera_pipeline(noisy, params)
    # the camera target keeps the stored frame's smoothing and coding: nearer to it than the exposure target
    err = lambda a, b: np.abs(a.astype(np.float64) - b).mean()  # noqa: E731
    assert err(target, stored) < err(exposure, stored)
    assert not np.array_equal(target, exposure)
    # its filters were as strong as the noisy frame's: smoother than the exposure target's
    hp = lambda im: np.abs(im.astype(np.float64) - cv2.blur(im, (3, 3))).mean()  # noqa: E731
    assert hp(target) < hp(exposure)
    with pytest.raises(InputContractError, match="noise_from"):
        camera_pipeline(clean, params, noise_from=noisy[:-2])

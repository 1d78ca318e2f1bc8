"""Training: data layout, the objective, exact resume after a kill, DDP with two gloo processes."""

from __future__ import annotations

import os
import socket
from pathlib import Path

import cv2
import numpy as np
import pytest
import torch

from nighttrack.denoisers.data import PairSampler, dihedral, find_pairs
from nighttrack.denoisers.train import get_train_preset, train
from nighttrack.errors import ConfigError, DataFormatError, MissingDataError
from nighttrack.weights import load_state_dict_file


def make_pairs(root: Path, n: int = 4, size: int = 40, val: int = 1) -> Path:
    rng = np.random.default_rng(0)
    for split, count in (("train", n), ("val", val)):
        for sub in ("input_crops", "target_crops"):
            (root / split / sub).mkdir(parents=True, exist_ok=True)
        for i in range(count):
            coarse = rng.integers(30, 226, (4, 4, 3), dtype=np.uint8)  # a smooth image: noise is removable
            clean = cv2.resize(coarse, (size + 4, size), interpolation=cv2.INTER_LINEAR)
            noisy = np.clip(clean + rng.normal(0, 25, clean.shape), 0, 255).astype(np.uint8)
            cv2.imwrite(str(root / split / "input_crops" / f"{i:03d}.png"), noisy)
            cv2.imwrite(str(root / split / "target_crops" / f"{i:03d}.png"), clean)
    return root


def test_find_pairs_and_errors(tmp_path):
    root = make_pairs(tmp_path / "p", n=3)
    pairs = find_pairs(root)
    assert len(pairs) == 3 and all(a.name == b.name for a, b in pairs)
    assert len(find_pairs(root, "val")) == 1
    (root / "train" / "input_crops" / "999.png").write_bytes(
        (root / "train" / "input_crops" / "000.png").read_bytes()
    )
    with pytest.raises(DataFormatError, match="999.png: no file of the same name"):
        find_pairs(root)
    with pytest.raises(MissingDataError, match="no train/input_crops"):
        find_pairs(tmp_path)
    assert find_pairs(tmp_path, "val", required=False) == []


def test_sampler_is_a_function_of_step_and_augments(tmp_path):
    root = make_pairs(tmp_path / "p", n=3, size=20)
    s = PairSampler(find_pairs(root), seed=3)
    a1, b1 = s.batch(7, 24, 2)  # patch larger than the image: reflect padding
    a2, b2 = PairSampler(find_pairs(root), seed=3).batch(7, 24, 2)
    assert a1.shape == (2, 3, 24, 24) and torch.equal(a1, a2) and torch.equal(b1, b2)
    assert not torch.equal(a1, s.batch(8, 24, 2)[0])
    x = np.arange(2 * 3 * 1).reshape(2, 3, 1)
    assert len({dihedral(x, k).tobytes() + bytes(dihedral(x, k).shape) for k in range(8)}) == 8


def test_presets():
    hp = get_train_preset("official")
    assert hp.steps == 600_000 and hp.lr == 3e-4 and hp.grad_clip == 0.01 and hp.kl_weight == 100
    assert hp.stage_at(0) == (256, 8) and hp.stage_at(hp.steps - 1) == (256, 1)
    assert hp.lr_at(0) == pytest.approx(3e-4) and hp.lr_at(hp.steps - 1) == pytest.approx(1e-6, abs=1e-8)
    small = get_train_preset("cpu-small")
    assert small.stage_at(0)[0] < small.stage_at(small.steps - 1)[0]  # patches really grow
    with pytest.raises(ConfigError, match="unknown"):
        get_train_preset("smoke", bogus=1)


def _weights(path: Path) -> dict[str, torch.Tensor]:
    return torch.load(path, weights_only=True)["model"]


def test_killed_run_resumes_exactly(tmp_path):
    root = make_pairs(tmp_path / "p")
    kw = dict(preset="smoke", config="tiny", progress=False, val_every=0)
    train("cgd", root, tmp_path / "straight", **kw)
    train("cgd", root, tmp_path / "killed", max_steps=2, **kw)  # as if killed after step 2's checkpoint
    log_rows = (tmp_path / "killed" / "log.csv").read_text().splitlines()
    assert len(log_rows) == 3
    result = train("cgd", root, tmp_path / "killed", **kw)  # resumes at step 2
    a, b = _weights(tmp_path / "straight" / "checkpoint.pt"), _weights(Path(result["checkpoint"]))
    assert a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)
    rows = (tmp_path / "killed" / "log.csv").read_text().splitlines()
    assert [r.split(",")[0] for r in rows[1:]] == ["1", "2", "3", "4"]
    inference = load_state_dict_file(result["weights"])
    assert (
        not any(k.startswith("pe.") for k in inference)
        and inference["ce.expand.weight"].dtype == torch.float16
    )


@pytest.mark.parametrize("variant", ["mkcr", "nrtc"])
def test_ablation_variants_train(tmp_path, variant):
    root = make_pairs(tmp_path / "p", n=2)
    result = train(
        "cgd",
        root,
        tmp_path / variant,
        preset="smoke",
        config="tiny",
        variant=variant,
        steps=2,
        progress=False,
    )
    assert np.isfinite(result["last"]["loss"]) and np.isfinite(result["last"]["val_psnr"])


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _ddp_worker(rank: int, world: int, port: int, root: str, out: str) -> None:
    os.environ.update(
        RANK=str(rank),
        WORLD_SIZE=str(world),
        LOCAL_RANK=str(rank),
        MASTER_ADDR="127.0.0.1",
        MASTER_PORT=str(port),
    )
    torch.set_num_threads(1)
    result = train("cgd", root, out, preset="smoke", config="tiny", steps=2, progress=False, val_every=0)
    torch.save(result["model"].state_dict(), f"{out}/rank{rank}.pt")


def test_ddp_two_gloo_processes_keep_identical_weights(tmp_path):
    import torch.multiprocessing as mp

    root = make_pairs(tmp_path / "p")
    out = tmp_path / "ddp"
    mp.spawn(_ddp_worker, args=(2, _free_port(), str(root), str(out)), nprocs=2, join=True)
    r0 = torch.load(out / "rank0.pt", weights_only=True)
    r1 = torch.load(out / "rank1.pt", weights_only=True)
    assert r0.keys() == r1.keys() and all(torch.equal(r0[k], r1[k]) for k in r0)
    # The ranks drew different batches and DDP averaged the gradients: not what one process does.
    single = train("cgd", root, tmp_path / "single", preset="smoke", config="tiny", steps=2, progress=False)
    one = single["model"].state_dict()
    assert any(not torch.equal(r0[k], one[k]) for k in r0)


def test_identity_init_starts_at_the_input():
    from nighttrack.denoisers.train import identity_init, make_net

    for variant in ("full", "mkcr", "nrtc"):
        net = make_net("cgd", "tiny", variant)
        identity_init(net)
        x = torch.rand(1, 3, 32, 32)
        with torch.no_grad():
            assert torch.equal(net.eval()(x), x)
    assert get_train_preset("official").init == "default" and get_train_preset("cpu-small").init == "identity"


def test_half_resolution_training_matches_the_stage_and_feature_term_needs_a_network(tmp_path):
    """``resolution: half`` trains through the stage's own half path; the feature term is really used."""
    from nighttrack.denoisers.stage import CGDStage
    from nighttrack.denoisers.train import feature_distance

    root = make_pairs(tmp_path / "p", n=2, size=48)
    with pytest.raises(ConfigError, match="needs a feature network"):
        train("cgd", root, tmp_path / "x", preset="smoke", config="tiny", feature_weight=1.0, progress=False)
    seen: list[tuple[int, ...]] = []

    def features(rgb: torch.Tensor) -> torch.Tensor:  # a fixed edge map, gradients pass through
        seen.append(tuple(rgb.shape))
        return rgb[:, :, 1:, :] - rgb[:, :, :-1, :]

    result = train(
        "cgd", root, tmp_path / "half", preset="smoke", config="tiny", resolution="half",
        feature_weight=2.0, features=features, steps=2, progress=False,
    )  # fmt: skip
    last = result["last"]
    assert last["feature"] > 0 and np.isfinite(last["val_psnr"])
    assert last["loss"] == pytest.approx(last["recon"] + 100.0 * last["kl"] + 2.0 * last["feature"], rel=1e-4)
    assert seen[-1][2] == 48  # the feature network saw full-size patches, not the halved ones
    # validation at half resolution is what the stage computes
    from nighttrack.denoisers.data import load_pair
    from nighttrack.denoisers.metrics import psnr
    from nighttrack.denoisers.train import validate
    from nighttrack.stage import bgr_to_tensor

    net = result["model"].eval()
    val = find_pairs(root, "val")
    a, b = load_pair(*val[0])
    x, y = bgr_to_tensor(a), bgr_to_tensor(b)
    with torch.no_grad():
        stage_out = CGDStage(net, resolution="half", precision="fp32", channels_last=False)(x)
    assert validate(net, val, torch.device("cpu"), resolution="half")[0] == pytest.approx(psnr(stage_out, y))
    assert float(feature_distance(features, x, x)) == 0.0


def test_tracker_features_are_frozen_and_pass_gradients_to_the_input():
    """--feature-tracker: the tracker's own maps of BGR 0-255 crops; its weights get no gradient."""
    from nighttrack.commands.train_denoiser import tracker_features

    features = tracker_features("siamrpnpp/alex-narrow", weights="random")
    x = torch.rand(2, 3, 96, 96, requires_grad=True)
    maps = features(x)
    maps.sum().backward()
    assert maps.ndim == 4 and maps.shape[0] == 2
    assert x.grad is not None and float(x.grad.abs().sum()) > 0
    assert not any(p.requires_grad for p in features.net.parameters()) and not features.net.training


def test_task_term_sees_the_network_as_the_stage_runs_it(tmp_path):
    """``task_weight``: the task term gets the network at the preset's resolution; ``init_weights`` loads."""
    from nighttrack.denoisers.stage import CGDStage
    from nighttrack.denoisers.train import make_net
    from nighttrack.weights import save_state_dict

    root = make_pairs(tmp_path / "p", n=2, size=48)
    with pytest.raises(ConfigError, match="needs a task term"):
        train("cgd", root, tmp_path / "x", preset="smoke", config="tiny", task_weight=1.0, progress=False)
    start = make_net("cgd", "tiny")
    init = save_state_dict({k: v for k, v in start.state_dict().items() if not k.startswith("pe.")},
                           tmp_path / "init.safetensors", half=False)  # fmt: skip
    calls: list[tuple[int, float]] = []
    probe = torch.rand(1, 3, 64, 64, generator=torch.Generator().manual_seed(0))

    def task(denoise, step: int) -> torch.Tensor:
        out = denoise(probe)
        assert out.shape == probe.shape and out.requires_grad
        if not calls:  # before the first update the network is the init weights, run as the stage runs it
            with torch.no_grad():
                stage = CGDStage(start.eval(), resolution="quarter", precision="fp32", channels_last=False)
                want = stage(probe)
            torch.testing.assert_close(out.detach(), want, atol=1e-5, rtol=0)
        calls.append((step, float(out.detach().mean())))
        return out.mean()

    result = train(
        "cgd", root, tmp_path / "t", preset="smoke", config="tiny", resolution="quarter", loss="mse",
        task_weight=3.0, task=task, init_weights=init, steps=2, progress=False, latents="mean",
    )  # fmt: skip
    last = result["last"]
    assert [s for s, _ in calls] == [0, 1]
    assert last["task"] == pytest.approx(calls[-1][1], rel=1e-5)
    assert last["loss"] == pytest.approx(last["recon"] + 3.0 * last["task"], rel=1e-4)
    assert last["kl"] == 0.0  # latents: mean, the stage's prior-mean path, no DPE
    assert get_train_preset("cpu-chain-tracker").latents == "mean"
    with pytest.raises(ConfigError, match="latents must be"):
        get_train_preset("smoke", latents="dpe")
    with pytest.raises(ConfigError, match="not weights of this network"):
        train("cgd", root, tmp_path / "b", preset="smoke", config="small", init_weights=init, progress=False)

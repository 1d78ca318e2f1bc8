import numpy as np
import pytest
import torch
from torch import nn

from nighttrack.chain import StageChain
from nighttrack.checks import check_box, check_frame, check_image_tensor
from nighttrack.errors import InputContractError
from nighttrack.io import atomic_open, to_bgr_uint8
from nighttrack.stage import Identity, Stage
from nighttrack.training import CSVLog, cosine_with_warmup, load_training_state, save_training_state


class RedOnly(Stage):
    """Zeroes green and blue: shows which channel a stage sees as red."""

    name = "red"

    def process(self, x):
        out = torch.zeros_like(x)
        out[:, 0] = x[:, 0]
        return out


def test_chain_converts_bgr_255_to_rgb_unit_and_back():
    crop = torch.zeros(1, 3, 4, 4)
    crop[:, 2] = 200.0  # BGR: channel 2 is red
    crop[:, 0] = 100.0
    out = StageChain([RedOnly()])(crop)
    assert torch.allclose(out[:, 2], crop[:, 2]) and float(out[:, 0].abs().max()) == 0.0
    # official quirk: BGR fed as is, so the stage's "red" is the crop's blue
    out_bgr = StageChain([RedOnly()], channel_order="bgr")(crop)
    assert torch.allclose(out_bgr[:, 0], crop[:, 0]) and float(out_bgr[:, 2].abs().max()) == 0.0


def test_chain_template_and_search_orders_are_separate():
    chain = StageChain([Identity()], [RedOnly()])
    crop = torch.full((1, 3, 2, 2), 50.0)
    assert torch.allclose(chain(crop, "template"), crop)
    assert float(chain(crop, "search")[:, 0].max()) == 0.0
    assert chain.names("search") == ["red"] and chain.names("template") == ["none"]


def test_stage_contract_checks():
    with pytest.raises(InputContractError, match="divide by 255"):
        Identity()(torch.full((1, 3, 2, 2), 200.0))
    with pytest.raises(InputContractError, match="N x 3 x H x W"):
        check_image_tensor(torch.zeros(3, 2, 2))
    with pytest.raises(InputContractError, match="NaN"):
        check_image_tensor(torch.full((1, 3, 2, 2), float("nan")))
    with pytest.raises(InputContractError, match="float"):
        check_image_tensor(torch.zeros(1, 3, 2, 2, dtype=torch.uint8))


def test_frame_and_box_checks():
    check_frame(np.zeros((4, 4, 3), np.uint8))
    with pytest.raises(InputContractError, match="H x W x 3"):
        check_frame(np.zeros((4, 4), np.uint8))
    assert check_box([1, 2, 3, 4], (10, 10)) == (1.0, 2.0, 3.0, 4.0)
    with pytest.raises(InputContractError, match="> 0"):
        check_box([1, 2, 0, 4])
    with pytest.raises(InputContractError, match="outside"):
        check_box([20, 2, 3, 4], (10, 10))


def test_image_conversions():
    gray = np.full((2, 2), 7, np.uint8)
    assert to_bgr_uint8(gray).shape == (2, 2, 3)
    rgba = np.zeros((2, 2, 4), np.uint8)
    assert to_bgr_uint8(rgba).shape == (2, 2, 3)
    deep = np.full((2, 2, 3), 65535, np.uint16)
    assert to_bgr_uint8(deep).max() == 255


def test_atomic_open_leaves_nothing_on_error(tmp_path):
    target = tmp_path / "out.txt"
    target.write_text("old")
    with pytest.raises(RuntimeError):
        with atomic_open(target) as f:
            f.write("half")
            raise RuntimeError("boom")
    assert target.read_text() == "old" and list(tmp_path.iterdir()) == [target]


def test_training_state_resumes_rng_and_optimizer(tmp_path):
    torch.manual_seed(0)
    net = nn.Linear(3, 2)
    opt = torch.optim.AdamW(net.parameters(), lr=1e-2)
    net(torch.randn(4, 3)).sum().backward()
    opt.step()
    save_training_state(tmp_path / "ck.pt", 7, net, opt, extra={"pos": 5})
    expected = torch.rand(3)
    net2 = nn.Linear(3, 2)
    opt2 = torch.optim.AdamW(net2.parameters(), lr=1e-2)
    torch.manual_seed(123)
    info = load_training_state(tmp_path / "ck.pt", net2, opt2)
    assert info == {"step": 7, "config": None, "data_rng": None, "extra": {"pos": 5}}
    assert torch.equal(torch.rand(3), expected)
    assert torch.equal(net.weight, net2.weight)
    assert opt2.state_dict()["state"][0]["step"] == opt.state_dict()["state"][0]["step"]


def test_csv_log_drops_rows_past_resume_step(tmp_path):
    log = CSVLog(tmp_path / "log.csv", ["step", "loss"])
    for s in range(1, 6):
        log.write(step=s, loss=float(s))
    CSVLog(tmp_path / "log.csv", ["step", "loss"], resume_step=3)
    lines = (tmp_path / "log.csv").read_text().strip().splitlines()
    assert lines[0] == "step,loss" and len(lines) == 4


def test_cosine_schedule_covers_the_run():
    lrs = [cosine_with_warmup(s, 100, 1.0, 1e-3, warmup=10, flat=20) for s in range(100)]
    assert lrs[0] == pytest.approx(0.1) and lrs[15] == 1.0
    assert lrs[-1] == pytest.approx(1e-3, abs=1e-3) and all(a >= b for a, b in zip(lrs[20:], lrs[21:]))


def _with_umask_022(make):
    import os

    umask = os.umask(0o022)
    try:
        return make()
    finally:
        os.umask(umask)


def test_atomic_files_get_normal_permissions(tmp_path):
    from nighttrack.io import atomic_write_text

    path = _with_umask_022(lambda: atomic_write_text(tmp_path / "r.txt", "x"))
    assert (path.stat().st_mode & 0o777) == 0o644


def test_temp_dirs_get_normal_permissions(tmp_path):
    from nighttrack.io import make_temp_dir

    path = _with_umask_022(lambda: make_temp_dir(tmp_path / "sub", ".x."))
    assert path.parent == tmp_path / "sub" and (path.stat().st_mode & 0o777) == 0o755


def test_atomic_dir_is_complete_or_absent(tmp_path):
    from nighttrack.io import atomic_dir

    out = tmp_path / "bench"
    with pytest.raises(KeyboardInterrupt):
        with atomic_dir(out) as tmp:
            (tmp / "half.txt").write_text("x")
            raise KeyboardInterrupt
    assert not out.exists() and list(tmp_path.iterdir()) == []
    with atomic_dir(out) as tmp:
        (tmp / "done.txt").write_text("y")
    assert (out / "done.txt").read_text() == "y" and len(list(tmp_path.iterdir())) == 1

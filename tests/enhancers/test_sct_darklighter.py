import pytest
import torch
from nighttrack.enhancers import build_enhancer
from nighttrack.enhancers.darklighter import DarkLighterNet
from nighttrack.enhancers.sct import INNER, PAD, SCTNet, relative_position_index

from nighttrack.weights import save_state_dict
from tests.enhancers.helpers import synthetic_dark

SCT_SHAPES = {
    "output_proj.proj.0.weight": (256, 256, 3, 3),
    "pool4.weight": (256, 256, 4, 4),
    "upv7.weight": (256, 128, 2, 2),
    "ConvBlock6.block.0.weight": (256, 512, 3, 3),
    "conv10.0.weight": (6, 32, 3, 3),
    "encoderlayer_0.blocks.0.attn.relative_position_bias_table": (49, 4),
    "encoderlayer_0.blocks.0.attn.relative_position_index": (16, 16),
    "encoderlayer_0.blocks.0.attn.qkv.to_kv.weight": (512, 256),
    "encoderlayer_0.blocks.0.mlp.linear1.0.weight": (1024, 256),
    "encoderlayer_0.blocks.0.mlp.block.1.conv.0.weight": (1024, 1, 3, 3),
    "encoderlayer_1.blocks.0.attn.qkv.to_q.weight": (64, 64),
    "encoderlayer_1.blocks.0.mlp.block.0.conv.0.weight": (256, 256, 1, 1),
    "encoderlayer_1.blocks.0.mlp.block.0.conv.1.num_batches_tracked": (),
}


@pytest.fixture(scope="module")
def sct_state(tmp_path_factory):
    torch.manual_seed(0)
    path = tmp_path_factory.mktemp("sct") / "model_latest.pth"
    torch.save(SCTNet().state_dict(), path)  # a plain state_dict, as the official file
    return path


def test_sct_official_keys_and_parameters():
    sd = SCTNet().state_dict()
    assert len(sd) == 108
    assert sum(p.numel() for p in SCTNet().parameters()) == 7913774
    for key, shape in SCT_SHAPES.items():
        assert tuple(sd[key].shape) == shape, key
    assert sd["encoderlayer_0.blocks.0.attn.relative_position_index"].dtype == torch.int64


def test_relative_position_index_is_swin_style():
    idx = relative_position_index(4)
    assert idx.shape == (16, 16) and int(idx.min()) == 0 and int(idx.max()) == 48
    assert torch.all(idx.diagonal() == 24)  # zero offset is the centre of the 7 x 7 table
    assert torch.equal(idx, 48 - idx.T)


def test_sct_strict_load_and_any_size(sct_state):
    stage = build_enhancer("sct", weights=sct_state)
    assert not stage.net.training
    for h, w in [(127, 127), (96, 120), (31, 200)]:
        x = torch.rand(1, 3, h, w) * 0.3
        with torch.no_grad():
            a, b = stage(x), stage(x)
        assert a.shape == x.shape and torch.equal(a, b)  # eval mode: deterministic
        assert float(a.min()) >= 0 and float(a.max()) <= 1


def test_sct_official_mode_is_train_mode_and_always_resizes(sct_state):
    official = build_enhancer("sct", weights=sct_state, official=True, clamp=False)
    default = build_enhancer("sct", weights=sct_state)
    assert official.net.training  # the official scripts never call eval()
    official.eval()
    assert official.net.training
    x = synthetic_dark(INNER, INNER)
    batch = x.expand(16, -1, -1, -1).contiguous()
    torch.manual_seed(3)
    with torch.no_grad():
        a = official(batch)
        assert not torch.allclose(a, a[:1].expand_as(a))  # DropPath 0.1 drops some samples of the batch
        e = default(batch)
        assert torch.allclose(e, e[:1].expand_as(e))  # eval mode: identical samples, identical outputs
        # default: 112 x 112 input is not resampled (the official size guard never matches)
        maps = default.net(torch.nn.functional.pad(x, (PAD,) * 4, mode="reflect"))[..., PAD:-PAD, PAD:-PAD]
        _, got = default.net.enhance(x, always_resize=False)
        assert torch.allclose(maps, got)


def test_darklighter_keys_parameters_and_forward(tmp_path):
    net = DarkLighterNet()
    sd = net.state_dict()
    assert len(sd) == 14 and "e_conv6.weight" not in sd
    assert sum(p.numel() for p in net.parameters()) == 74768
    assert tuple(sd["e_conv7.weight"].shape) == (8, 64, 3, 3) and tuple(sd["e_conv8.weight"].shape) == (
        8,
        64,
        3,
        3,
    )
    path = save_state_dict(sd, tmp_path / "Epoch193.pth")
    stage = build_enhancer("darklighter", weights=path)
    x = torch.rand(1, 3, 33, 47) * 0.2
    with torch.no_grad():
        y = stage(x)
        out, gain, offset = stage.net(x)
    assert y.shape == x.shape and gain.shape == (1, 8, 33, 47) and offset.shape == (1, 8, 33, 47)
    ref = x
    for i in range(8):
        ref = (ref - offset[:, i : i + 1]) * gain[:, i : i + 1]
    assert torch.allclose(out, ref) and torch.equal(y, out.clamp(0, 1))


def test_darklighter_official_init_is_seeded():
    a, b = DarkLighterNet(), DarkLighterNet()
    a.init_official(torch.Generator().manual_seed(0))
    b.init_official(torch.Generator().manual_seed(0))
    assert torch.equal(a.e_conv3.weight, b.e_conv3.weight)
    assert abs(float(a.e_conv3.weight.detach().std()) - 0.02) < 0.002

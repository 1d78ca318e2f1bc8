"""``bench --part trackers``: the pysot-style eager reference and our exact mode give the same boxes,
the fast fp32 mode nearly the same; steps are timed per run after the untimed ones; misuse is one line."""

from __future__ import annotations

import pytest

from nighttrack.cli import main

pytest.importorskip("nighttrack.trackers")


def test_exact_and_fast_fp32_track_like_the_pysot_eager_reference():
    from nighttrack.commands.bench_parts.trackers import build_modes, make_sequence, time_modes

    modes = build_modes("alex", None)
    assert type(modes["reference"].net).__name__ == "PysotEager"
    assert (
        modes["fast-bf16"].net is modes["fast-fp32"].net
        and modes["exact"].net is modes["reference"].net.inner
    )
    del modes["fast-bf16"]  # emulated bf16 is slow on most CPUs; the smoke run covers it
    frames, box = make_sequence(3, size=(320, 240))
    runs, boxes = time_modes(modes, frames, box, repeats=2, warmup=1)
    assert {m: [len(r) for r in rs] for m, rs in runs.items()} == {m: [1, 1] for m in modes}
    assert all(t > 0 for rs in runs.values() for r in rs for t in r)
    assert boxes["reference"].shape == (2, 4)  # every step's box, the untimed one included
    assert abs(boxes["exact"] - boxes["reference"]).max() < 1e-3
    assert abs(boxes["fast-fp32"] - boxes["reference"]).max() < 0.05


def test_trackers_part_misuse_is_one_line(capsys):
    assert main(["bench", "--part", "trackers", "--frames", "2", "--warmup", "1"]) == 2
    err = capsys.readouterr().err
    assert "--frames must be at least --warmup + 2" in err and len(err.strip().splitlines()) == 1
    assert main(["bench", "--part", "trackers", "--variants", "alex,r50", "--weights", "x.pth"]) == 2
    assert "--weights is for a single variant" in capsys.readouterr().err

"""``nighttrack bench``: the tracker alone and the whole chain side by side per frame, ratio and fps."""

from __future__ import annotations

import json
import time

import numpy as np
import pytest

from nighttrack.cli import main
from nighttrack.commands.bench import format_per_frame, per_frame
from tests.commands.bench_fixture import make_benchmark

pytest.importorskip("nighttrack.trackers")


class Busy:
    """A fake tracker that burns ``ms`` of CPU per step and ``init_ms`` at init; counts its calls."""

    def __init__(self, ms: float, init_ms: float):
        self.ms, self.init_ms, self.inits, self.steps = ms, init_ms, 0, 0

    @staticmethod
    def _burn(ms: float) -> None:
        end = time.process_time() + ms / 1000.0
        while time.process_time() < end:
            pass

    def init(self, frame, box):
        self.inits += 1
        self._burn(self.init_ms)

    def track(self, frame):
        self.steps += 1
        self._burn(self.ms)


def test_per_frame_interleaves_passes_and_gives_ratio_and_fps():
    frames = [np.zeros((8, 8, 3), np.uint8)] * 6
    fast, slow = Busy(2.0, 1.0), Busy(6.0, 10.0)
    p = per_frame({"tracker alone": fast, "chain": slow}, frames, (0, 0, 4, 4), passes=2, warmup=1, cores=2)
    assert fast.inits == slow.inits == 2 and fast.steps == slow.steps == 10  # template once per pass
    a, b = p["parts"]["tracker alone"], p["parts"]["chain"]
    assert b["frame_cpu_ms"] > a["frame_cpu_ms"] >= 2.0 and b["template_cpu_ms"] >= 10.0
    assert p["ratio"]["frame_cpu"] == pytest.approx(b["frame_cpu_ms"] / a["frame_cpu_ms"])
    assert 2.0 < p["ratio"]["frame_cpu"] < 4.0  # 6 ms vs 2 ms of CPU, whatever else runs on the machine
    assert b["amortised_cpu_ms"] == pytest.approx(b["frame_cpu_ms"] + b["template_cpu_ms"] / 5)
    assert a["fps_2_projected"] == pytest.approx(2 * a["fps_1_projected"])
    text = "\n".join(format_per_frame(p, {"cpu_model": "Test CPU"}))
    assert "Test CPU" in text and "ratio chain / tracker" in text and "projected, not measured" in text


def test_bench_prints_tracker_alone_and_chain_side_by_side(tmp_path, capsys):
    bench = make_benchmark(tmp_path, sequences=1, frames=5)
    out = tmp_path / "bench.json"
    argv = ["bench", "--tracker", "siamrpnpp", "--variant", "alex-narrow", "--tracker-weights", "random",
            "--enhancer", "gamma", "--denoiser", "cgd", "--denoiser-weights", "random",
            "--denoiser-option", "config=tiny", "--benchmark", str(bench), "--frames", "4",
            "--repeats", "1", "--warmup", "0", "--json", str(out)]  # fmt: skip
    assert main(argv) == 0, capsys.readouterr().err
    text = capsys.readouterr().out
    assert "tracker alone vs chain per frame" in text and "chain (gamma+cgd)" in text
    p = json.loads(out.read_text())["per_frame"]
    assert set(p["parts"]) == {"tracker alone", "chain (gamma+cgd)"}
    assert p["ratio"]["frame_cpu"] > 0 and p["parts"]["chain (gamma+cgd)"]["fps_2_projected"] > 0

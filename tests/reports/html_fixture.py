"""A tiny benchmark with textured first frames and three runs (one with a recorded chain) for the HTML
report tests: ``t``, ``t+gamma`` (manifest: identity tracker + gamma enhancer) and ``u``."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
from nighttrack.benchmarks import load_benchmark, write_results

from tests.benchmarks.helpers import make_data_seq

SEQUENCES = {"a": 6, "b": 9, "c": 4}
ATTRIBUTES = {"a": "1,0,0,0,1", "b": "0,1,0,0,1", "c": "0,0,0,0,0"}
CHAIN = {"tracker": "identity", "enhancer": "gamma", "denoiser": "none", "search_stages": ["gamma"]}


def textured(seed: int, shape=(96, 128)) -> np.ndarray:
    """A dark BGR frame with a bright square (so that crops and stages show something)."""
    rng = np.random.default_rng(seed)
    img = (rng.random((*shape, 3)) * 40).astype(np.uint8)
    img[20:50, 30:70] = (40, 90, 140)
    return img


def build(tmp_path: Path):
    """(benchmark, results root)."""
    root = tmp_path / "UAVDark135"
    gts = make_data_seq(root, SEQUENCES, attributes=ATTRIBUTES)
    for k, name in enumerate(SEQUENCES):
        cv2.imwrite(str(root / "data_seq" / name / "00001.jpg"), textured(k))
    bench = load_benchmark(root)
    results = tmp_path / "results"
    for run, shift in (("t", [1.0, -2.0, 0.5, 3.0]), ("t+gamma", [0.5, 0.5, 0.0, 1.0]), ("u", [6, 4, 2, 2])):
        for s in bench:
            write_results(results, bench.name, run, s.name, gts[s.name] + shift, times=np.full(len(s), 0.01))
    (results / bench.name / "t+gamma" / "manifest.json").write_text(json.dumps({"chain": CHAIN}))
    return bench, results

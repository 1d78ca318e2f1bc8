"""Generate a SynthDark night tracking benchmark in UAVDark135 layout A, with its daylight copy.

Layout written by :func:`generate_benchmark`::

    OUT/data_seq/<seq>/00001.jpg ...   night frames (noisy camera output, JPEG)
    OUT/anno/<seq>.txt                 one "x,y,w,h" line per frame; "NaN,NaN,NaN,NaN" when hidden
    OUT/anno/att/<seq>.txt             "VC,FM,LR,OCC,IV" flags as one line of 0/1, comma separated
    OUT/attribute_names.txt            "VC,FM,LR,OCC,IV" (the flag order; also in OUT/day/)
    OUT/day/data_seq/<seq>/00001.jpg   the same frames in daylight (oracle experiments)
    OUT/day/anno/...                   the same annotation and attribute files
    OUT/synthdark.json                 manifest: preset, seed, and per sequence its light level,
                                       camera/noise parameters, attributes and the statistics behind them

Sequence ``k`` depends only on ``(seed, k)``: any number of workers writes byte-identical files. The
folder appears complete or not at all (written beside ``OUT``, then renamed).
"""

from __future__ import annotations

import logging
import math
import os
import shutil
from pathlib import Path
from typing import Any

import numpy as np

from nighttrack.errors import DataFormatError, InputContractError, UnknownNameError
from nighttrack.executors import fork_map
from nighttrack.io import atomic_dir, atomic_write_json, make_temp_dir
from nighttrack.logs import PERSON
from nighttrack.paths import check_output_dir, check_replaceable

from .attributes import ATTRIBUTES, attribute_flags, ground_truth, sequence_statistics
from .cache import GENERATOR_VERSION, MANIFEST, remove_leftovers, summarise, verify_benchmark_cache
from .camera import CLEAN_TARGETS, CameraModel, add_noise, encode_jpeg
from .noise_params import sample_camera_params
from .plan import SequencePlan, plan_sequence
from .presets import Preset, attribute_rules, brightness_range, load_preset, preset_names
from .render import Renderer

__all__ = [
    "attribute_rules",
    "brightness_range",
    "default_benchmark",
    "generate_benchmark",
    "load_preset",
    "preset_names",
    "render_sequence",
]

log = logging.getLogger(__name__)

#: Attempts to draw a sequence whose first frame shows the whole target unoccluded.
_PLAN_ATTEMPTS = 20


def _plan(rng: np.random.Generator, k: int, preset: Preset, frames: int, light: float) -> SequencePlan:
    """A plan whose first frame shows the whole target, unoccluded and inside the frame."""
    for _ in range(_PLAN_ATTEMPTS):
        plan = plan_sequence(rng, f"seq{k + 1}", preset, frames, light)
        first = Renderer(plan).render(0).target
        w, h = plan.size
        if first.box and first.occluded == 0:
            x, y, bw, bh = first.box
            if x > 0 and y > 0 and x + bw < w and y + bh < h:  # whole target, clear of the border
                return plan
    raise DataFormatError(f"sequence {k + 1}: no plan with a visible first frame in {_PLAN_ATTEMPTS} tries")


def _encode(image: np.ndarray, quality: int) -> bytes:
    return encode_jpeg(image, quality).tobytes()


def _format_gt(gt: np.ndarray) -> str:
    rows = ["NaN,NaN,NaN,NaN" if np.isnan(r[0]) else ",".join(str(int(v)) for v in r) for r in gt]
    return "\n".join(rows) + "\n"


def render_sequence(
    seed: int, k: int, preset: Preset, frames: int | None, light: float | None
) -> tuple[SequencePlan, Any, Renderer]:
    """Plan sequence ``k`` of ``seed`` and sample its camera: (plan, camera params, renderer)."""
    rng = np.random.default_rng([int(seed), int(k)])
    # the light level and the length are always drawn, then overridden, so that the same seed gives the
    # same scene, motion and camera at any --light or --frames (light sweeps compare like with like)
    lo, hi = preset.light_range
    drawn_light = math.exp(rng.uniform(math.log(lo), math.log(hi)))
    drawn_frames = preset.frames
    if preset.frames_range:
        lo, hi = preset.frames_range
        if preset.frames_log_normal:
            mu, sigma = preset.frames_log_normal
            drawn_frames = int(np.clip(round(math.exp(rng.normal(mu, sigma))), lo, hi))
        else:
            drawn_frames = int(round(math.exp(rng.uniform(math.log(lo), math.log(hi)))))
    light = drawn_light if light is None else float(light)
    frames = drawn_frames if frames is None else int(frames)
    plan = _plan(rng, k, preset, frames, float(light))
    params = sample_camera_params(rng, float(light), shot_model=preset.shot_model)
    return plan, params, Renderer(plan)


def _write_sequence(job: tuple[Path, int, int, Preset, int | None, float | None]) -> dict[str, Any]:
    import torch

    torch.set_num_threads(1)  # the noise sampler; parallelism comes from the worker processes
    root, seed, k, preset, frames, light = job
    plan, params, renderer = render_sequence(seed, k, preset, frames, light)
    name = f"{plan.cls}{k + 1}"
    camera = CameraModel(params)
    noise_rng = np.random.default_rng([int(seed), int(k), 1])
    night_dir, day_dir = root / "data_seq" / name, root / "day" / "data_seq" / name
    night_dir.mkdir(parents=True)
    day_dir.mkdir(parents=True)
    quality = preset.jpeg_quality
    stats, means = [], []
    for t in range(plan.frames):
        frame = renderer.render(t)
        raw = camera.expose(camera.unprocess(frame.day), frame.light)
        night = camera.finish(camera.process(add_noise(raw, params, noise_rng)))
        means.append(float(night.mean()))
        (night_dir / f"{t + 1:05d}.jpg").write_bytes(_encode(night, quality))
        (day_dir / f"{t + 1:05d}.jpg").write_bytes(_encode(frame.day, quality))
        stats.append(frame.target)
    rules = attribute_rules()
    gt = ground_truth(stats, rules["nan_visible_fraction"])
    summary = sequence_statistics(stats, gt)
    flags = attribute_flags(summary, plan.size, rules)
    for base in (root, root / "day"):
        (base / "anno" / "att").mkdir(parents=True, exist_ok=True)
        (base / "anno" / f"{name}.txt").write_text(_format_gt(gt))
        (base / "anno" / "att" / f"{name}.txt").write_text(
            ",".join(str(int(flags[a])) for a in ATTRIBUTES) + "\n"
        )
    on = [a for a in ATTRIBUTES if flags[a]]
    log.info(
        "%s: %d frames, light %.4f, attributes %s", name, plan.frames, plan.light, ",".join(on) or "none"
    )
    return {
        "name": name,
        "index": k,
        "class": plan.cls,
        "frames": plan.frames,
        "light": plan.light,
        "camera": params.to_dict(),
        "attributes": flags,
        "attempted": plan.attempted,
        "statistics": summary.to_dict(),
        "mean_brightness": float(np.mean(means)),
        "distractors": len(plan.distractors),
        "occluders": len(plan.occluders),
    }


def generate_benchmark(
    out: Path,
    preset: str = "mini",
    sequences: int | None = None,
    frames: int | None = None,
    light: float | None = None,
    seed: int = 0,
    workers: int = 1,
    overwrite: bool = False,
    size: tuple[int, int] | None = None,
    shot_model: str | None = None,
) -> Path:
    """Render a SynthDark benchmark into ``out`` (see the module docstring for the layout).

    Args:
        out: output folder; must not exist or be empty unless ``overwrite``.
        preset: ``mini`` (12 x 150 frames of 640 x 360) or ``full`` (UAVDark135's scale).
        sequences, frames: override the preset's counts.
        light: one light level for every sequence (fraction of daylight, (0, 1]); default drawn per sequence.
        seed: the random seed; the same seed gives byte-identical files.
        workers: processes (one sequence at a time each).
        size: (width, height) overriding the preset's frame size (even numbers).
        shot_model: ``poisson`` or ``gaussian`` overriding the preset's shot-noise sampler.

    Returns:
        ``out``.
    """
    out = Path(out)
    cfg = load_preset(preset)
    if size is not None:
        cfg = cfg.replace(size=(int(size[0]), int(size[1])))
    if shot_model is not None:
        if shot_model not in ("poisson", "gaussian"):
            raise UnknownNameError("shot-noise model", shot_model, ("poisson", "gaussian"))
        cfg = cfg.replace(shot_model=shot_model)
    n_seq = int(sequences if sequences is not None else cfg.sequences)
    if n_seq < 1 or (frames is not None and frames < 2):
        raise InputContractError(f"sequences >= 1 and frames >= 2 expected, got {n_seq} and {frames}")
    if light is not None and not 0.0 < light <= 1.0:
        raise InputContractError(f"--light: expected a fraction of daylight in (0, 1], got {light}")
    check_output_dir(out)
    if out.exists() and any(out.iterdir()):
        if not overwrite:
            raise InputContractError(f"{out}: exists and is not empty; choose another --out or pass --force")
        check_replaceable(out, MANIFEST, BENCHMARK_ENTRIES)
    out.parent.mkdir(parents=True, exist_ok=True)
    with atomic_dir(out) as tmp:
        jobs = [(tmp, seed, k, cfg, frames, light) for k in range(n_seq)]
        records = fork_map(_write_sequence, jobs, workers)
        manifest = {
            "generator": "nighttrack.synthdark.generate_benchmark",
            "version": GENERATOR_VERSION,
            "preset": preset,
            "seed": seed,
            "size": list(cfg.size),
            "light": light,
            "shot_model": cfg.shot_model,
            "preset_values": cfg.to_dict(),
            "attribute_names": list(ATTRIBUTES),
            "ground_truth": "axis-aligned box of the visible target mask; NaN row when less than "
            f"{attribute_rules()['nan_visible_fraction']:g} of the target's projected area is visible",
            "sequences": records,
        }
        for base in (tmp, tmp / "day"):  # flag names for readers of the night and the day folder alike
            (base / "attribute_names.txt").write_text(",".join(ATTRIBUTES) + "\n")
        atomic_write_json(tmp / MANIFEST, manifest)
    log.info("SynthDark %s: %d sequences written to %s", preset, n_seq, out)
    return out


#: What a SynthDark benchmark folder holds at its top level (besides its manifest): ``--force`` replaces
#: only a folder holding nothing else.
BENCHMARK_ENTRIES = ("data_seq", "anno", "day", "attribute_names.txt", "clean", "clean-camera")
#: Folder of the noise-free copy written by :func:`write_clean_copy` per target, and the ``exposure``
#: copy's JPEG quality (near lossless: the copy stands for a perfect denoiser's output, which the night
#: frames' coding would blur again; the ``camera`` copy is stored as the night frames are).
CLEAN_DIRS = dict(zip(CLEAN_TARGETS, ("clean", "clean-camera"), strict=True))
CLEAN_QUALITY = 98


def _write_clean_sequence(job: tuple[Path, int, int, Preset, int, float | None, str, str]) -> str:
    import torch

    torch.set_num_threads(1)
    root, seed, k, preset, frames, light, name, target = job
    plan, params, renderer = render_sequence(seed, k, preset, frames, light)
    if f"{plan.cls}{k + 1}" != name:
        raise DataFormatError(f"sequence {k + 1} is {name} in the manifest; this generator plans another")
    camera = CameraModel(params)
    # the night frames' own noise stream (as in _write_sequence), so that the camera target's filters
    # see the very noise the stored frame had
    noise_rng = np.random.default_rng([int(seed), int(k), 1])
    out = root / "data_seq" / name
    out.mkdir(parents=True)
    for t in range(plan.frames):
        frame = renderer.render(t)
        raw = camera.expose(camera.unprocess(frame.day), frame.light)
        if target == "camera":
            noisy = camera.process(add_noise(raw, params, noise_rng))
            clean = camera.finish(camera.process(raw), noise_from=noisy)
            quality = preset.jpeg_quality
        else:
            clean, quality = camera.finish(camera.process(raw), noisy=False), CLEAN_QUALITY
        (out / f"{t + 1:05d}.jpg").write_bytes(_encode(clean, quality))
    return name


def write_clean_copy(root: str | os.PathLike, workers: int = 1, target: str = "exposure") -> Path:
    """Add a noise-free night copy to a SynthDark benchmark (an oracle experiment).

    ``target="exposure"`` writes ``<root>/clean/``: each frame is the same night exposure as in
    ``<root>/data_seq`` without the sensor noise, sharpened by the camera but without its noise
    reduction or block coding (what the default CGD training pairs use as the clean side), stored at JPEG
    quality 98. ``target="camera"`` writes ``<root>/clean-camera/``: the same exposure through the camera
    exactly as the stored frame went (noise reduction as strong as that frame's own noise asked for,
    the same block coding, stored at the benchmark's JPEG quality): only the noise is gone, the part a
    denoiser can remove. The annotations and attribute files are copied. Running the chain on a copy
    bounds what a denoiser trained towards that target can give. Re-renders every frame from the
    manifest (seed, preset, per sequence its length and light), about the benchmark's generation time.

    Args:
        root: a SynthDark benchmark folder (with ``synthdark.json``).
        workers: processes (one sequence at a time each).
        target: one of :data:`~.camera.CLEAN_TARGETS` (``exposure`` or ``camera``).

    Returns:
        the copy's folder (written beside, then renamed: complete or absent).
    """
    if target not in CLEAN_DIRS:
        raise UnknownNameError("clean target", target, CLEAN_TARGETS)
    import json

    root = Path(root)
    try:
        manifest = json.loads((root / MANIFEST).read_text())
        cfg = load_preset(manifest["preset"]).replace(
            size=tuple(int(v) for v in manifest["size"]), shot_model=manifest["shot_model"]
        )
        jobs_of = [(int(manifest["seed"]), r["index"], r["frames"], r["name"]) for r in manifest["sequences"]]
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise DataFormatError(f"{root / MANIFEST}: not a SynthDark manifest ({exc})") from None
    out = root / CLEAN_DIRS[target]
    if out.exists():
        raise InputContractError(f"{out}: exists already")
    with atomic_dir(out) as tmp:
        light = manifest.get("light")
        jobs = [(tmp, seed, k, cfg, frames, light, name, target) for seed, k, frames, name in jobs_of]
        fork_map(_write_clean_sequence, jobs, workers)
        shutil.copytree(root / "anno", tmp / "anno")
        shutil.copy2(root / "attribute_names.txt", tmp / "attribute_names.txt")
    return out


def _cache_problems(path: Path) -> list[str]:
    # the manifest, the generator version, every file, leftovers
    return verify_benchmark_cache(path, preset="mini", seed=0)


def _cache_valid(path: Path) -> bool:
    return not _cache_problems(path)


def default_benchmark(cache_dir: str | os.PathLike | None = None) -> Path:
    """The ``mini`` preset (seed 0) in ``<cache_dir or $NIGHTTRACK_HOME/benchmarks>/synthdark-mini``.

    Generated on first use (well under a minute of two idle cores) and reused afterwards; a cache written
    by another generator version is rebuilt. Processes racing for it take turns on a lock file beside it,
    so it is generated once; the folder appears complete or not at all.
    """
    from nighttrack.weights import nighttrack_home

    base = Path(cache_dir) if cache_dir is not None else nighttrack_home() / "benchmarks"
    path = base / "synthdark-mini"
    if _cache_valid(path):
        return path
    base.mkdir(parents=True, exist_ok=True)
    with open(base / ".synthdark-mini.lock", "w") as lock:
        try:
            import fcntl

            fcntl.flock(lock, fcntl.LOCK_EX)  # held by a process generating it: wait for that one
        except ImportError:  # pragma: no cover - not POSIX: no lock, the rename below still protects
            pass
        remove_leftovers(path)  # we hold the lock: no generation of it is running
        problems = _cache_problems(path)
        if not problems:
            return path
        first = "" if path.exists() else " (first use)"
        if path.exists():
            log.warning(
                "cached SynthDark benchmark outdated or damaged (%s); regenerating", summarise(problems)
            )
        log.info("generating the SynthDark mini benchmark into %s%s", path, first, extra=PERSON)
        tmp = make_temp_dir(base, prefix=".synthdark-mini.")
        try:
            generate_benchmark(tmp / "synthdark-mini", "mini", seed=0, workers=min(2, os.cpu_count() or 1))
            if path.exists():
                shutil.rmtree(path)
            os.replace(tmp / "synthdark-mini", path)
        finally:
            shutil.rmtree(tmp, ignore_errors=True)
        problems = _cache_problems(path)
        if problems:
            raise DataFormatError(
                f"{path}: regenerated SynthDark benchmark still has problems ({summarise(problems)}); "
                "delete the folder and rerun"
            )
    return path


def sample_benchmark(root: Path) -> Path:
    """A tiny SynthDark benchmark (2 sequences of 3 frames, 64 x 48 px) in ``<root>/synthdark-sample``.

    The sample of the ``synthdark`` row of the benchmark-format table (``nighttrack.benchmarks.FORMATS``),
    read by the generated format tests.
    """
    return generate_benchmark(Path(root) / "synthdark-sample", sequences=2, frames=3, size=(64, 48))

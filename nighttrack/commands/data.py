"""``nighttrack data synth-benchmark|synth-clean-copy|synth-pairs|chain-pairs|dark-images|realism``:
generate SynthDark night sequences (and their noise-free copy) or training pairs, cut the chain's
training sets from them, write dark/day crops of photographs, or measure how much folders of frames look
like real night footage."""

from __future__ import annotations

import argparse

HELP = "SynthDark data: generate a night benchmark or noisy/clean training pairs, or measure realism"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    sub = parser.add_subparsers(dest="data_command", metavar="WHAT", required=True)
    b = sub.add_parser(
        "synth-benchmark",
        help="a SynthDark night tracking benchmark (UAVDark135 layout A, day copy, manifest)",
        description="Render night UAV-like sequences with known light level and noise.",
    )
    b.add_argument("--out", required=True, help="output folder (must not exist or be empty)")
    b.add_argument("--preset", default="mini", help="generation preset: mini (default) or full")
    b.add_argument("--sequences", type=int, default=None, help="number of sequences (default: the preset's)")
    b.add_argument("--frames", type=int, default=None, help="frames per sequence (default: the preset's)")
    b.add_argument(
        "--light",
        type=float,
        default=None,
        help="light level as a fraction of daylight, e.g. 0.02 (default: drawn)",
    )
    b.add_argument(
        "--size", default=None, help="frame size WIDTHxHEIGHT, e.g. 320x180 (default: the preset's)"
    )
    b.add_argument("--seed", type=int, default=0, help="random seed (same seed, byte-identical output)")
    b.add_argument(
        "--shot-model",
        choices=["poisson", "gaussian"],
        default=None,
        help="shot-noise sampler: exact Poisson or its same-variance Gaussian (default: the preset's)",
    )
    b.add_argument("--workers", type=int, default=1, help="parallel processes (one sequence each)")
    b.add_argument(
        "--force", action="store_true", help="replace an --out benchmark this command wrote (synthdark.json)"
    )
    b.set_defaults(_data_run=_run_benchmark)
    c = sub.add_parser(
        "synth-clean-copy",
        help="a benchmark's noise-free night copy in <benchmark>/clean (a perfect denoiser's oracle)",
        description="Re-render a SynthDark benchmark's night frames without sensor noise into "
        "<benchmark>/clean (the same exposures, sharpened, no noise reduction or coding; JPEG quality 98) "
        "or, with --target camera, into <benchmark>/clean-camera (the stored frames' own noise reduction, "
        "coding and JPEG quality, only the noise gone); annotations copied. Evaluate a chain on it to bound "
        "what any denoiser can give.",
    )
    c.add_argument("benchmark", help="a SynthDark benchmark folder (with synthdark.json)")
    c.add_argument(
        "--target",
        default="exposure",
        choices=["exposure", "camera"],
        help="exposure (default, into clean/) or camera (into clean-camera/): see the description",
    )
    c.add_argument("--workers", type=int, default=1, help="parallel processes (one sequence each)")
    c.set_defaults(_data_run=_run_clean_copy)
    p = sub.add_parser(
        "synth-pairs",
        help="noisy/clean crops in Restormer's input_crops/target_crops layout, with a val split",
        description="Write noisy/clean training crops for denoisers (CGDenoiser's training layout).",
    )
    p.add_argument("--out", required=True, help="output folder (must not exist or be empty)")
    p.add_argument("--count", type=int, required=True, help="number of pairs (train + val)")
    p.add_argument("--size", type=int, default=256, help="crop side in pixels (default 256)")
    p.add_argument(
        "--mode",
        default="sidd",
        choices=["sidd", "enhanced", "scene"],
        help="sidd: normally exposed noisy/clean; enhanced: dark frames brightened by a known curve; "
        "scene: search regions of rendered night scenes (as stored) and their noise-free exposure",
    )
    p.add_argument(
        "--clean-target",
        default="exposure",
        choices=["exposure", "camera"],
        help="scene mode: the clean side; exposure (default): the noise-free exposure, sharpened only; "
        "camera: the same exposure through the camera's noise reduction and coding as the noisy frame got",
    )
    p.add_argument("--seed", type=int, default=0, help="random seed")
    p.add_argument("--val-fraction", type=float, default=0.1, help="fraction of pairs in val/ (default 0.1)")
    p.add_argument("--workers", type=int, default=1, help="parallel processes")
    p.add_argument(
        "--force", action="store_true", help="replace an --out folder this command wrote (pairs.json)"
    )
    p.set_defaults(_data_run=_run_pairs)
    k = sub.add_parser(
        "chain-pairs",
        help="the chain's training sets cut from SynthDark: enhancer images, enhancer pairs, CGD pairs",
        description=(
            "enhancer-images: every --stride-th night frame of a SynthDark benchmark (zero-reference "
            "training: nighttrack train enhancer dce --images OUT); enhancer-pairs: night/day frame pairs "
            "dark/NAME.png + day/NAME.png, --size wide (nighttrack enhance-eval --pairs OUT); cgd-pairs: an "
            "enhancer applied to both crops of a scene pairs folder (nighttrack data synth-pairs --mode "
            "scene), optionally halved by 2 x 2 averaging, in the crop layout nighttrack train denoiser "
            "reads: the pairs the chain's denoiser sees."
        ),
    )
    k.add_argument("what", choices=["enhancer-images", "enhancer-pairs", "cgd-pairs"], help="which set")
    k.add_argument(
        "--benchmark", required=True, help="SynthDark benchmark folder (cgd-pairs: a scene pairs folder)"
    )
    k.add_argument("--out", required=True, help="output folder (must not exist or be empty)")
    k.add_argument("--stride", type=int, default=8, help="images/pairs: every N-th frame (default 8)")
    k.add_argument("--size", type=int, default=320, help="enhancer-pairs: width in pixels (0: as stored)")
    k.add_argument("--enhancer", default="dce", help="cgd-pairs: the enhancer applied to both crops")
    k.add_argument("--enhancer-weights", default=None, help="cgd-pairs: its weights (default: bundled)")
    k.add_argument("--half", action="store_true", help="cgd-pairs: halve the enhanced crops (2 x 2 mean)")
    k.set_defaults(_data_run=_run_chain_pairs)
    d = sub.add_parser(
        "dark-images",
        help="dark/day crops of scikit-image's photographs (enhancer training or enhance-eval pairs)",
        description="Write random crops of the photographs shipped with scikit-image as day/NAME.png and "
        "a darkened copy as dark/NAME.png: a simple exposure-and-noise model, or SynthDark's camera model "
        "(--simulator synthdark). train and val use different photographs.",
    )
    d.add_argument("--out", required=True, help="output folder (dark/ and day/ are created)")
    d.add_argument("--split", choices=["train", "val"], default="train", help="photographs (default train)")
    d.add_argument("--crops", type=int, default=8, help="crops per photograph (default 8)")
    d.add_argument("--size", type=int, default=256, help="crop side in pixels (default 256)")
    d.add_argument("--seed", type=int, default=0, help="seed of crops and darkening (default 0)")
    d.add_argument("--simulator", choices=["simple", "synthdark"], default="simple", help="darkening model")
    d.set_defaults(_data_run=_run_dark_images)
    r = sub.add_parser(
        "realism",
        help="realism statistics of folders of frames (luminance, noise, blockiness, colour cast)",
        description=(
            "Measure per frame luminance, noise sigma and its signal dependence, JPEG blockiness, "
            "chroma/luma noise and colour cast, and print median [p10, p90] over frames per folder. "
            "A folder holds frames directly or is a benchmark root with data_seq/<sequence>/."
        ),
    )
    r.add_argument("dirs", nargs="+", metavar="DIR", help="folders of frames or benchmark roots")
    r.add_argument(
        "--max-frames", type=int, default=None, help="frames per folder, spread evenly (default: all)"
    )
    r.add_argument("--stride", type=int, default=1, help="every N-th frame of each sequence (default 1)")
    r.add_argument(
        "--resize", default=None, help="also measure at WIDTHxHEIGHT, e.g. 640x360 (INTER_AREA resize)"
    )
    r.add_argument(
        "--reference",
        default=None,
        metavar="DIR",
        help="real frames: mark each statistic inside/outside their p10-p90 range",
    )
    r.add_argument("--json", default=None, metavar="FILE", help="also write the report as JSON")
    r.set_defaults(_data_run=_run_realism)


def _parse_size(text: str, option: str) -> tuple[int, int]:
    """``"WIDTHxHEIGHT"`` as (width, height); InputContractError naming ``option`` otherwise."""
    from nighttrack.errors import InputContractError

    try:
        width, height = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise InputContractError(f"{option}: expected WIDTHxHEIGHT such as 640x360, got {text!r}") from None
    return width, height


def _run_benchmark(args: argparse.Namespace) -> int:
    import time
    from pathlib import Path

    from nighttrack.errors import InputContractError
    from nighttrack.synthdark import generate_benchmark

    size = None
    if args.size:
        width, height = _parse_size(args.size, "--size")
        if width < 16 or height < 16 or width % 2 or height % 2:
            raise InputContractError(f"--size: expected even sides of at least 16 pixels, got {args.size!r}")
        size = (width, height)
    start = time.perf_counter()
    out = generate_benchmark(
        Path(args.out),
        preset=args.preset,
        sequences=args.sequences,
        frames=args.frames,
        light=args.light,
        seed=args.seed,
        workers=args.workers,
        overwrite=args.force,
        shot_model=args.shot_model,
        size=size,
    )
    print(f"SynthDark benchmark written to {out} in {time.perf_counter() - start:.1f} s")
    return 0


def _run_clean_copy(args: argparse.Namespace) -> int:
    import time

    from nighttrack.synthdark.generate import write_clean_copy

    start = time.perf_counter()
    out = write_clean_copy(args.benchmark, workers=args.workers, target=args.target)
    print(f"noise-free copy written to {out} in {time.perf_counter() - start:.1f} s")
    return 0


def _run_pairs(args: argparse.Namespace) -> int:
    import time
    from pathlib import Path

    from nighttrack.synthdark import generate_pairs

    start = time.perf_counter()
    out = generate_pairs(
        Path(args.out),
        args.count,
        size=args.size,
        mode=args.mode,
        seed=args.seed,
        val_fraction=args.val_fraction,
        workers=args.workers,
        overwrite=args.force,
        clean_target=args.clean_target,
    )
    print(f"{args.count} {args.mode} pairs written to {out} in {time.perf_counter() - start:.1f} s")
    return 0


def _check_new_output(out) -> None:
    """``out`` must not exist or be an empty folder (a user's files are never overwritten)."""
    from pathlib import Path

    from nighttrack.errors import InputContractError

    out = Path(out)
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        raise InputContractError(f"--out {out}: exists and is not an empty folder; choose a new one")


#: Written last into a ``data chain-pairs`` output folder: the set is complete.
CHAIN_PAIRS_MANIFEST = "chain-pairs.json"


def cgd_pairs(src, out, enhancer: str, weights: str | None = None, half: bool = False) -> int:
    """Enhance both crops of every pair of the scene pairs folder ``src`` (train and val) into ``out``
    (``<split>/input_crops``, ``<split>/target_crops``; PNG, BGR), halved by 2 x 2 averaging if ``half``;
    returns the number of pairs."""
    from pathlib import Path

    import cv2
    import torch

    from nighttrack.enhancers import build_enhancer
    from nighttrack.io import atomic_write_bytes, read_image
    from nighttrack.stage import bgr_to_tensor, tensor_to_bgr
    from nighttrack.synthdark import read_pairs

    stage = build_enhancer(enhancer, weights=weights).eval()
    out = Path(out)
    n = 0
    for split in ("train", "val"):
        for noisy_path, clean_path in read_pairs(src, split):
            for sub, path in (("input_crops", noisy_path), ("target_crops", clean_path)):
                with torch.inference_mode():
                    y = stage(bgr_to_tensor(read_image(path)))
                    if half:
                        y = torch.nn.functional.avg_pool2d(y, 2)
                ok, buf = cv2.imencode(".png", tensor_to_bgr(y))
                atomic_write_bytes(out / split / sub / Path(path).with_suffix(".png").name, buf.tobytes())
            n += 1
    return n


def _run_chain_pairs(args: argparse.Namespace) -> int:
    from pathlib import Path

    import torch

    from nighttrack.io import atomic_write_json
    from nighttrack.synthdark.chain_sets import enhancer_images, enhancer_pairs

    _check_new_output(args.out)
    if args.what == "cgd-pairs":
        torch.set_num_threads(1)
        n = cgd_pairs(args.benchmark, args.out, args.enhancer, args.enhancer_weights, args.half)
        unit = "pairs"
    elif args.what == "enhancer-images":
        n, unit = enhancer_images(args.benchmark, args.out, args.stride), "images"
    else:
        n, unit = enhancer_pairs(args.benchmark, args.out, args.stride, args.size), "pairs"
    record = {k: getattr(args, k) for k in ("what", "benchmark", "stride", "size", "enhancer",
                                            "enhancer_weights", "half")}  # fmt: skip
    atomic_write_json(Path(args.out) / CHAIN_PAIRS_MANIFEST, {**record, "count": n})  # written last: complete
    print(f"{args.out}: {n} {unit}")
    return 0


def _run_dark_images(args: argparse.Namespace) -> int:
    import torch

    from nighttrack.enhancers.darkdata import make_dark_set
    from nighttrack.errors import InputContractError

    if args.crops < 1 or args.size < 16:
        raise InputContractError(f"--crops {args.crops} --size {args.size}: expected >= 1 crops of >= 16 px")
    _check_new_output(args.out)
    torch.set_num_threads(1)
    simulator = args.simulator
    if simulator == "synthdark":  # the app wires the two plug-ins; the enhancers do not import SynthDark
        from nighttrack.synthdark import simulate_night as simulator
    out = make_dark_set(args.out, args.split, args.crops, args.size, args.seed, simulator)
    print(f"{args.split} dark/day crops written to {out}")
    return 0


def _run_realism(args: argparse.Namespace) -> int:
    import time

    from nighttrack.benchmarks.realism import NOISE_TILE, folder_stats, realism_json, realism_table
    from nighttrack.errors import InputContractError
    from nighttrack.io import atomic_write_json

    size = None
    if args.resize:
        size = _parse_size(args.resize, "--resize")
        if min(size) < NOISE_TILE:
            raise InputContractError(
                f"--resize: expected sides of at least {NOISE_TILE} pixels, got {args.resize!r}"
            )
    if args.max_frames is not None and args.max_frames < 1:
        raise InputContractError(f"--max-frames: expected an integer >= 1, got {args.max_frames}")
    if args.stride < 1:
        raise InputContractError(f"--stride: expected an integer >= 1, got {args.stride}")
    start = time.perf_counter()

    def measure(folder: str):
        return folder_stats(folder, max_frames=args.max_frames, stride=args.stride, resize=size)

    summaries = [measure(d) for d in args.dirs]
    reference = measure(args.reference) if args.reference else None
    print(realism_table(summaries, reference))
    if args.json:
        atomic_write_json(args.json, realism_json(summaries, reference))
        print(f"JSON written to {args.json}")
    frames = sum(s.frames for s in summaries) + (reference.frames if reference else 0)
    print(f"{frames} frames measured in {time.perf_counter() - start:.1f} s")
    return 0


def run(args: argparse.Namespace) -> int:
    return int(args._data_run(args) or 0)

"""``nighttrack figure rainbow|cle|denoisers|heatmap`` on a tiny SynthDark benchmark and fake results."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from nighttrack.benchmarks import evaluate_tracker, load_benchmark, write_results

from nighttrack.cli import main
from nighttrack.commands.figure import find_runs, identify, read_bench
from nighttrack.errors import DataFormatError
from nighttrack.reports.compare import gain_percent
from nighttrack.reports.figures import CLESeries, RunScore, cle_figure, lost_frames, rainbow_arrows, spans

pytest.importorskip("nighttrack.synthdark")

#: Pixel offsets of each fake run's boxes from the ground truth (grows over the frames: scores differ).
SHIFTS = {"trk-a": 12.0, "trk-a+dce": 5.0, "trk-a+dce+cgd": 3.0, "trk-a+gamma": 8.0}


@pytest.fixture(scope="module")
def bench(tmp_path_factory) -> Path:
    from nighttrack.synthdark import generate_benchmark

    out = tmp_path_factory.mktemp("sd") / "sd-tiny"
    return generate_benchmark(out, sequences=2, frames=8, size=(160, 90), seed=3)


def _write_run(root: Path, bench: Path, name: str, shift: float, chain: dict | None = None) -> None:
    b = load_benchmark(bench)
    for k, seq in enumerate(b.sequences):
        boxes = seq.groundtruth.copy()
        boxes[1:, 0] += shift * np.arange(1, len(boxes)) * 1.5 + k  # drifts right, frame 0 is the GT
        write_results(root, b.name, name, seq.name, boxes, np.full(len(boxes), 0.01))
    if chain is not None:
        (root / b.name / name / "manifest.json").write_text(json.dumps({"chain": chain}))


def _chain(**fields) -> dict:
    base = {"tracker": "siamrpnpp", "variant": "alex", "enhancer": "none", "denoiser": "none",
            "tracker_weights": None, "enhancer_weights": None, "denoiser_weights": None,
            "tracker_options": {}, "enhancer_options": {}, "denoiser_options": {}, "preset": None,
            "order": "paper", "channel_order": "rgb", "precision": "fp32", "backend": "torch"}  # fmt: skip
    base.update(fields)
    base["run_name"] = "+".join(
        [f"{base['tracker']}-{base['variant']}"]
        + [s for s in (base["enhancer"], base["denoiser"]) if s != "none"]
    )
    return base


@pytest.fixture(scope="module")
def results(bench, tmp_path_factory) -> tuple[Path, Path]:
    """Two results roots: ``a`` named runs without manifests, ``b`` runs whose manifests say what they are
    (folder names that do not say it: ``base``, ``q1``, ``q4``, ``sct-only``)."""
    root = tmp_path_factory.mktemp("res")
    a, b = root / "a", root / "b"
    for name, shift in SHIFTS.items():
        _write_run(a, bench, name, shift)
    _write_run(b, bench, "base", 6.0, _chain(enhancer="dce"))
    _write_run(
        b, bench, "q1", 3.5, _chain(enhancer="dce", denoiser="cgd", denoiser_weights="w/q1.safetensors")
    )
    _write_run(
        b, bench, "q4", 4.5, _chain(enhancer="dce", denoiser="cgd", denoiser_weights="w/q4.safetensors")
    )
    _write_run(b, bench, "sct-only", 7.0, _chain(enhancer="sct", enhancer_options={"official": True}))
    _write_run(b, bench, "trk-a+dce", 4.5)  # the same folder name as in root a: labels tell them apart
    return a, b


def _cli(capsys, *argv):
    rc = main(["figure", *map(str, argv)])
    out, err = capsys.readouterr()
    return rc, out, err


def test_identify_from_names_and_manifests():
    assert identify("siamrpnpp-alex+dce+cgd_bf16", None)[1:] == (
        "siamrpnpp-alex", "dce", "cgd", "cgd", ("siamrpnpp-alex", "dce", "_bf16"))  # fmt: skip
    assert identify("siamcar-r50+cgd", None)[2:5] == ("none", "cgd", "cgd")
    assert identify("siamcar-r50+dce_official-order", None)[5] == ("siamcar-r50", "dce", "")
    run_name, tracker, enhancer, denoiser, den, key = identify(
        "q1",
        _chain(
            enhancer="dce",
            enhancer_options={"official": True},
            denoiser="cgd",
            denoiser_weights="/x/q1.safetensors",
            precision="bf16",
        ),  # fmt: skip
    )
    assert (run_name, tracker, den) == ("siamrpnpp-alex+dce+cgd", "siamrpnpp-alex", "cgd")
    assert enhancer == "dce (official=True)" and denoiser == "cgd [q1.safetensors]"
    assert key == ("siamrpnpp-alex", "dce (official=True)", "_bf16")


def test_rainbow_arrows_for_every_tracker_enhancer_pair(bench, results, tmp_path, capsys):
    a, b = results
    runs = find_runs([a, b], "sd-tiny")
    labels = [r.label for r in runs]
    assert "trk-a+dce @a" in labels and "trk-a+dce @b" in labels and "q1" in labels
    bm = load_benchmark(bench)
    scores = []
    for r in runs:
        ev = evaluate_tracker(bm, r.root, r.name)
        scores.append(RunScore(r.label, r.tracker, r.enhancer, r.denoiser, r.base_key, ev.precision_20,
                               ev.success_auc))  # fmt: skip
    arrows = {(x.base.label, x.run.label) for x in rainbow_arrows(scores)}
    # trk-a+dce+cgd's base is the first trk-a+dce found; q1 and q4 come from the manifest-named base;
    # the raw tracker, + gamma and the sct run have no with-denoiser run: no arrow
    assert arrows == {("trk-a+dce @a", "trk-a+dce+cgd"), ("base", "q1"), ("base", "q4")}

    out = tmp_path / "fig" / "rainbow.png"
    rc, text, err = _cli(capsys, "rainbow", "--results", a, b, "--benchmark", bench, "--out", out)
    assert rc == 0, err
    assert out.is_file() and out.with_suffix(".pdf").is_file()
    assert out.stat().st_size < 200_000
    for base, run in (("trk-a+dce", "trk-a+dce+cgd"), ("base", "q1")):
        e0, e1 = evaluate_tracker(bm, a if run.startswith("trk") else b, base), None
        e1 = evaluate_tracker(bm, a if run.startswith("trk") else b, run)
        dp = gain_percent(e0.precision_20, e1.precision_20)
        ds = gain_percent(e0.success_auc, e1.success_auc)
        assert dp != 0 and ds != 0
        assert f"P {dp:+.1f}% S {ds:+.1f}%" in text
    assert "3 without/with-denoiser pairs" in text


def test_rainbow_runs_filter_and_unknown_run(bench, results, tmp_path, capsys):
    a, b = results
    rc, text, _ = _cli(capsys, "rainbow", "--results", a, "--benchmark", bench, "--runs", "trk-a+dce",
                       "trk-a+dce+cgd", "--out", tmp_path / "r")  # fmt: skip
    assert rc == 0 and "2 runs" in text and "1 without/with-denoiser pairs" in text
    rc, _, err = _cli(capsys, "rainbow", "--results", a, "--benchmark", bench, "--runs", "trk-b", "--out",
                      tmp_path / "r")  # fmt: skip
    assert rc == 2 and "unknown run (--runs) 'trk-b'" in err and len(err.strip().splitlines()) == 1


def test_cle_series_equal_a_direct_computation(bench, results, tmp_path, capsys):
    a, _ = results
    bm = load_benchmark(bench)
    seq = bm.sequences[1]
    rc, text, err = _cli(capsys, "cle", "--results", a, "--benchmark", bench, "--sequence", seq.name,
                         "--lost-cle", "10", "--out", tmp_path / "cle")  # fmt: skip
    assert rc == 0, err and (tmp_path / "cle.png").is_file()
    from nighttrack.benchmarks import read_results

    from nighttrack.reports.figures import cle_series

    for name in SHIFTS:
        pred = read_results(a / bm.name / name / f"{seq.name}.txt")
        direct, lost = [], []
        for g, p in zip(seq.groundtruth, pred):
            gc = (g[0] + (g[2] - 1) / 2, g[1] + (g[3] - 1) / 2)
            pc = (p[0] + (p[2] - 1) / 2, p[1] + (p[3] - 1) / 2)
            d = float(np.hypot(gc[0] - pc[0], gc[1] - pc[1]))
            ix = max(0.0, min(g[0] + g[2], p[0] + p[2]) - max(g[0], p[0]))
            iy = max(0.0, min(g[1] + g[3], p[1] + p[3]) - max(g[1], p[1]))
            direct.append(d)
            lost.append(ix * iy == 0 or d > 10)
        np.testing.assert_allclose(cle_series(seq.groundtruth, pred), direct, atol=1e-9)
        assert lost_frames(seq.groundtruth, pred, 10.0).tolist() == lost
        assert f"lost {sum(lost)}/{len(lost)} frames" in text.split(name)[1].splitlines()[0]
    assert any("lost 0/" not in line for line in text.splitlines() if "lost" in line)


def test_cle_helpers():
    assert spans(np.array([0, 1, 1, 0, 1], bool)) == [(1, 2), (4, 4)] and spans(np.zeros(3, bool)) == []
    gt = np.array([[0, 0, 10, 10], [np.nan] * 4, [0, 0, 10, 10], [0, 0, 0, 5.0]])
    pred = np.array([[20, 0, 10, 10], [0, 0, 10, 10], [np.nan] * 4, [0, 0, 10, 10]])
    assert lost_frames(gt, pred).tolist() == [True, False, True, False]  # no GT box: never lost
    fig = cle_figure([CLESeries("x", np.array([1.0, 30.0, np.nan, 5.0]), np.array([0, 1, 0, 0], bool))], "s")
    assert len(fig.axes) == 2  # the curves and the lost band


def test_denoisers_from_bench_json_shapes(bench, results, tmp_path, capsys):
    a, b = results
    one = tmp_path / "bench.json"
    timings = {"dce": {"search_ms": 2.0}, "cgd": {"search_ms": 10.0}}
    one.write_text(json.dumps({"run_name": "trk-a+dce+cgd", "stages": timings}))
    rc, text, err = _cli(capsys, "denoisers", "--results", a, "--benchmark", bench, "--bench", one,
                         "--out", tmp_path / "speed")  # fmt: skip
    assert rc == 0, err
    ev = evaluate_tracker(load_benchmark(bench), a, "trk-a+dce+cgd")
    line = next(x for x in text.splitlines() if "ms/crop" in x)
    assert "10.000 ms/crop" in line and "100.0 fps" in line and f"P@20 {ev.precision_20:.3f}" in line
    assert "over trk-a+dce" in line and (tmp_path / "speed.pdf").is_file()
    # a bare stages object: matched by the denoiser's name; two cgd runs in root b are ambiguous
    flat = tmp_path / "flat.json"
    flat.write_text(json.dumps({"cgd": {"search_ms": 4.0}}))
    assert read_bench(flat) == [(None, {"cgd": 4.0})]
    rc, _, err = _cli(capsys, "denoisers", "--results", b, "--benchmark", bench, "--bench", flat)
    assert rc == 2 and "several runs (q1, q4)" in err and "--runs" in err
    rc, text, err = _cli(capsys, "denoisers", "--results", b, "--benchmark", bench, "--bench", flat,
                         "--runs", "base", "q4", "--out", tmp_path / "s2")  # fmt: skip
    assert rc == 0, err and "250.0 fps" in text
    listed = tmp_path / "list.json"
    listed.write_text(json.dumps([json.loads(one.read_text())] * 2))
    assert [e[0] for e in read_bench(listed)] == ["trk-a+dce+cgd"] * 2


@pytest.mark.parametrize(
    "content, match",
    [
        ("not json", "not JSON"),
        ("[]", "an empty list"),
        ('{"run_name": "x", "stages": {"cgd": 3}}', r"stages\['cgd'\]: no positive search_ms"),
        ('{"stages": {"cgd": {"search_ms": 3}}}', "without a run_name"),
        ('{"cgd": {"fps": 30}}', r"\['cgd'\]: no positive search_ms"),
        ("42", "top level"),
    ],
)
def test_bench_json_of_the_wrong_shape(tmp_path, content, match):
    path = tmp_path / "b.json"
    path.write_text(content)
    with pytest.raises(DataFormatError, match=match) as info:
        read_bench(path)
    assert str(path) in str(info.value) and "\n" not in str(info.value)


def test_bad_input_gives_one_line_errors(bench, results, tmp_path, capsys):
    a, _ = results
    seq = load_benchmark(bench).sequences[0].name
    cases = [
        (["rainbow", "--results", tmp_path / "nope", "--benchmark", bench], "nope: results folder not found"),
        (["cle", "--results", a, "--benchmark", bench, "--sequence", "nope"], "unknown sequence of sd-tiny"),
        (["denoisers", "--results", a, "--benchmark", bench, "--bench", tmp_path / "x.json"],
         "x.json: bench JSON not found (--bench)"),
        (["heatmap", "--benchmark", bench, "--sequence", seq, "--frame", "8", "--enhancer", "gamma"],
         f"--frame 8: sequence {seq} has frames 0..7"),
        (["heatmap", "--benchmark", bench, "--sequence", seq, "--frame", "0", "--enhancer", "gamma"],
         "--frame 0"),
        (["heatmap", "--benchmark", bench, "--sequence", seq, "--frame", "2"], "give --enhancer and/or"),
        (["cle", "--results", a, "--benchmark", bench, "--sequence", seq, "--dpi", "5"], "--dpi 5"),
    ]  # fmt: skip
    for argv, message in cases:
        rc, _, err = _cli(capsys, *argv, "--out", tmp_path / "bad")
        assert rc == 2, (argv, err)
        assert message in err and len(err.strip().splitlines()) == 1, err
    assert not (tmp_path / "bad.png").exists()


def test_heatmap_panels_and_the_response_changes_with_the_stage(bench, tmp_path, capsys):
    from nighttrack.commands.figure_heatmap import chains_of, track_panels
    from nighttrack.pipeline import RunSpec
    from nighttrack.reports.figures import heatmap_figure

    spec = RunSpec(tracker="siamrpnpp", variant="alex-narrow", enhancer="gamma", denoiser="bilateral")
    seq = load_benchmark(bench).sequences[0]
    chains = chains_of(spec)
    assert [t for t, _ in chains] == ["raw", "+ gamma", "+ gamma + bilateral"]
    tracked = [track_panels(s, seq, [1, 3], t) for t, s in chains]
    columns = [[panel for panel, _ in col] for col in tracked]
    from nighttrack.loop import run_sequence

    boxes, _ = run_sequence(chains[1][1].build_tracker(), seq)  # the panels' boxes are the OPE run's
    np.testing.assert_allclose([box for _, box in tracked[1]], boxes[[1, 3]], atol=1e-9)
    assert [len(c) for c in columns] == [2, 2, 2]
    for panels in columns:
        for p in panels:
            side = p.crop.shape[0]  # the tracker's search size (287 for alex-narrow)
            assert p.crop.shape == (side, side, 3) and p.response.shape == (side, side)
            assert np.nanmax(p.response) <= 1.0 and np.isnan(p.response).any()
    raw, enhanced, denoised = (c[0] for c in columns)
    assert not np.allclose(raw.response, enhanced.response, equal_nan=True)
    assert not np.allclose(enhanced.response, denoised.response, equal_nan=True)
    assert not np.array_equal(raw.crop, enhanced.crop)  # the crop shown is the one after the stages
    fig = heatmap_figure([[c[i] for c in columns] for i in range(2)], ["#1", "#3"])
    assert sum(1 for ax in fig.axes if ax.images) == 6

    out = tmp_path / "heat.png"
    rc, text, err = _cli(capsys, "heatmap", "--benchmark", bench, "--sequence", seq.name, "--frame", "1",
                         "--tracker", "siamrpnpp", "--variant", "alex-narrow", "--enhancer", "gamma",
                         "--out", out)  # fmt: skip
    assert rc == 0, err and out.is_file() and out.with_suffix(".pdf").is_file()
    assert text.count("frame     1: IoU") == 2  # raw and + gamma

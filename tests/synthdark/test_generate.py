"""The sequence generator: layout, annotation vs the rendered mask, attribute flags, determinism, reader."""

from __future__ import annotations

import copy
import json

import numpy as np
import pytest
from nighttrack.synthdark import generate as gen
from nighttrack.synthdark import presets as presets_mod
from nighttrack.synthdark.attributes import ATTRIBUTES, attribute_flags, sequence_statistics

from nighttrack.errors import InputContractError, UnknownNameError

SIZE = (160, 90)
FRAMES = 10


def _tiny(tmp_path, name="bench", **kw):
    args = dict(preset="mini", sequences=2, frames=FRAMES, seed=0, size=SIZE)
    args.update(kw)
    return gen.generate_benchmark(tmp_path / name, **args)


@pytest.fixture(scope="module")
def bench(tmp_path_factory):
    return _tiny(tmp_path_factory.mktemp("synthdark"))


def _read_gt(path):
    rows = [line.split(",") for line in path.read_text().splitlines()]
    return np.array([[float(v) for v in r] for r in rows])


def _iou(a, b):
    x0, y0 = max(a[0], b[0]), max(a[1], b[1])
    x1, y1 = min(a[0] + a[2], b[0] + b[2]), min(a[1] + a[3], b[1] + b[3])
    inter = max(0.0, x1 - x0) * max(0.0, y1 - y0)
    return inter / (a[2] * a[3] + b[2] * b[3] - inter)


def test_layout_a_with_day_copy_and_manifest(bench):
    manifest = json.loads((bench / "synthdark.json").read_text())
    assert manifest["seed"] == 0 and manifest["attribute_names"] == list(ATTRIBUTES)
    names = sorted(s["name"] for s in manifest["sequences"])
    assert sorted(p.name for p in (bench / "data_seq").iterdir()) == names
    for rec in manifest["sequences"]:
        name = rec["name"]
        frames = sorted(p.name for p in (bench / "data_seq" / name).iterdir())
        assert frames == [f"{i:05d}.jpg" for i in range(1, FRAMES + 1)]
        assert frames == sorted(p.name for p in (bench / "day" / "data_seq" / name).iterdir())
        gt = _read_gt(bench / "anno" / f"{name}.txt")
        assert gt.shape == (FRAMES, 4) and not np.isnan(gt[0]).any()
        assert (bench / "day" / "anno" / f"{name}.txt").read_text() == (
            bench / "anno" / f"{name}.txt"
        ).read_text()
        flags = (bench / "anno" / "att" / f"{name}.txt").read_text().strip().split(",")
        assert flags == [str(int(rec["attributes"][a])) for a in ATTRIBUTES]
        cam = rec["camera"]
        assert cam["light"] == rec["light"] and cam["shot"] > 0 and cam["read"] > 0
        import cv2

        night = cv2.imread(str(bench / "data_seq" / name / "00001.jpg"))
        day = cv2.imread(str(bench / "day" / "data_seq" / name / "00001.jpg"))
        assert night.shape == day.shape == (SIZE[1], SIZE[0], 3)
        assert night.mean() < day.mean()


def test_annotation_matches_rendered_visible_mask(bench):
    manifest = json.loads((bench / "synthdark.json").read_text())
    cfg = gen.load_preset("mini").replace(size=SIZE)
    rule = gen.attribute_rules()["nan_visible_fraction"]
    for rec in manifest["sequences"]:
        gt = _read_gt(bench / "anno" / f"{rec['name']}.txt")
        plan, _, renderer = gen.render_sequence(0, rec["index"], cfg, FRAMES, None)
        assert plan.light == pytest.approx(rec["light"])
        for t in range(FRAMES):
            frame = renderer.render(t, keep_mask=True)
            ys, xs = np.nonzero(frame.mask)
            if len(xs) < max(1, rule * frame.target.projected):
                assert np.isnan(gt[t]).all()
                continue
            box = (xs.min(), ys.min(), xs.max() - xs.min() + 1, ys.max() - ys.min() + 1)
            assert _iou(box, gt[t]) > 0.99
            if plan.tilt is not None:
                continue  # the oblique warp blends the target's edge into its neighbours
            # independent of the mask: the pixels the target changed in the daylight frame
            scene = renderer.render(t, with_target=False).day
            changed = np.nonzero(np.abs(frame.day.astype(int) - scene).sum(axis=2) > 0)
            drawn = (changed[1].min(), changed[0].min(), np.ptp(changed[1]) + 1, np.ptp(changed[0]) + 1)
            assert _iou(drawn, gt[t]) > 0.95


def _render_stats(preset, k, frames=40):
    plan, _, renderer = gen.render_sequence(5, k, preset, frames, 0.02)
    stats = [renderer.render(t).target for t in range(frames)]
    return plan, stats


@pytest.mark.parametrize("attempt", [0.0, 1.0])
def test_attribute_flags_follow_rendered_statistics(attempt):
    preset = gen.load_preset("mini").replace(size=(320, 180), challenges={k: attempt for k in ATTRIBUTES})
    rules = gen.attribute_rules()
    seen = {a: [] for a in ATTRIBUTES}
    for k in range(3):
        plan, stats = _render_stats(preset, k)
        from nighttrack.synthdark.attributes import ground_truth

        gt = ground_truth(stats, rules["nan_visible_fraction"])
        summary = sequence_statistics(stats, gt)
        flags = attribute_flags(summary, preset.size, rules)
        # the statistics themselves, recomputed here from the rendered frames
        valid = ~np.isnan(gt[:, 0])
        centres = gt[:, :2] + gt[:, 2:] / 2
        motion = np.nanmax(np.linalg.norm(np.diff(centres, axis=0), axis=1))
        assert summary.max_motion == pytest.approx(motion)
        assert summary.min_area == pytest.approx(np.min(gt[valid, 2] * gt[valid, 3]))
        occ = max(s.occluded / s.in_frame for s in stats if s.in_frame)
        assert summary.max_occlusion == pytest.approx(occ)
        scale = np.hypot(320, 180) / np.hypot(*rules["reference_size"])
        assert flags["FM"] == (motion > rules["fm_pixels"] * scale)
        assert flags["OCC"] == (occ >= rules["occ_fraction"])
        area = np.min(gt[valid, 2] * gt[valid, 3])
        assert flags["LR"] == (area < rules["lr_pixels"] * 320 * 180 / np.prod(rules["reference_size"]))
        lit = [s.light for s in stats if s.in_frame]
        assert flags["IV"] == (max(lit) / min(lit) >= rules["iv_ratio"])
        ratio = gt[valid, 2] / gt[valid, 3]
        turn = max(abs(np.rad2deg(np.angle(np.exp(1j * (s.angle - stats[0].angle))))) for s in stats)
        change = max(np.max(ratio / ratio[0]), np.max(ratio[0] / ratio))
        assert flags["VC"] == (change >= rules["vc_aspect_ratio"] or turn >= rules["vc_rotation_deg"])
        if not plan.occluders:
            assert summary.max_occlusion == 0
        for a in ATTRIBUTES:
            seen[a].append(flags[a])
    if attempt == 0.0:  # nothing attempted: no fast motion, no occlusion
        # (VC can still follow from the box alone: a long target's box changes shape as it turns, and IV
        # from the scenery lamps every night scene has: a target crossing a lamp's pool)
        assert not any(seen["FM"] + seen["OCC"])
    else:  # everything attempted: most sequences show most challenges
        assert sum(sum(v) for v in seen.values()) >= 9


def test_same_seed_same_bytes_other_seed_differs(tmp_path, bench):
    again = _tiny(tmp_path, "again", workers=2)
    other = _tiny(tmp_path, "other", seed=1)
    files = sorted(p.relative_to(bench) for p in bench.rglob("*") if p.is_file())
    assert files == sorted(p.relative_to(again) for p in again.rglob("*") if p.is_file())
    assert all((bench / f).read_bytes() == (again / f).read_bytes() for f in files)
    first = sorted((other / "data_seq").rglob("00001.jpg"))[0]
    assert all(first.read_bytes() != f.read_bytes() for f in (bench / "data_seq").rglob("00001.jpg"))


@pytest.mark.parametrize("light", [0.05, 0.005])
def test_brightness_lies_in_documented_range(tmp_path, light):
    out = _tiny(tmp_path, light=light, sequences=2, frames=4)
    manifest = json.loads((out / "synthdark.json").read_text())
    lo, hi = gen.brightness_range(light)
    for rec in manifest["sequences"]:
        assert lo <= rec["mean_brightness"] <= hi


def test_light_sweep_keeps_the_scene(tmp_path):
    bright = _tiny(tmp_path, "bright", light=0.05, sequences=1, frames=3)
    dark = _tiny(tmp_path, "dark", light=0.005, sequences=1, frames=3)
    day = sorted(p.relative_to(bright) for p in (bright / "day").rglob("*") if p.is_file())
    assert day and all((bright / f).read_bytes() == (dark / f).read_bytes() for f in day)
    night = sorted(p.relative_to(bright) for p in (bright / "data_seq").rglob("*.jpg"))
    assert all((bright / f).read_bytes() != (dark / f).read_bytes() for f in night)
    a, b = (json.loads((d / "synthdark.json").read_text())["sequences"][0] for d in (bright, dark))
    assert a["camera"]["shot"] < b["camera"]["shot"] and a["camera"]["gain"] < b["camera"]["gain"]


def test_reads_with_uavdark_reader_and_passes_audit(bench):
    bm = pytest.importorskip("nighttrack.benchmarks")
    benchmark = bm.load_benchmark(bench)
    manifest = json.loads((bench / "synthdark.json").read_text())
    assert sorted(benchmark.names()) == sorted(s["name"] for s in manifest["sequences"])
    for rec in manifest["sequences"]:
        seq = benchmark[rec["name"]]
        assert len(seq) == FRAMES and seq.frame(0).shape == (SIZE[1], SIZE[0], 3)
        np.testing.assert_array_equal(seq.groundtruth, _read_gt(bench / "anno" / f"{rec['name']}.txt"))
        assert sorted(seq.attributes.values()) == sorted(rec["attributes"].values())
    report = bm.audit_benchmark(benchmark)
    totals = report.totals()
    for key in (
        "zero_rows",
        "nonpositive_size",
        "missing_images",
        "unreadable_images",
        "mismatched_sequences",
    ):
        assert totals[key] == 0
    assert totals["nan_rows"] == sum(s["statistics"]["absent_frames"] for s in manifest["sequences"])
    day = bm.load_benchmark(bench / "day")
    assert sorted(day.names()) == sorted(benchmark.names())
    assert day.attribute_names == benchmark.attribute_names == list(ATTRIBUTES)
    for rec in manifest["sequences"]:
        assert day[rec["name"]].attributes == benchmark[rec["name"]].attributes == rec["attributes"]


def test_default_benchmark_generates_once_and_reuses(tmp_path, monkeypatch):
    tiny = copy.deepcopy(presets_mod.raw_presets())
    tiny["mini"].update(sequences=1, frames=3, size=[96, 64])
    monkeypatch.setattr(presets_mod, "raw_presets", lambda: tiny)
    path = gen.default_benchmark(tmp_path)
    assert path == tmp_path / "synthdark-mini" and (path / "synthdark.json").is_file()
    stamp = (path / "synthdark.json").stat().st_mtime_ns
    assert gen.default_benchmark(tmp_path) == path
    assert (path / "synthdark.json").stat().st_mtime_ns == stamp
    manifest = json.loads((path / "synthdark.json").read_text())
    manifest["version"] = -1
    (path / "synthdark.json").write_text(json.dumps(manifest))
    gen.default_benchmark(tmp_path)
    assert json.loads((path / "synthdark.json").read_text())["version"] == gen.GENERATOR_VERSION
    assert sorted(p.name for p in tmp_path.iterdir() if not p.name.endswith(".lock")) == ["synthdark-mini"]


def test_presets_are_typed_and_checked():
    from nighttrack.errors import ConfigError

    mini, full = gen.load_preset("mini"), gen.load_preset("full")
    assert mini.size == (640, 360) and mini.sequences == 12 and mini.shot_model == "gaussian"
    assert full.sequences == 135 and full.size == (1920, 1080) and full.shot_model == "poisson"
    assert mini.occlusion_time == full.occlusion_time  # both inherit the defaults
    with pytest.raises(ConfigError, match="unknown key"):
        mini.replace(colour="red")
    with pytest.raises(ConfigError, match="size"):
        mini.replace(size=(161, 90))
    with pytest.raises(ConfigError, match="shot_model"):
        mini.replace(shot_model="laplace")


def test_bad_arguments(tmp_path, bench):
    with pytest.raises(UnknownNameError, match="preset"):
        gen.generate_benchmark(tmp_path / "x", preset="huge")
    with pytest.raises(InputContractError, match="light"):
        gen.generate_benchmark(tmp_path / "x", light=2.0)
    with pytest.raises(InputContractError, match="exists"):
        gen.generate_benchmark(bench)


def test_oblique_view_warps_frame_and_mask_together():
    import cv2

    preset = gen.load_preset("mini").replace(size=(192, 108), oblique=1.0)
    plan, _, renderer = gen.render_sequence(2, 0, preset, 6, 0.02)
    assert plan.tilt is not None
    top = copy.copy(plan)
    top.tilt = None
    flat = gen.Renderer(top)
    for t in range(6):
        frame = renderer.render(t, keep_mask=True)
        warped = cv2.warpPerspective(
            flat.render(t, keep_mask=True).mask.view(np.uint8), plan.tilt, (192, 108), flags=cv2.INTER_NEAREST
        ).astype(bool)
        np.testing.assert_array_equal(frame.mask, warped)
        if frame.target.box is not None:
            ys, xs = np.nonzero(frame.mask)
            assert frame.target.box == (xs.min(), ys.min(), np.ptp(xs) + 1, np.ptp(ys) + 1)
    first = renderer.render(0).target
    assert first.visible == first.in_frame and first.visible > 0.9 * first.projected


def test_registered_name_resolves_to_default_benchmark(tmp_path, monkeypatch):
    bm = pytest.importorskip("nighttrack.benchmarks")
    tiny = copy.deepcopy(presets_mod.raw_presets())
    tiny["mini"].update(sequences=2, frames=3, size=[96, 64])
    monkeypatch.setattr(presets_mod, "raw_presets", lambda: tiny)
    monkeypatch.setenv("NIGHTTRACK_HOME", str(tmp_path / "home"))
    benchmark = bm.load_benchmark("synthdark-mini")
    assert benchmark.root == tmp_path / "home" / "benchmarks" / "synthdark-mini"
    assert len(benchmark.sequences) == 2 and all(len(s) == 3 for s in benchmark.sequences)
    assert benchmark.attribute_names == list(ATTRIBUTES)


@pytest.mark.parametrize("n", [5, 150])
def test_motion_curves_do_not_depend_on_sequence_length(n):
    from nighttrack.synthdark import trajectories as tr

    rng = np.random.default_rng(0)
    env = tr.burst_envelope(rng, n, bursts=3, peak=8.0, width=12)
    assert env.min() >= 1.0 and env.max() <= 8.0 + 1e-9
    noise = np.concatenate([tr.smooth_noise(rng, n, 40)[:, 0] for _ in range(400)])
    assert abs(noise.std() - 1.0) < 0.15  # the process variance, not re-normalised per sequence
    steps = np.abs(np.diff(tr.smooth_noise(rng, n, 40)[:, 0]))
    assert steps.max() < 0.2  # smooth: about 1/sigma per frame


def test_clean_copy_is_the_same_exposure_without_sensor_noise(tmp_path):
    import cv2

    from nighttrack.errors import DataFormatError

    root = _tiny(tmp_path, sequences=1, frames=3)
    clean = gen.write_clean_copy(root)
    assert clean == root / "clean"
    seq = next((root / "data_seq").iterdir()).name
    assert (clean / "anno" / f"{seq}.txt").read_text() == (root / "anno" / f"{seq}.txt").read_text()
    night = cv2.imread(str(root / "data_seq" / seq / "00002.jpg")).astype(np.float64)
    noise_free = cv2.imread(str(clean / "data_seq" / seq / "00002.jpg")).astype(np.float64)
    day = cv2.imread(str(root / "day" / "data_seq" / seq / "00002.jpg")).astype(np.float64)
    # the same dark exposure (mean within a few DN, far from the day copy), not the same pixels (noise)
    assert abs(night.mean() - noise_free.mean()) < 3 < abs(day.mean() - noise_free.mean())
    assert np.abs(night - noise_free).mean() > 0.3
    # the frames' local variation drops without the sensor noise
    hp = lambda im: np.abs(im - cv2.blur(im, (3, 3))).mean()  # noqa: E731
    assert hp(noise_free) < hp(night)
    with pytest.raises(InputContractError, match="exists"):
        gen.write_clean_copy(root)
    # the camera target: the stored frames' own processing and coding, only the noise gone
    camera = gen.write_clean_copy(root, target="camera")
    assert camera == root / "clean-camera" and (camera / "anno" / f"{seq}.txt").is_file()
    target = cv2.imread(str(camera / "data_seq" / seq / "00002.jpg")).astype(np.float64)
    assert np.abs(night - target).mean() < np.abs(night - noise_free).mean()
    assert hp(target) < hp(night)
    with pytest.raises(UnknownNameError, match="clean target"):
        gen.write_clean_copy(root, target="day")
    (tmp_path / "bad").mkdir()
    with pytest.raises(DataFormatError, match="synthdark.json"):
        gen.write_clean_copy(tmp_path / "bad")

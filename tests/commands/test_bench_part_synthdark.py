"""``nighttrack bench --part synthdark``: the vectorised camera and the direct float64 reference agree in
mean brightness on the same noise seed, and the part says so when they do not."""

from __future__ import annotations

from nighttrack.commands.bench_parts import run_part, synthdark

ARGS = ["--repeats", "1", "--warmup", "0", "--workers", "1", "--frames", "2"]


def test_camera_and_reference_agree_and_the_generator_is_timed(capsys):
    result = run_part("synthdark", ARGS)
    capsys.readouterr()
    assert set(result["camera"]) == {"poisson", "gaussian"}
    for model, row in result["camera"].items():
        assert row["agree"] is True, model
        assert abs(row["ours_mean"] - row["reference_mean"]) <= 1.0
        assert row["ours_mean"] > 1.0  # a night frame, not a black one
        assert row["ours_ms"] > 0 and row["reference_ms"] > 0 and row["ratio"] > 0
    gen = result["generator"]
    assert gen["sequences"] == 2 and gen["frames"] == 2 and gen["frames_per_s"] > 0 and gen["cpu_s"] > 0
    assert "mini" not in result


def test_a_reference_that_differs_is_reported(monkeypatch, capsys):
    direct = synthdark.reference_night
    monkeypatch.setattr(synthdark, "reference_night", lambda *a: direct(*a) // 2)
    result = run_part("synthdark", ARGS)
    capsys.readouterr()
    assert not any(row["agree"] for row in result["camera"].values())

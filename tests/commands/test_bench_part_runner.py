"""``nighttrack bench --part runner``: the serial and the process-pool runs write identical results, and
the part reports a pool run that wrote something else."""

from __future__ import annotations

import nighttrack.runner
from nighttrack.commands.bench_parts import run_part

ARGS = ["--sequences", "2", "--frames", "3", "--repeats", "1", "--warmup", "0"]


def test_serial_and_pool_results_are_identical(capsys):
    result = run_part("runner", ARGS)
    capsys.readouterr()
    assert result["results_identical"] is True
    assert set(result["executors"]) == {"serial", "process"}
    assert result["executors"]["serial"]["ratio_serial"] == 1.0
    assert all(row["wall_s"] > 0 and row["ratio_serial"] > 0 for row in result["executors"].values())


def test_a_pool_run_that_differs_is_reported(monkeypatch, capsys):
    real = nighttrack.runner.run_benchmark

    def pool_writes_another_box(spec, seqs, root, *args, executor, **kwargs):
        summary = real(spec, seqs, root, *args, executor=executor, **kwargs)
        if executor == "process":
            path = summary.results_dir / f"{seqs[0].name}.txt"
            lines = path.read_text().splitlines()
            path.write_text("\n".join(["1,1,9,9", *lines[1:]]) + "\n")  # another first box
        return summary

    monkeypatch.setattr(nighttrack.runner, "run_benchmark", pool_writes_another_box)
    result = run_part("runner", ARGS)
    capsys.readouterr()
    assert result["results_identical"] is False

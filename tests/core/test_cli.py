"""The CLI: version/help, one-line errors for every failure (OS errors included), the log levels."""

import errno
import json
import logging
import os
import pathlib
import subprocess
import sys
from contextlib import contextmanager

import pytest

from nighttrack import __version__
from nighttrack import io as nio
from nighttrack.cli import main
from nighttrack.errors import os_error_message
from nighttrack.logs import ONCE, PERSON, RunFilter


def test_version_and_help(capsys):
    try:
        main(["--version"])
    except SystemExit as exc:
        assert exc.code == 0
    assert __version__ in capsys.readouterr().out
    assert main([]) == 0
    assert "COMMAND" in capsys.readouterr().out


def _all_help_texts(parser) -> dict[str, str]:
    """``{command path: --help text}`` of the parser and every sub-parser (nested ones too)."""
    import argparse

    out = {"nighttrack": parser.format_help()}
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                out.update({f"{name} {k}".strip(): v for k, v in _all_help_texts(sub).items()})
    return out


def test_help_texts_show_no_docstring_markup():
    from nighttrack.cli import build_parser, plain_help

    assert plain_help("``a --b``: :func:`~x.y.f`, :class:`x.C` and `cmd`") == "a --b: f, x.C and 'cmd'"
    texts = _all_help_texts(build_parser())
    assert {"eval nighttrack", "export nighttrack", "figure nighttrack"} <= set(texts)
    for where, text in texts.items():
        assert "``" not in text and ":func:" not in text and ":class:" not in text, (where, text)


def test_export_help_has_no_backend_options(capsys):
    with pytest.raises(SystemExit):
        main(["export", "--help"])
    text = capsys.readouterr().out
    options = [line.split()[0] for line in text.splitlines() if line.lstrip().startswith("--")]
    assert "--out" in options and "--tracker" in options
    assert "--backend" not in options and "--onnx-dir" not in options
    with pytest.raises(SystemExit):
        main(["export", "--out", "x", "--backend", "onnxruntime"])


def test_console_entry_point_runs():
    out = subprocess.run([sys.executable, "-m", "nighttrack", "--help"], capture_output=True, text=True)
    assert out.returncode == 0 and "nighttrack" in out.stdout


# --------------------------------------------------------------------------------------------------------
# Every failure is one line: OS errors with the path and what to do, tracebacks only on request.


def _toy(tmp_path, sequences=2):
    pytest.importorskip("nighttrack.trackers")
    from tests.commands.bench_fixture import make_benchmark

    return make_benchmark(tmp_path, sequences=sequences)


def _eval(capsys, bench, results, *extra):
    argv = ["eval", "--tracker", "identity", "--benchmark", str(bench), "--results", str(results)]
    rc = main([*argv, "--no-report", "--workers", "1", *extra])
    out = capsys.readouterr()
    return rc, out.out, out.err


def _one_error_line(err: str) -> str:
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("nighttrack: error: "), err
    assert "Traceback" not in err
    return lines[0]


def test_read_only_results_folder_is_one_line(tmp_path, capsys, monkeypatch):
    bench, results = _toy(tmp_path), tmp_path / "ro"
    results.mkdir()
    real_mkdir = pathlib.Path.mkdir

    def denied(self, *args, **kwargs):  # root ignores chmod: deny the way the OS would
        if str(self).startswith(str(results)):
            raise PermissionError(errno.EACCES, os.strerror(errno.EACCES), str(self))
        return real_mkdir(self, *args, **kwargs)

    monkeypatch.setattr(pathlib.Path, "mkdir", denied)
    rc, _, err = _eval(capsys, bench, results)
    line = _one_error_line(err)
    assert rc == 2 and str(results / "toybench") in line and "Permission denied" in line
    assert "--results" in line  # what to do


@pytest.mark.skipif(not hasattr(os, "geteuid") or os.geteuid() == 0, reason="root ignores permissions")
def test_read_only_results_folder_really_read_only(tmp_path, capsys):
    bench, results = _toy(tmp_path), tmp_path / "ro"
    results.mkdir()
    results.chmod(0o500)
    try:
        rc, _, err = _eval(capsys, bench, results)
    finally:
        results.chmod(0o700)
    assert rc == 2 and "Permission denied" in _one_error_line(err)


def test_results_below_a_file_is_one_line(tmp_path, capsys):
    bench = _toy(tmp_path)
    (tmp_path / "F").write_text("a file")
    rc, _, err = _eval(capsys, bench, tmp_path / "F" / "results")
    line = _one_error_line(err)
    assert rc == 2 and "Not a directory" in line and f"{tmp_path / 'F'} is a file" in line


def full_disk_for(name_part: str, state: dict, real=nio.atomic_open):
    """An ``atomic_open`` whose write raises ENOSPC without a file name (as ``write`` on a full disk does)
    for files named ``*name_part*`` while ``state["full"]``."""

    @contextmanager
    def full(path, mode="w", **kwargs):
        with real(path, mode, **kwargs) as f:
            if state["full"] and name_part in pathlib.Path(path).name:
                f.write("0,0,")  # half a line, then the disk is full
                raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
            yield f

    return full


def test_full_disk_is_one_line_nothing_half_written_and_rerun_finishes(tmp_path, capsys, monkeypatch):
    bench, results = _toy(tmp_path, sequences=3), tmp_path / "res"
    state = {"full": True}
    monkeypatch.setattr(nio, "atomic_open", full_disk_for("seq1", state))
    rc, _, err = _eval(capsys, bench, results)
    line = _one_error_line(err)
    run = results / "toybench" / "identity"
    assert rc == 1 and "No space left on device" in line and str(run) in line and "seq1" in line
    assert "rerun" in line
    assert (run / "seq0.txt").is_file() and not (run / "seq1.txt").exists()
    assert not [p for p in run.iterdir() if p.name.endswith(".tmp")]  # no half-written file
    assert json.loads((run / "manifest.json").read_text())["chain"]["tracker"] == "identity"
    state["full"] = False  # space freed
    rc, out, err = _eval(capsys, bench, results)
    assert rc == 0, err
    assert "2 run, 1 already done, 0 failed" in out
    assert len((run / "seq1.txt").read_text().splitlines()) == 6


@pytest.mark.parametrize(
    "exc, status, words",
    [
        (OSError(errno.EMFILE, os.strerror(errno.EMFILE)), 1, "ulimit -n"),
        (OSError(errno.EROFS, os.strerror(errno.EROFS), "/mnt/x"), 2, "/mnt/x: "),
        (FileNotFoundError(errno.ENOENT, os.strerror(errno.ENOENT), "gone.txt"), 2, "moved or deleted"),
        (OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), "a.txt"), 1, "finished work is kept"),
        (OSError(errno.EIO, os.strerror(errno.EIO), "a.txt"), 1, "check the disk"),
        (OSError("no errno"), 1, "OSError: no errno"),
    ],
)
def test_os_error_message(exc, status, words):
    message, got = os_error_message(exc)
    assert got == status and words in message and "\n" not in message
    if exc.errno:
        assert os.strerror(exc.errno) in message  # the operating system's own words


def test_os_error_raised_by_a_command(tmp_path, capsys, monkeypatch):
    import nighttrack.commands.audit as audit_cmd

    def vanish(args):
        raise FileNotFoundError(errno.ENOENT, os.strerror(errno.ENOENT), str(tmp_path / "frame.jpg"))

    monkeypatch.setattr(audit_cmd, "run", vanish)
    assert main(["audit", "x"]) == 2
    assert str(tmp_path / "frame.jpg") in _one_error_line(capsys.readouterr().err)
    monkeypatch.setattr(audit_cmd, "run", _raises(OSError(errno.EMFILE, os.strerror(errno.EMFILE))))
    assert main(["audit", "x"]) == 1
    assert "ulimit -n" in _one_error_line(capsys.readouterr().err)


def _raises(exc):
    def run(args):
        raise exc

    return run


def test_unexpected_error_one_line_with_traceback_file(tmp_path, capsys, monkeypatch):
    import nighttrack.commands.eval as eval_cmd

    monkeypatch.setattr(eval_cmd, "run", _raises(RuntimeError("boom\nsecond line")))
    results = tmp_path / "res"
    assert main(["eval", "--results", str(results)]) == 1
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "RuntimeError: boom" in err and "Traceback" not in err
    logs = list((results / "logs").glob("nighttrack-error-*.log"))
    assert len(logs) == 1 and str(logs[0]) in err
    text = logs[0].read_text()
    assert "Traceback" in text and "RuntimeError: boom" in text and "eval --results" in text


def test_debug_shows_the_traceback(tmp_path, capsys, monkeypatch):
    import nighttrack.commands.eval as eval_cmd

    bench = _toy(tmp_path)
    (tmp_path / "F").write_text("a file")
    monkeypatch.setenv("NIGHTTRACK_DEBUG", "1")
    with pytest.raises(NotADirectoryError):
        _eval(capsys, bench, tmp_path / "F" / "results")
    monkeypatch.delenv("NIGHTTRACK_DEBUG")
    monkeypatch.setattr(eval_cmd, "run", _raises(RuntimeError("boom")))
    with pytest.raises(RuntimeError, match="boom"):
        main(["--debug", "eval", "--results", str(tmp_path)])
    with pytest.raises(RuntimeError, match="boom"):
        main(["eval", "--results", str(tmp_path), "--debug"])


# --------------------------------------------------------------------------------------------------------
# The log: a person's by default, -v for INFO detail, -q for errors only; weights lines once.


def _chatty(args):
    log = logging.getLogger("nighttrack.test")
    log.info("detail line")
    log.info("person line", extra=PERSON)
    log.info("weights line", extra=ONCE)
    log.info("weights line", extra=ONCE)  # a worker process loading the same file again
    log.warning("warning line")
    log.error("error line")
    return 0


def test_log_levels(capsys, monkeypatch):
    import nighttrack.commands.audit as audit_cmd

    monkeypatch.setattr(audit_cmd, "run", _chatty)

    def stderr(*flags):
        assert main([*flags, "audit", "x"]) == 0
        return capsys.readouterr().err

    default = stderr()
    assert "detail line" not in default and "person line" in default and "warning line" in default
    assert default.count("weights line") == 1
    verbose = stderr("-v")
    assert "detail line" in verbose and verbose.count("weights line") == 1
    quiet = stderr("-q")
    assert "error line" in quiet and "warning line" not in quiet and "person line" not in quiet
    assert "weights line" not in quiet


def test_run_filter_remembers_once_lines():
    f = RunFilter(logging.WARNING)
    record = logging.LogRecord("n", logging.INFO, __file__, 1, "loaded %s", ("w.pth",), None)
    record.person = record.once = True
    assert f.filter(record) and not f.filter(record)
    plain = logging.LogRecord("n", logging.INFO, __file__, 1, "detail", (), None)
    assert not f.filter(plain)


def test_default_run_prints_each_weights_line_once(tmp_path):
    bench = _toy(tmp_path, sequences=3)
    cmd = [sys.executable, "-m", "nighttrack", "eval", "--tracker", "identity", "--enhancer", "dce",
           "--benchmark", str(bench), "--results", str(tmp_path / "res"), "--workers", "2", "--no-report",
           "--executor", "process"]  # fmt: skip
    out = subprocess.run(cmd, capture_output=True, text=True, env={**os.environ, "NIGHTTRACK_DEBUG": "1"})
    assert out.returncode == 0, out.stderr
    loaded = [line for line in out.stderr.splitlines() if "loaded" in line]
    assert len(loaded) == 1 and "dce" in loaded[0], out.stderr
    assert "3 run" in out.stdout

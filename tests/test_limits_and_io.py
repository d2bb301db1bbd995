"""Limits of the arithmetic and failures of the system (issue 31, item 5):
one line each, an exit status of its own for I/O, nothing left cut."""

import contextlib
import errno
import os
import resource
import signal
import subprocess
import sys
import time

import pandas as pd
import pytest

from avscctl._atomic import (append_atomically, csv_atomically,
                             write_atomically)
from avscctl.cli import EX_IOERR, main
from avscctl.observers import (epsilon_floor, high_gain_matrices,
                               high_gain_observer, hurwitz_gains,
                               levant_differentiator)
from avscctl.sweep.table import ResultsTable


@contextlib.contextmanager
def _file_size_limit(size):
    # this process's soft limit, raised back after (Python ignores
    # SIGXFSZ: a write past the limit fails with EFBIG)
    soft, hard = resource.getrlimit(resource.RLIMIT_FSIZE)
    resource.setrlimit(resource.RLIMIT_FSIZE, (size, hard))
    try:
        yield
    finally:
        resource.setrlimit(resource.RLIMIT_FSIZE, (soft, hard))


def _limited(size):
    def limit():
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE,
                           (size, resource.RLIM_INFINITY))
    return limit


def _avscctl(*argv, size=None, cwd=None):
    return subprocess.run([sys.executable, "-m", "avscctl.cli",
                           *map(str, argv)], capture_output=True, text=True,
                          preexec_fn=None if size is None else
                          _limited(size), cwd=cwd, timeout=300)


# --- the observers' limits ---------------------------------------------

def test_an_epsilon_too_small_for_doubles_is_refused_in_one_line():
    # the probe's case: gains 2e300 and 1e600 (infinite), epsilon^2 = 0
    started = time.perf_counter()
    with pytest.raises(ValueError, match=r"^epsilon must be >= 1\.49e-154 "
                       r"for n = 2: .* got 1e-300$"):
        high_gain_observer(2, 1e-300)
    with pytest.raises(ValueError, match="epsilon must be >= "):
        high_gain_matrices(3, 1e-110)
    assert time.perf_counter() - started < 1
    # the rule: every gain finite, epsilon^n a normal double
    for n in (1, 2, 3, 5):
        a = hurwitz_gains(n)
        floor = epsilon_floor(a)
        assert floor ** n >= sys.float_info.min
        assert all(ai / floor ** (i + 1) <= sys.float_info.max
                   for i, ai in enumerate(a))
        high_gain_observer(n, floor)                       # accepted
        with pytest.raises(ValueError, match="epsilon_floor"):
            high_gain_observer(n, floor / 2)
    assert epsilon_floor(hurwitz_gains(2)) == pytest.approx(1.49e-154,
                                                            rel=1e-2)
    high_gain_observer(2, 1e-6)                 # as before


def test_a_levant_resolution_whose_widths_underflow_is_refused():
    with pytest.raises(ValueError, match=r"resolution must make each "
                       r"smoothing width .* delta_0 is 1e-300"):
        levant_differentiator(2, 1.0, resolution=1e-300)
    with pytest.raises(ValueError, match="delta_2"):
        levant_differentiator(2, 1e250, resolution=1e-6)
    levant_differentiator(2, 1.0, resolution=1e-12)          # accepted


def test_run_with_the_probes_epsilon_is_one_line_exit_2(tmp_path, capsys):
    path = tmp_path / "eps.toml"
    path.write_text('scenario = "cstr-dsc-output"\nhorizon = 1.0\n'
                    '[observer]\nepsilon = 1e-300\n')
    started = time.perf_counter()
    status = main(["run", str(path), "--out", str(tmp_path / "out")])
    seconds = time.perf_counter() - started
    out, err = capsys.readouterr()
    assert status == 2 and out == ""
    assert err.count("\n") == 1
    assert err.startswith(f"avscctl: error: {path}: observer.epsilon: "
                          f"epsilon must be >= 1.49e-154"), err
    assert "ZeroDivisionError" not in err and seconds < 10
    assert not (tmp_path / "out").exists()


# --- files whole or not at all -------------------------------------------

def test_a_file_replaced_atomically_is_old_or_new_never_cut(tmp_path):
    path = tmp_path / "report.html"
    path.write_text("old report\n")
    with _file_size_limit(4096), pytest.raises(OSError) as info:
        write_atomically(path, "x" * 100_000)
    assert info.value.errno == errno.EFBIG
    assert info.value.filename == str(path)       # the file asked for
    assert path.read_text() == "old report\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["report.html"]
    frame = pd.DataFrame({"a": [1.5, 2.5]})
    csv_atomically(frame, tmp_path / "t.csv", index=False)
    assert (tmp_path / "t.csv").read_text() == "a\n1.5\n2.5\n"
    assert oct((tmp_path / "t.csv").stat().st_mode & 0o777) == oct(
        0o666 & ~_umask())


def _umask():
    mask = os.umask(0)
    os.umask(mask)
    return mask


def test_an_append_that_fails_is_taken_back(tmp_path):
    path = tmp_path / "rows.csv"
    path.write_bytes(b"head\n" + b"row\n" * 10)
    size = path.stat().st_size
    with _file_size_limit(size + 10), pytest.raises(OSError) as info:
        append_atomically(path, b"a longer row than the limit leaves\n")
    assert info.value.errno == errno.EFBIG
    assert info.value.filename == str(path)
    assert path.stat().st_size == size             # no part of it stays
    append_atomically(path, b"row\n")
    assert path.read_bytes().endswith(b"row\nrow\n")


def test_a_sweep_table_row_is_appended_whole_or_not_at_all(tmp_path):
    table = ResultsTable(tmp_path / "t.csv", ["run", "k", "status", "error"],
                         numbers=["k"])
    table.append({"run": 0, "k": 1.0, "status": "ok", "error": ""})
    size = (tmp_path / "t.csv").stat().st_size
    with _file_size_limit(size + 20), pytest.raises(OSError):
        table.append({"run": 1, "k": 2.0, "status": "failed",
                      "error": "a long message " * 10})
    assert (tmp_path / "t.csv").stat().st_size == size
    assert list(table.read()["run"]) == [0]


SWEEP = '''
scenario = "cstr-dsc"
horizon = 1.0
transient = 0.5
n_points = 101
[sweep]
metrics = ["max_abs_error"]
[sweep.grid]
"design.k" = [1.0, 1.5, 2.0, 2.5, 3.0, 3.5]
'''


@pytest.mark.slow
def test_a_sweep_at_a_file_size_limit_exits_74_with_whole_rows(tmp_path):
    # the probe's `ulimit -f`: 150 bytes hold the header and two rows
    path = tmp_path / "sw.toml"
    path.write_text(SWEEP)
    out = tmp_path / "out"
    started = time.monotonic()
    proc = _avscctl("sweep", path, "--workers", 1, "--out", out, size=150)
    assert proc.returncode == EX_IOERR, proc.stderr
    assert proc.stderr == (f"avscctl: error: {out / 'sw.csv'}: File too "
                           f"large\n")
    assert time.monotonic() - started < 60
    data = (out / "sw.csv").read_bytes()
    assert data.endswith(b"\n") and len(data) <= 150
    kept = pd.read_csv(out / "sw.csv")
    assert len(kept) == 2 and list(kept["run"]) == [0, 1]
    assert not [p for p in out.iterdir() if p.name.endswith(".tmp")]
    # resumed without the limit: the missing runs, the same numbers
    again = _avscctl("sweep", path, "--workers", 1, "--out", out)
    assert again.returncode == 0, again.stderr
    assert "TableDamageWarning" not in again.stderr
    whole = _avscctl("sweep", path, "--workers", 1, "--out",
                     tmp_path / "whole")
    assert whole.returncode == 0, whole.stderr
    pd.testing.assert_frame_equal(
        pd.read_csv(out / "sw.csv"),
        pd.read_csv(tmp_path / "whole" / "sw.csv"))


TUNE = '''
scenario = "cstr-dsc"
horizon = 1.0
transient = 0.5
n_points = 101
[tune]
objectives = ["max_abs_error", "control_energy"]
trials = 4
seed = 1
[tune.settings]
"design.k" = {low = 0.5, high = 8.0}
'''


@pytest.mark.slow
def test_a_study_at_a_file_size_limit_exits_74_in_one_line(tmp_path):
    path = tmp_path / "tu.toml"
    path.write_text(TUNE)
    out = tmp_path / "out"
    proc = _avscctl("tune", path, "--workers", 1, "--out", out,
                    size=40_000)
    assert proc.returncode == EX_IOERR, proc.stderr
    assert proc.stderr.count("\n") == 1
    assert proc.stderr.startswith(f"avscctl: error: {out / 'tu.db'}: "
                                  f"disk I/O error"), proc.stderr
    assert "run again to resume" in proc.stderr
    again = _avscctl("tune", path, "--workers", 1, "--out", out)
    assert again.returncode == 0, again.stderr
    assert len(pd.read_csv(out / "tu_trials.csv")) == 4


def test_an_empty_study_file_is_said_not_started_over(tmp_path, capsys):
    path = tmp_path / "tu.toml"
    path.write_text(TUNE)
    out = tmp_path / "out"
    out.mkdir()
    (out / "tu.db").write_bytes(b"")
    started = time.perf_counter()
    status = main(["tune", str(path), "--workers", "1", "--out", str(out)])
    seconds = time.perf_counter() - started
    _, err = capsys.readouterr()
    assert status == 2
    assert err == (f"avscctl: error: {out / 'tu.db'}: an empty file (0 "
                   f"bytes), not a study: delete it to start the study "
                   f"anew, or use another --out or --storage\n")
    assert seconds < 10
    assert (out / "tu.db").read_bytes() == b""          # left as it was
    assert sorted(p.name for p in out.iterdir()) == ["tu.db"]


# --- the exit status of an I/O error -------------------------------------

@pytest.mark.parametrize("code, status", [
    (errno.ENOSPC, EX_IOERR), (errno.EFBIG, EX_IOERR),
    (errno.EACCES, EX_IOERR), (errno.EROFS, EX_IOERR),
    (errno.EDQUOT, EX_IOERR), (errno.ENOENT, 2), (errno.EISDIR, 2)])
def test_the_status_of_an_os_error(monkeypatch, capsys, code, status):
    import avscctl.cli as cli

    def failing(args):
        raise OSError(code, os.strerror(code), "out/table.csv")
    monkeypatch.setattr(cli, "_list", failing)
    assert main(["list"]) == status
    err = capsys.readouterr().err
    assert err == f"avscctl: error: out/table.csv: {os.strerror(code)}\n"


@pytest.mark.slow
def test_a_run_at_a_file_size_limit_exits_74(tmp_path):
    proc = _avscctl("run", "cstr-dsc", "--horizon", "0.2", "--out",
                    tmp_path / "out", size=2000)
    assert proc.returncode == EX_IOERR, proc.stderr
    assert proc.stderr.count("\n") == 1 and "File too large" in proc.stderr


def test_the_studies_report_and_figures_are_old_or_new_never_cut(tmp_path):
    from matplotlib.figure import Figure

    from avscctl.studies.figures import save_figure
    from avscctl.studies.report import write_report
    page = tmp_path / "report.html"
    write_report([], page, title="old", version="0")
    old = page.read_bytes()
    fig = Figure(figsize=(8, 6))
    fig.add_subplot().plot(range(1000))
    png = tmp_path / "fig.png"
    save_figure(fig, png, dpi=50)
    old_png = png.read_bytes()
    assert old_png.startswith(b"\x89PNG")
    with _file_size_limit(len(old) // 2), pytest.raises(OSError):
        write_report([], page, title="new " * 1000, version="0")
    with _file_size_limit(len(old_png) // 2), pytest.raises(OSError):
        save_figure(fig, png, dpi=200)
    assert page.read_bytes() == old and png.read_bytes() == old_png
    assert sorted(p.name for p in tmp_path.iterdir()) == ["fig.png",
                                                          "report.html"]

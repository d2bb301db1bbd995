"""python-control's own test suite, as it is and through `avscctl.simulate`.

Runs the tests python-control 0.10.2 ships (``control/tests`` in the
installed package) that may reach ``input_output_response`` (directly or
through `control.optimal`, `phase_plane_plot`, `forced_response` of a
nonlinear system, `control.stochsys`, ...) twice:

* ``baseline``: as they are;
* ``simulate``: each test inside ``avscctl.drop_in()``, so every call
  python-control makes of ``input_output_response`` is `avscctl.simulate`,
  with the tests' arguments unchanged.

Each run is a pytest process loading this file as a plugin
(``-p pycontrol_suite``, the mode in ``PYCONTROL_SUITE_MODE``), which also
records (``simulate``) whether a test called it through ``drop_in``. Written:
``benchmarks/pycontrol_suite.csv`` (one row per test and mode: outcome,
whether it called the function) and ``benchmarks/pycontrol_suite.txt``
(the counts and the failures); the counts are printed too.

Not part of the project's test suite (minutes on two cores)::

    python benchmarks/pycontrol_suite.py              # both modes
    python benchmarks/pycontrol_suite.py --mode simulate -k stochsys
    python benchmarks/pycontrol_suite.py --reuse baseline OLD.csv  # one run
"""

import argparse
import csv
import functools
import json
import os
import re
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent
MODES = ("baseline", "simulate")

#: A test file is run when it names one of these: the function itself or a
#: python-control caller of it.
CALLERS = re.compile(r"input_output_response|phase_plane_plot|"
                     r"solve_ocp|solve_optimal_trajectory|create_mpc_iosystem|"
                     r"forced_response|stochsys|create_estimator_iosystem|"
                     r"phaseplot|flatsys")

# python-control's own pytest settings (its pyproject.toml)
INI = """[pytest]
addopts = -ra
filterwarnings =
    error:.*matrix subclass:PendingDeprecationWarning
"""


def tests_dir():
    """Where the installed python-control keeps its tests.

    Returns
    -------
    pathlib.Path
    """
    import control
    path = Path(control.__file__).parent / "tests"
    if not (path / "conftest.py").is_file():
        raise SystemExit(f"no tests in {path}: unpack the sdist (pip download "
                         f"control=={control.__version__} --no-deps "
                         f"--no-binary :all:) and pass --tests")
    return path


def selected_files(directory):
    """The test files that may reach ``input_output_response``.

    Parameters
    ----------
    directory : pathlib.Path

    Returns
    -------
    list of pathlib.Path
    """
    return sorted(p for p in directory.glob("*_test.py")
                  if CALLERS.search(p.read_text()))


# --- the plugin (inside each pytest process) --------------------------------

_CALLED = set()


def _counting(function):
    # the function, noting the test that called it
    @functools.wraps(function)
    def counted(*args, **kwargs):
        _CALLED.add(os.environ.get("PYTEST_CURRENT_TEST", "").rsplit(" ", 1)[0])
        return function(*args, **kwargs)
    return counted


@pytest.fixture(autouse=True)
def _through_mode():
    """Each test in the mode of the run: as it is (``baseline``: nothing
    replaced), or inside ``avscctl.drop_in()`` (``simulate``), where the
    calls are counted."""
    import contextlib

    mode = os.environ.get("PYCONTROL_SUITE_MODE", "baseline")
    if mode != "simulate":
        yield
        return
    import importlib

    from avscctl import _pycontrol, drop_in
    with contextlib.ExitStack() as stack:
        stack.enter_context(drop_in())
        current = {name: importlib.import_module(name).input_output_response
                   for name in _pycontrol.IOR_HOMES}
        # one counting wrapper per function (the list form recurses)
        wrapped = {f: _counting(f) for f in set(current.values())}
        before = _pycontrol.swap_input_output_response(
            {name: wrapped[f] for name, f in current.items()})
        stack.callback(_pycontrol.swap_input_output_response, before)
        yield


def _original():
    # python-control's function, as the test modules import it
    import importlib
    # (control.nlsys is also python-control's factory function)
    return importlib.import_module("control.nlsys").input_output_response


_ORIGINAL = _original()


@pytest.hookimpl(hookwrapper=True)
def pytest_pyfunc_call(pyfuncitem):
    """Through simulate, a test parametrized with python-control's function
    (held from its import) gets the function in its place, so that its
    calls are routed and its checks ``fcn is ct.input_output_response``
    hold as they do as it is."""
    if os.environ.get("PYCONTROL_SUITE_MODE") == "simulate":
        import control
        for name, value in list(pyfuncitem.funcargs.items()):
            if value is _ORIGINAL:
                pyfuncitem.funcargs[name] = control.input_output_response
    yield


def pytest_runtest_logreport(report):
    """Append each test's outcome to ``PYCONTROL_SUITE_OUT`` (JSON lines)."""
    out = os.environ.get("PYCONTROL_SUITE_OUT")
    if not out:
        return
    if report.when == "call" or report.outcome != "passed":
        if report.when != "call" and report.outcome == "skipped":
            outcome = "skipped"
        elif report.when != "call":
            outcome = "error"
        else:
            outcome = report.outcome
        message = ""
        if report.failed:
            crash = getattr(report.longrepr, "reprcrash", None)
            message = (crash.message if crash is not None else
                       str(report.longrepr).strip().splitlines()[-1])
            message = " ".join(message.split())[:300]
        with open(out, "a") as f:
            f.write(json.dumps(dict(
                test=report.nodeid, outcome=outcome, message=message,
                called=report.nodeid in _CALLED)) + "\n")


# --- the driver -------------------------------------------------------------

def run_mode(mode, files, directory, extra):
    """One pytest process over `files` in `mode`.

    Parameters
    ----------
    mode : {"baseline", "simulate"}
    files : list of pathlib.Path
    directory : pathlib.Path
        python-control's tests (the root of the run).
    extra : list of str
        More pytest arguments (``-k ...``).

    Returns
    -------
    list of dict
        One per test: test, outcome, message, called.
    """
    with tempfile.TemporaryDirectory() as tmp:
        ini = Path(tmp) / "pytest.ini"
        ini.write_text(INI)
        out = Path(tmp) / "results.jsonl"
        env = dict(os.environ, PYCONTROL_SUITE_MODE=mode,
                   PYCONTROL_SUITE_OUT=str(out), MPLBACKEND="Agg",
                   PYTHONPATH=os.pathsep.join(
                       [str(HERE)] + [p for p in os.environ.get(
                           "PYTHONPATH", "").split(os.pathsep) if p]))
        cmd = [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider",
               "-p", "pycontrol_suite", "-n", "0", "-c", str(ini),
               "--rootdir", str(directory), *map(str, files), *extra]
        subprocess.run(cmd, env=env, cwd=tmp, stdout=subprocess.DEVNULL)
        rows = ([json.loads(line) for line in out.read_text().splitlines()]
                if out.exists() else [])
    # a test whose setup and call both reported: keep the worst
    by_test = {}
    for row in rows:
        old = by_test.get(row["test"])
        if old is None or old["outcome"] == "passed":
            by_test[row["test"]] = row
    return list(by_test.values())


def counts(rows):
    """passed, failed (errors included), skipped.

    Parameters
    ----------
    rows : list of dict

    Returns
    -------
    dict
    """
    out = dict(passed=0, failed=0, skipped=0)
    for row in rows:
        key = row["outcome"] if row["outcome"] in out else "failed"
        out[key] += 1
    return out


def read_csv(path, mode):
    """The rows of one mode from a CSV this script wrote.

    Parameters
    ----------
    path : pathlib.Path
    mode : str

    Returns
    -------
    list of dict
    """
    with open(path, newline="") as f:
        return [dict(test=r["test"], outcome=r["outcome"],
                     called=r["called"] == "1", message=r["message"])
                for r in csv.DictReader(f) if r["mode"] == mode]


def report(results, files):
    """The counts, the failures of each mode and those through simulate
    only, as text.

    Parameters
    ----------
    results : dict
        Rows by mode.
    files : list of pathlib.Path

    Returns
    -------
    text : str
    worse : list of str
        Tests failing through simulate that pass as they are.
    """
    import control
    lines = [f"python-control {control.__version__}: {len(files)} test files "
             f"that may reach input_output_response "
             f"({', '.join(p.name for p in files)})"]
    for mode, rows in results.items():
        c = counts(rows)
        lines.append(f"{mode}: {c['passed']} passed, {c['failed']} failed, "
                     f"{c['skipped']} skipped")
    if "simulate" in results:
        called = sum(r["called"] for r in results["simulate"])
        lines.append(f"({called} tests called input_output_response through "
                     f"drop_in; a test's parameter holding python-control's "
                     f"function is given the routed one)")
    for mode, rows in results.items():
        failed = sorted((r for r in rows if r["outcome"] in ("failed",
                                                               "error")),
                        key=lambda r: r["test"])
        lines.append(f"\nfailures, {mode} ({len(failed)}):")
        lines += [f"  {r['test']}: {r['message']}" for r in failed]
    worse = []
    if len(results) == 2:
        base = {r["test"]: r["outcome"] for r in results["baseline"]}
        worse = sorted(r["test"] for r in results["simulate"]
                       if r["outcome"] in ("failed", "error")
                       and base.get(r["test"]) == "passed")
        lines.append(f"\nfailing through simulate only ({len(worse)}):")
        lines += [f"  {t}" for t in worse]
    return "\n".join(lines), worse


def main(argv=None):
    """Run the modes, print and write the counts and the failures.

    Parameters
    ----------
    argv : list of str, optional

    Returns
    -------
    int
        0 when the run through simulate fails no test the baseline passes.
    """
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--mode", choices=MODES + ("both",), default="both")
    parser.add_argument("--tests", type=Path, default=None,
                        help="python-control's tests (default: installed)")
    parser.add_argument("--out", type=Path, default=HERE / "pycontrol_suite")
    parser.add_argument("--reuse", nargs=2, action="append", default=[],
                        metavar=("MODE", "CSV"),
                        help="take MODE's rows from a CSV of an earlier run "
                             "instead of running it")
    parser.add_argument("-k", default=None, help="pytest's -k expression")
    args = parser.parse_args(argv)
    directory = args.tests or tests_dir()
    files = selected_files(directory)
    extra = ["-k", args.k] if args.k else []
    modes = MODES if args.mode == "both" else (args.mode,)
    reused = dict(args.reuse)
    results = {mode: (read_csv(Path(reused[mode]), mode) if mode in reused
                      else run_mode(mode, files, directory, extra))
               for mode in modes}
    text, worse = report(results, files)
    print(text)
    if not args.k:
        args.out.with_suffix(".txt").write_text(text + "\n")
        with open(args.out.with_suffix(".csv"), "w", newline="") as f:
            writer = csv.writer(f)
            writer.writerow(["mode", "test", "outcome", "called", "message"])
            for mode, rows in results.items():
                for r in sorted(rows, key=lambda r: r["test"]):
                    writer.writerow([mode, r["test"], r["outcome"],
                                     int(r["called"]), r["message"]])
    return 1 if worse else 0


if __name__ == "__main__":
    sys.exit(main())

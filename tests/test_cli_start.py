"""The command answers at once: what ``--help``, ``--version`` and ``list``
import, the light scenario index, and warnings as one line.

Times are measured in ``benchmarks/bench_cli.py``; here, what makes them:
which modules a command has imported when it answers.
"""

import subprocess
import sys
import warnings

import pytest

import avscctl
from avscctl import _text, cli
from avscctl.scenarios.index import DESCRIPTIONS

HEAVY = ("numpy", "control", "scipy", "matplotlib", "pandas", "casadi")


def _imported_after(argv):
    """The heavy modules in sys.modules after ``main(argv)`` in a fresh
    interpreter, and its status."""
    code = ("import sys\nfrom avscctl.cli import main\n"
            f"status = main({argv!r})\n"
            f"print([m for m in {HEAVY!r} if m in sys.modules])\n"
            "print(status)\n")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True,
                          text=True, timeout=120)
    *_, modules, status = proc.stdout.strip().splitlines()
    return eval(modules), int(status)


@pytest.mark.parametrize("argv", [["list"], ["--version"], ["--help"]])
def test_help_version_and_list_import_nothing_heavy(argv):
    if argv[0].startswith("--"):
        # argparse exits after printing: run the parser in the child
        code = ("import sys\nfrom avscctl.cli import main\ntry:\n"
                f"    main({argv!r})\nexcept SystemExit:\n    pass\n"
                f"print([m for m in {HEAVY!r} if m in sys.modules])\n")
        proc = subprocess.run([sys.executable, "-c", code],
                              capture_output=True, text=True, timeout=120)
        assert proc.stdout.strip().splitlines()[-1] == "[]"
    else:
        assert _imported_after(argv) == ([], 0)


@pytest.mark.slow
def test_a_command_imports_only_when_it_runs():
    # the run command needs python-control, but not pandas to fail on a
    # file that does not exist
    modules, status = _imported_after(["run", "missing.toml"])
    assert status == 2
    assert "control" in modules and "pandas" not in modules


def test_version_is_the_packages(capsys):
    with pytest.raises(SystemExit) as stop:
        cli.main(["--version"])
    assert stop.value.code == 0
    assert capsys.readouterr().out.strip() == f"avscctl {avscctl.__version__}"


def test_the_light_index_is_what_the_scenarios_build():
    from avscctl.scenarios import SCENARIOS
    built = {name: sc.description for name, sc in SCENARIOS.items()}
    assert DESCRIPTIONS == built, (
        "avscctl/scenarios/index.py is stale; its table should read:\n"
        + "\n".join(f"    {n!r}:\n        {d!r}," for n, d in built.items()))


def test_top_level_names_resolve_on_first_use():
    for name in avscctl.__all__:
        assert getattr(avscctl, name) is not None, name
    assert avscctl.simulate is avscctl.simulation.simulate
    assert set(avscctl.__all__) <= set(dir(avscctl))
    with pytest.raises(AttributeError, match="no attribute 'simulat'"):
        avscctl.simulat  # noqa: B018 -- the attribute read is the test


def _warn_and_succeed(args):
    warnings.warn("the grid is too narrow: widen it", UserWarning,
                  stacklevel=2)
    return 0


def test_warnings_are_one_line_unless_verbose(monkeypatch, capsys):
    monkeypatch.setattr(cli, "_list", _warn_and_succeed)
    assert cli.main(["list"]) == 0
    err = capsys.readouterr().err
    assert err == "avscctl: warning: the grid is too narrow: widen it\n"
    # --verbose: Python's own handling (its path and line; here pytest's)
    with pytest.warns(UserWarning, match="too narrow"):
        assert cli.main(["--verbose", "list"]) == 0
    assert capsys.readouterr().err == ""
    # the handler is the command's only: Python's is back after it
    assert warnings.showwarning is not _text.show_warning


def _warn_in_worker(task):
    warnings.warn(f"task {task}: widen the grid", UserWarning, stacklevel=1)
    return task


def test_pool_workers_show_warnings_as_the_command_does(capfd):
    # spawned workers start with Python's display; the command's one line
    # is handed to them (their stderr is the terminal's)
    from avscctl.executors import TaskRunner
    with warnings.catch_warnings():
        warnings.showwarning = _text.show_warning
        with TaskRunner(workers=2) as runner:
            assert sorted(runner.map(_warn_in_worker, [1, 2])) == [1, 2]
    err = capfd.readouterr().err
    assert "avscctl: warning: task 1: widen the grid" in err
    assert "UserWarning" not in err and "test_cli_start.py" not in err

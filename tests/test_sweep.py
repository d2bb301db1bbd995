"""Sweeps: spec files, variants, the resumable table, and the backends."""

import signal
import subprocess
import sys
import time

import numpy as np
import pandas as pd
import pytest

from avscctl.config import ConfigError
from avscctl.sweep import Distribution, load_sweep, plot_sweep, run_sweep, tasks
from avscctl.sweep import run as sweep_run

GRID = """
scenario = "cstr-dsc"
horizon = 0.5
transient = 0.2
n_points = 51
[sweep]
metrics = ["max_abs_error", "max_abs_u"]
[sweep.grid]
"design.k" = [1.0, 2.0, 4.0, 8.0]
"design.tau" = [0.005, 0.01, 0.02, 0.05]
[sweep.grid.design]
delta = [0.02, 0.05, 0.1, 0.2]
"""

MONTE_CARLO = """
scenario = "shaft-dsc"
horizon = 0.5
transient = 0.2
n_points = 51
[sweep]
metrics = ["max_abs_error", "peak_twist_2s"]
[sweep.monte_carlo]
runs = 6
seed = 7
[sweep.monte_carlo.vary]
"plant.inertias" = {distribution = "uniform", relative = 0.3}
"plant.stiffness" = {distribution = "normal", relative = 0.1}
"""


def _file(tmp_path, text, name="s.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_grid_runs_every_combination_last_key_fastest(tmp_path):
    spec = load_sweep(_file(tmp_path, GRID))
    variants = spec.variants()
    assert len(variants) == 64 and spec.name == "s"
    assert variants[0] == {"design.k": 1.0, "design.tau": 0.005,
                           "design.delta": 0.02}
    assert variants[1]["design.delta"] == 0.05
    assert variants[-1] == {"design.k": 8.0, "design.tau": 0.05,
                            "design.delta": 0.2}
    assert spec.parameter_columns() == ["design.k", "design.tau",
                                        "design.delta"]


def test_monte_carlo_draws_are_seeded_and_within_their_spread(tmp_path):
    spec = load_sweep(_file(tmp_path, MONTE_CARLO))
    a, b = spec.variants(), spec.variants()
    assert a == b and len(a) == 6
    J = np.array([v["plant.inertias"] for v in a])
    assert J.shape == (6, 2)
    assert np.all(np.abs(J / [0.5, 1.0] - 1) <= 0.3)
    assert len(set(J[:, 0])) == 6                    # independent draws
    other = load_sweep(_file(tmp_path, MONTE_CARLO.replace(
        "seed = 7", "seed = 8")))
    assert other.variants() != a
    assert spec.parameter_columns() == ["plant.inertias[0]",
                                        "plant.inertias[1]",
                                        "plant.stiffness[0]"]


def test_relative_normal_draws_have_the_nominal_mean():
    rng = np.random.default_rng(0)
    draws = [Distribution("normal", relative=0.1).sample(rng, [50.0])[0]
             for _ in range(4000)]
    # mean 50, std 5: the sample mean is within 4 standard errors
    assert abs(np.mean(draws) - 50.0) < 4 * 5 / np.sqrt(4000)
    assert np.std(draws) == pytest.approx(5.0, rel=0.05)


@pytest.mark.parametrize("edit, message", [
    (("[sweep", "[sweeps"), "sweep: missing table"),
    (('"design.k" = [1.0', '"design.kk" = [1.0'), "design.kk: unknown key"),
    (('[1.0, 2.0, 4.0, 8.0]', '[]'), "must be a non-empty list"),
    (('[1.0, 2.0, 4.0, 8.0]', '3.0'), "must be a non-empty list"),
    (('[1.0, 2.0, 4.0, 8.0]', '[1.0, -2.0]'), "k must be > 0"),
    (('"max_abs_u"', '"max_speed"'), "unknown metric"),
    (("metrics = [", "metric = ["), "sweep.metric: unknown key"),
    (("horizon = 0.5", "horizon = -0.5"), "horizon must be > 0"),
    (("horizon = 0.5", "horizon = 0.5 0.2"), "not valid TOML"),
    (('scenario = "cstr-dsc"', 'scenario = "cstr"'), "unknown scenario"),
    (("[sweep.grid]", "[sweep.monte_carlo]\nruns = 2\nseed = 1\n"
      "[sweep.grid]"), "exactly one of"),
    # issue 22: a value given twice would make the same runs twice
    (('[1.0, 2.0, 4.0, 8.0]', '[1.0, 2.0, 1.0]'),
     r"sweep.grid.design.k: value 1.0 is given twice"),
    (('[1.0, 2.0, 4.0, 8.0]', '[1, 2, 1.0]'),
     r"sweep.grid.design.k: value 1.0 is given twice"),
    (("delta = [0.02, 0.05, 0.1, 0.2]", "delta = [0.02, 0.05, 0.05]"),
     r"sweep.grid.design.delta: value 0.05 is given twice"),
])
def test_bad_grid_files_name_the_file_and_the_key(tmp_path, edit, message):
    path = _file(tmp_path, GRID.replace(*edit))
    with pytest.raises(ConfigError, match=message) as info:
        load_sweep(path)
    assert str(info.value).startswith(str(path))


@pytest.mark.parametrize("edit, message", [
    (("runs = 6", "runs = 0"), "runs: must be an integer >= 1"),
    (("seed = 7", 'seed = "x"'), "seed: must be an integer"),
    (('"uniform", relative = 0.3', '"uniform", relative = 1.5'),
     r"relative must be in \(0, 1\)"),
    (('"uniform", relative = 0.3', '"cauchy", relative = 0.3'),
     "distribution must be one of"),
    (('"uniform", relative = 0.3', '"uniform", low = 2, high = 1'),
     "low must be < high"),
    (('"uniform", relative = 0.3', '"uniform", low = 1'), "needs low and"),
    (('"normal", relative = 0.1', '"normal", mean = 1, sd = 2'),
     "unknown field"),
    (('"plant.inertias"', '"plant.masses"'), "plant.masses: unknown key"),
])
def test_bad_monte_carlo_files_name_the_key(tmp_path, edit, message):
    with pytest.raises(ConfigError, match=message):
        load_sweep(_file(tmp_path, MONTE_CARLO.replace(*edit)))


def _counting(monkeypatch):
    calls = []
    real = sweep_run.run_task

    def counted(task):
        calls.append(task["run"])
        return real(task)
    monkeypatch.setattr(sweep_run, "run_task", counted)
    return calls


def test_resume_runs_only_the_missing_runs(tmp_path, monkeypatch):
    spec = load_sweep(_file(tmp_path, MONTE_CARLO))
    full = run_sweep(spec, tmp_path / "full.csv", workers=1, progress=False)
    # a table cut after three rows and half a fourth, as a kill leaves it
    lines = (tmp_path / "full.csv").read_text().splitlines(keepends=True)
    partial = tmp_path / "partial.csv"
    partial.write_text("".join(lines[:4]) + lines[4][:20])
    settings = (tmp_path / "full.csv.settings.json").read_text()
    (tmp_path / "partial.csv.settings.json").write_text(settings)
    calls = _counting(monkeypatch)
    resumed = run_sweep(spec, partial, workers=1, progress=False)
    assert calls == [3, 4, 5]
    pd.testing.assert_frame_equal(resumed, full)
    calls.clear()
    run_sweep(spec, partial, workers=1, progress=False)
    assert calls == []                                # nothing left to do


def test_a_table_of_another_sweep_is_refused(tmp_path):
    spec = load_sweep(_file(tmp_path, MONTE_CARLO))
    table = tmp_path / "t.csv"
    run_sweep(spec, table, workers=1, progress=False)
    other = load_sweep(_file(tmp_path, MONTE_CARLO.replace(
        "seed = 7", "seed = 9"), "o.toml"))
    with pytest.raises(ConfigError, match="other parameters"):
        run_sweep(other, table, workers=1, progress=False)
    grid = load_sweep(_file(tmp_path, GRID, "g.toml"))
    with pytest.raises(ConfigError, match="holds another sweep"):
        run_sweep(grid, table, workers=1, progress=False)


def test_failing_runs_are_recorded_and_the_others_complete(tmp_path):
    # Da ~ N(0.072, 0.1): some draws are negative, which the plant refuses;
    # near-zero gains on the unstable third-order plant diverge
    mc = load_sweep(_file(tmp_path, """
scenario = "cstr-dsc"
horizon = 0.5
transient = 0.2
[sweep]
metrics = ["max_abs_error"]
[sweep.monte_carlo]
runs = 8
seed = 3
vary."plant.Da" = {distribution = "normal", mean = 0.072, std = 0.1}
"""))
    frame = run_sweep(mc, tmp_path / "mc.csv", workers=1, progress=False)
    bad = frame["plant.Da"] <= 0
    assert 0 < bad.sum() < len(frame)
    assert (frame.loc[bad, "status"] == "failed").all()
    assert frame.loc[bad, "error"].str.contains("Da must be > 0").all()
    assert frame.loc[bad, "max_abs_error"].isna().all()
    assert (frame.loc[~bad, "status"] == "ok").all()
    assert frame.loc[~bad, "max_abs_error"].notna().all()

    grid = load_sweep(_file(tmp_path, """
scenario = "third-order-dsc"
horizon = 3.0
transient = 1.0
x0 = [0.5, 0.5, 0.5]
design.gamma = 1e-4
[sweep]
metrics = ["max_abs_error"]
[sweep.grid]
"design.k" = [3.0, 1e-4]
""", "diverge.toml"))
    frame = run_sweep(grid, tmp_path / "div.csv", workers=1, progress=False)
    assert list(frame["status"]) == ["ok", "diverged"]
    assert "failed at t = " in frame["error"][1]
    assert np.isnan(frame["max_abs_error"][1])


@pytest.mark.slow
def test_pool_and_dask_give_the_serial_table(tmp_path):
    spec = load_sweep(_file(tmp_path, GRID))
    assert len(tasks(spec)) == 64
    serial = run_sweep(spec, tmp_path / "serial.csv", workers=1,
                       progress=False)
    assert (serial["status"] == "ok").all() and len(serial) == 64
    pool = run_sweep(spec, tmp_path / "pool.csv", workers=2, progress=False)
    pd.testing.assert_frame_equal(pool, serial)
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1,
                                  processes=True, dashboard_address=None) \
            as cluster, distributed.Client(cluster) as client:
        on_dask = run_sweep(spec, tmp_path / "dask.csv", client=client,
                            progress=False)
    pd.testing.assert_frame_equal(on_dask, serial)


@pytest.mark.slow
def test_killed_sweep_resumes_where_it_stopped(tmp_path, monkeypatch):
    path = _file(tmp_path, MONTE_CARLO.replace("runs = 6", "runs = 12"))
    out = tmp_path / "out"
    table = out / "s.csv"
    proc = subprocess.Popen(
        [sys.executable, "-m", "avscctl.cli", "sweep", str(path),
         "--workers", "1", "--out", str(out)],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    deadline = time.time() + 120
    while time.time() < deadline:
        rows = len(table.read_text().splitlines()) - 1 if table.exists() \
            else 0
        if rows >= 3 or proc.poll() is not None:
            break
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    kept = len(table.read_text().splitlines()) - 1
    assert 3 <= kept < 12, "the sweep finished before it could be killed"
    calls = _counting(monkeypatch)
    from avscctl.cli import main
    assert main(["sweep", str(path), "--workers", "1", "--out",
                 str(out)]) == 0
    frame = pd.read_csv(table)
    assert list(frame["run"]) == list(range(12))
    assert len(calls) == 12 - kept and min(calls) >= kept - 1
    assert (out / "s.png").stat().st_size > 0


@pytest.mark.parametrize("kwargs, error, message", [
    (dict(workers=0), ValueError, "workers must be an integer >= 1"),
    (dict(workers=1.5), ValueError, "workers must be an integer >= 1"),
    (dict(client=object(), scheduler="tcp://x:1"), ValueError,
     "either client or scheduler"),
])
def test_bad_run_sweep_arguments_write_nothing(tmp_path, kwargs, error,
                                               message):
    spec = load_sweep(_file(tmp_path, MONTE_CARLO))
    with pytest.raises(error, match=message):
        run_sweep(spec, tmp_path / "out" / "t.csv", **kwargs)
    assert not (tmp_path / "out").exists()
    with pytest.raises(TypeError, match="spec must be a SweepSpec"):
        run_sweep({"scenario": "cstr-dsc"}, tmp_path / "t.csv")


def test_resuming_with_other_shared_settings_is_refused(tmp_path):
    spec = load_sweep(_file(tmp_path, MONTE_CARLO))
    table = tmp_path / "t.csv"
    run_sweep(spec, table, workers=1, progress=False)
    longer = load_sweep(_file(tmp_path, MONTE_CARLO.replace(
        "horizon = 0.5", "horizon = 0.6"), "longer.toml"))
    with pytest.raises(ConfigError, match="other settings"):
        run_sweep(longer, table, workers=1, progress=False)


def test_tables_that_cannot_be_resumed_safely_are_refused(tmp_path):
    spec = load_sweep(_file(tmp_path, MONTE_CARLO))
    table = tmp_path / "t.csv"
    run_sweep(spec, table, workers=1, progress=False)
    lines = table.read_text().splitlines(keepends=True)
    # a run written twice (two sweeps on one table)
    table.write_text("".join(lines) + lines[2])
    with pytest.raises(ConfigError, match=r"run\(s\) \[1\] appear more"):
        run_sweep(spec, table, workers=1, progress=False)
    # rows without the settings file beside them
    table.write_text("".join(lines))
    (tmp_path / "t.csv.settings.json").unlink()
    with pytest.raises(ConfigError, match="not its settings file"):
        run_sweep(spec, table, workers=1, progress=False)
    # a header cut short by a kill: started afresh
    fresh = tmp_path / "fresh.csv"
    fresh.write_text(lines[0][:12])
    frame = run_sweep(spec, fresh, workers=1, progress=False)
    assert list(frame["run"]) == list(range(6))


def test_grid_values_are_checked_as_the_runs_apply_them(tmp_path):
    # base transient 1.5 with a grid horizon of 1.0: every such run would
    # fail ("transient must be below the horizon"), so the file is refused
    text = GRID.replace("transient = 0.2", "transient = 1.5").replace(
        "horizon = 0.5", "horizon = 2.0").replace(
        '"design.k" = [1.0, 2.0, 4.0, 8.0]', '"horizon" = [1.0, 2.0]')
    with pytest.raises(ConfigError, match="transient"):
        load_sweep(_file(tmp_path, text))


@pytest.mark.parametrize("edit, message", [
    ('"plant.inertias" = {distribution = "uniform", relative = 0.3}',
     '"design.smooth" = {distribution = "uniform", low = 0, high = 1}'),
    ('"plant.inertias" = {distribution = "uniform", relative = 0.3}',
     '"design.networks.1.nodes" = {distribution = "uniform", relative = 0.3}'),
])
def test_only_real_settings_can_be_drawn(tmp_path, edit, message):
    with pytest.raises(ConfigError, match="cannot be drawn at random"):
        load_sweep(_file(tmp_path, MONTE_CARLO.replace(edit, message)))


def test_metrics_must_be_ones_the_scenario_produces(tmp_path):
    with pytest.raises(ConfigError, match="unknown metric.*'cstr-dsc'"):
        load_sweep(_file(tmp_path, GRID.replace('"max_abs_u"',
                                                '"peak_twist_2s"')))


def test_a_grid_value_given_twice_is_refused_in_python_too():
    from avscctl.sweep import SweepSpec
    with pytest.raises(ConfigError, match=r"grid design.tau: value 0.01 is "
                       r"given twice"):
        SweepSpec("cstr-dsc", grid={"design.k": [1.0, 2.0],
                                    "design.tau": [0.01, 0.02, 0.01]})
    assert len(SweepSpec("cstr-dsc", grid={"design.k": [1.0, 2.0]})
               .variants()) == 2


def test_a_key_given_twice_is_an_error(tmp_path):
    with pytest.raises(ConfigError, match="design.delta: given twice"):
        load_sweep(_file(tmp_path, GRID.replace(
            '"design.tau"', '"design.delta" = [0.1]\n"design.tau"')))


def test_monte_carlo_plot_shows_the_setting_each_metric_follows(tmp_path):
    spec = load_sweep(_file(tmp_path, MONTE_CARLO.replace("runs = 6",
                                                          "runs = 8")))
    frame = run_sweep(spec, tmp_path / "t.csv", workers=1, progress=False)
    fig = plot_sweep(frame, spec, tmp_path / "t.png")
    assert len(fig.axes) == 2 * len(spec.metrics)
    for i, metric in enumerate(spec.metrics):
        panel = fig.axes[2 * i + 1]           # right column: the scatter
        r = {c: np.corrcoef(frame[c], frame[metric])[0, 1]
             for c in spec.parameter_columns()}
        best = max(r, key=lambda c: abs(r[c]))
        assert panel.get_xlabel() == best
        assert float(panel.get_title().split("=")[1]) == pytest.approx(
            r[best], abs=0.005)
    assert (tmp_path / "t.png").stat().st_size > 0


# --- issue 21: the key grammar of run and tune ------------------------------

def test_a_grid_over_one_element_keeps_the_other_steps(tmp_path):
    # design.k[0] is how the table names a vector's column, and the key
    spec = load_sweep(_file(tmp_path, GRID.replace(
        '"design.k" = [1.0, 2.0, 4.0, 8.0]', '"design.k[0]" = [1.0, 4.0]')))
    assert spec.parameter_columns() == ["design.k[0]", "design.tau",
                                        "design.delta"]
    gains = {tuple(s.k for s in sweep_run.task_scenario(t).design.steps)
             for t in tasks(spec)}
    assert gains == {(1.0, 2.0), (4.0, 2.0)}     # step 1 keeps k = 2


def test_a_monte_carlo_draw_of_one_element(tmp_path):
    spec = load_sweep(_file(tmp_path, MONTE_CARLO.replace(
        '"plant.inertias"', '"plant.inertias[1]"')))
    assert spec.nominal()["plant.inertias[1]"] == 1.0
    for task in tasks(spec):
        inertias = sweep_run.task_scenario(task).plant_params["inertias"]
        assert inertias[0] == 0.5 and abs(inertias[1] - 1.0) <= 0.3
        assert task["overrides"]["plant.inertias[1]"] == inertias[1]


@pytest.mark.parametrize("grid, message", [
    ('"design.k[2]" = [1.0]', r"design.k\[2\]: design.k has 2 elements"),
    ('"design.k" = [1.0]\n"design.k[0]" = [2.0]',
     r"design.k and design.k\[0\] both vary"),
])
def test_bad_element_keys_of_a_grid_are_named(tmp_path, grid, message):
    with pytest.raises(ConfigError, match=message) as info:
        load_sweep(_file(tmp_path, GRID.replace(
            '"design.k" = [1.0, 2.0, 4.0, 8.0]', grid)))
    assert str(info.value).startswith(str(tmp_path))

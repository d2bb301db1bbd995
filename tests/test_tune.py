"""Gain tuning with Optuna: specs, fronts, reproducibility, resumption."""

import math
import signal
import sqlite3
import subprocess
import sys
import time

import numpy as np
import pandas as pd
import pytest

import optuna

from avscctl.cli import main
from avscctl.config import ConfigError, get_value, load_experiment
from avscctl.plants import Perturbation
from avscctl.tune import (Limit, Setting, TuneSpec, load_tune, pareto_mask,
                          run_trial, run_tune)
from avscctl.tune import run as tune_run

# a short CSTR DSC study: two objectives, one constraint, batches of 4
STUDY = """
scenario = "cstr-dsc"
horizon = 3.0
transient = 1.0
n_points = 301

[tune]
objectives = ["max_abs_error", "control_energy"]
trials = 12
seed = 3
population = 4

[tune.settings]
"design.k" = {low = 0.5, high = 8.0, log = true}
"design.delta[1]" = {low = 0.01, high = 0.5, log = true}

[tune.constraints]
max_abs_u = {max = 150.0}
"""


def _file(tmp_path, text, name="study.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def _comparable(frame):
    # everything but the error texts, which name no numbers that differ
    return frame.drop(columns=["error"]).reset_index(drop=True)


def test_pareto_mask_against_a_brute_force_dominance_check():
    rng = np.random.default_rng(0)
    values = rng.integers(0, 6, size=(60, 3)).astype(float)
    mask = pareto_mask(values)
    for i, v in enumerate(values):
        dominated = any(np.all(w <= v) and np.any(w < v) for w in values)
        assert mask[i] == (not dominated)
    assert pareto_mask(np.zeros((0, 2))).shape == (0,)
    with pytest.raises(ValueError, match="2-D"):
        pareto_mask([1.0, 2.0])


@pytest.mark.slow
def test_study_front_is_optunas_feasible_front_and_files_rerun(tmp_path):
    spec = load_tune(_file(tmp_path, STUDY))
    assert spec.sampler == "nsga2" and spec.batch == 4
    result = run_tune(spec, tmp_path / "out", workers=1, progress=False)
    trials, front = result.trials, result.front
    assert len(trials) == 12 and list(trials["trial"]) == list(range(12))
    ok = trials[trials["status"] == "ok"]
    assert (ok["feasible"] == (ok["max_abs_u"] <= 150.0)).all()
    # a second method: Optuna's own constrained Pareto front
    best = {t.number for t in result.study.best_trials}
    assert set(front["trial"]) == best and best
    objectives = front[["max_abs_error", "control_energy"]].to_numpy()
    for _, row in trials[trials["feasible"] & ~trials["on_front"]].iterrows():
        v = row[["max_abs_error", "control_energy"]].to_numpy(float)
        assert np.any(np.all(objectives <= v, axis=1)
                      & np.any(objectives < v, axis=1))
    # each front point is an experiment file giving the trial's numbers
    assert len(result.files["experiments"]) == len(front)
    row = front.iloc[0]
    path = tmp_path / "out" / "front" / f"study_trial{int(row['trial'])}.toml"
    sc = load_experiment(path)
    assert get_value(sc, "design.k") == [row["design.k"]] * 2
    delta = get_value(sc, "design.delta")
    assert delta[1] == row["design.delta[1]"]
    assert delta[0] == get_value(spec.base_scenario(), "design.delta")[0]
    assert sc.horizon == 3.0
    again = sc.run().metrics
    assert again["max_abs_error"] == pytest.approx(row["max_abs_error"],
                                                   rel=1e-9)
    # the hand-tuned default is reported beside the front's best
    summary = result.summary
    assert list(summary["row"]) == ["default", "best max_abs_error",
                                    "best control_energy"]
    assert summary["max_abs_error"][1] == front["max_abs_error"].min()
    assert result.files["figure"].stat().st_size > 0


@pytest.mark.slow
def test_same_seed_same_study_serially_on_a_pool_and_on_dask(tmp_path):
    spec = load_tune(_file(tmp_path, STUDY))
    serial = run_tune(spec, tmp_path / "serial", workers=1, progress=False)
    pool = run_tune(spec, tmp_path / "pool", workers=2, progress=False)
    pd.testing.assert_frame_equal(_comparable(pool.trials),
                                  _comparable(serial.trials))
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1,
                                  processes=True, dashboard_address=None) \
            as cluster, distributed.Client(cluster) as client:
        on_dask = run_tune(spec, tmp_path / "dask", client=client,
                           progress=False)
    pd.testing.assert_frame_equal(_comparable(on_dask.trials),
                                  _comparable(serial.trials))
    # another seed is another study
    other = run_tune(TuneSpec(**{**spec.__dict__, "seed": 4,
                                 "name": "other"}),
                     tmp_path / "other", workers=1, progress=False)
    assert not np.allclose(other.trials["design.k"], serial.trials["design.k"])


def _told(db):
    if not db.exists():
        return 0
    try:
        with sqlite3.connect(db, timeout=1) as con:
            return con.execute("SELECT count(*) FROM trials WHERE state IN "
                               "('COMPLETE', 'FAIL')").fetchone()[0]
    except sqlite3.OperationalError:          # tables not made yet
        return 0


@pytest.mark.slow
def test_a_killed_study_resumes_to_the_uninterrupted_result(tmp_path,
                                                            monkeypatch):
    text = STUDY.replace("trials = 12", "trials = 20").replace(
        "horizon = 3.0", "horizon = 6.0")
    path = _file(tmp_path, text)
    out = tmp_path / "killed"
    db = out / "study.db"
    proc = subprocess.Popen(
        [sys.executable, "-m", "avscctl.cli", "tune", str(path), "--workers",
         "1", "--out", str(out)], stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE)
    deadline = time.time() + 120
    while time.time() < deadline and proc.poll() is None and _told(db) < 6:
        time.sleep(0.02)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    kept = _told(db)
    assert 6 <= kept < 20, "the study finished before it could be killed"
    calls = []
    real = tune_run.run_trial
    monkeypatch.setattr(tune_run, "run_trial",
                        lambda task: calls.append(task["number"]) or
                        real(task))
    assert main(["tune", str(path), "--workers", "1", "--out",
                 str(out)]) == 0
    # nothing told twice, nothing lost: exactly the planned trials
    assert sorted(calls) == list(range(kept, 20))
    study = optuna.load_study(study_name="study",
                              storage=f"sqlite:///{db}")
    assert len(study.trials) == 20
    assert all(t.state.is_finished() for t in study.trials)
    resumed = pd.read_csv(out / "study_trials.csv")
    monkeypatch.setattr(tune_run, "run_trial", real)
    whole = run_tune(load_tune(path), tmp_path / "whole", workers=1,
                     progress=False)
    fresh = pd.read_csv(tmp_path / "whole" / "study_trials.csv")
    pd.testing.assert_frame_equal(_comparable(resumed), _comparable(fresh))
    assert list(whole.front["trial"]) == list(
        pd.read_csv(out / "study_front.csv")["trial"])


@pytest.mark.slow
def test_resuming_with_other_settings_is_refused(tmp_path):
    spec = load_tune(_file(tmp_path, STUDY.replace("trials = 12",
                                                   "trials = 4")))
    run_tune(spec, tmp_path / "out", workers=1, progress=False)
    changed = TuneSpec(**{**spec.__dict__, "seed": 9})
    with pytest.raises(ConfigError, match="other settings .*seed"):
        run_tune(changed, tmp_path / "out", workers=1, progress=False)


@pytest.mark.slow
def test_single_objective_uses_tpe_and_a_perturbed_metric(tmp_path):
    text = STUDY.replace('objectives = ["max_abs_error", "control_energy"]',
                         'objectives = ["max_abs_error@noise"]').replace(
        "trials = 12", "trials = 6") + """
[tune.perturbations.noise]
kind = "measurement_noise"
std = 0.002
"""
    spec = load_tune(_file(tmp_path, text))
    assert spec.sampler == "tpe" and spec.batch == 8
    result = run_tune(spec, tmp_path / "out", workers=1, progress=False)
    assert len(result.front) >= 1
    best = result.front.iloc[0]
    # the metric is the true error of the noisy run, not the nominal one
    sc = load_experiment(result.files["experiments"][0])
    noisy = sc.replace(perturbations=(Perturbation(
        "measurement_noise", {"std": 0.002}),)).run().metrics
    assert best["max_abs_error@noise"] == pytest.approx(
        noisy["max_abs_error"], rel=1e-9)
    assert noisy["max_abs_error"] != pytest.approx(
        sc.run().metrics["max_abs_error"], rel=1e-3)


@pytest.mark.slow
def test_failing_trials_are_recorded_with_their_error(tmp_path):
    task = dict(number=7, scenario="cstr-dsc", base={"horizon": 1.0},
                overrides={"plant.Da": -1.0}, metrics=["max_abs_error"],
                perturbations={})
    out = run_trial(task)
    assert out["number"] == 7 and out["status"] == "failed"
    assert "Da must be > 0" in out["error"]
    # near-zero gains on the unstable third-order plant diverge: the trial
    # fails in Optuna's storage, with its error, and is never on the front
    study = TuneSpec("third-order-dsc", {"design.k": Setting(1e-4, 2e-4)},
                     ("max_abs_error",), base={
                         "horizon": 3.0, "transient": 1.0,
                         "x0": [0.5, 0.5, 0.5], "design.gamma": 1e-4},
                     trials=1, name="diverge")
    result = run_tune(study, tmp_path, workers=1, progress=False)
    assert list(result.trials["status"]) == ["diverged"]
    assert result.trials["error"].str.contains("failed at t = ").all()
    assert result.front.empty and len(result.files["experiments"]) == 0
    assert all(t.state.name == "FAIL" for t in result.study.trials)


@pytest.mark.parametrize("edit, message", [
    (('"design.k" = {low', '"design.kk" = {low'), "design.kk"),
    (("low = 0.5, high = 8.0", "low = 8.0, high = 8.0"),
     "tune.settings.design.k: the range is empty"),
    (("low = 0.5, high = 8.0, log = true", "low = -1.0, high = 8.0, log = "
      "true"), "tune.settings.design.k: a log range must be above 0"),
    (('"control_energy"]', '"energy"]'),
     "tune.objectives: unknown metric 'energy'"),
    (("max_abs_u = {max", "peak_twist_2s = {max"),
     "tune.constraints: unknown metric 'peak_twist_2s'"),
    (("max_abs_u = {max = 150.0}", "max_abs_u = {max = 150.0, mn = 1}"),
     "tune.constraints.max_abs_u: unknown field"),
    (("trials = 12", "trials = 0"), "trials must be an integer >= 1"),
    (('"control_energy"]', '"control_energy@noise"]'),
     "no perturbation 'noise'"),
    (("[tune.settings]", "sampler = \"cmaes\"\n[tune.settings]"),
     "sampler must be one of"),
    (('"design.delta[1]"', '"design.delta[5]"'), "has 2 elements"),
    (("low = 0.5, high = 8.0, log = true", "low = -8.0, high = 8.0"),
     "the end -8.0 of its range is refused"),
])
def test_bad_tune_tables_exit_2_with_one_line_and_write_nothing(
        tmp_path, capsys, edit, message):
    old, new = edit
    assert old in STUDY
    path = _file(tmp_path, STUDY.replace(old, new))
    out = tmp_path / "out"
    assert main(["tune", str(path), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and message in err, err
    assert str(path) in err or path.name in err
    assert not out.exists()


def test_settings_and_limits_check_their_fields():
    with pytest.raises(ConfigError, match="empty"):
        Setting(1.0, 1.0)
    with pytest.raises(ConfigError, match="above 0"):
        Setting(0.0, 1.0, log=True)
    with pytest.raises(ConfigError, match="integer bounds"):
        Setting(0.5, 3.0, integer=True)
    with pytest.raises(ConfigError, match="min, max or both"):
        Limit()
    assert Limit(max=2.0).violations(3.0) == {"max": 1.0}
    assert Limit(min=1.0, max=2.0).violations(math.nan) == {
        "min": math.inf, "max": math.inf}
    with pytest.raises(ConfigError, match="objectives"):
        TuneSpec("cstr-dsc", {"design.k": Setting(1.0, 2.0)}, ())


@pytest.mark.parametrize("name", ["cstr_dsc_energy", "shaft_dsc_twist",
                                  "cstr_dsc_noise", "cstr_dsc_output_noise"])
def test_example_studies_are_valid_tuning_files(name):
    import pathlib
    path = pathlib.Path(__file__).parents[1] / "examples" / "tuning" / \
        f"{name}.toml"
    spec = load_tune(path)
    assert spec.name == name and spec.sampler == "nsga2"
    assert spec.trials >= 100 and len(spec.objectives) >= 2


def test_an_element_key_is_read_as_run_and_sweep_read_it(tmp_path):
    # design.k[0], the key of avscctl run --set and of a sweep's grid
    from avscctl.config import apply_overrides
    from avscctl.tune.spec import overrides_of
    text = STUDY.replace('"design.k" = {low', '"design.k[0]" = {low').replace(
        'scenario = "cstr-dsc"', 'scenario = "cstr-dsc"\n"design.k" = 3.0')
    spec = load_tune(_file(tmp_path, text))
    nominal = spec.nominal()
    assert nominal["design.k"] == [3.0, 3.0]       # after the base's k = 3
    trial = overrides_of({"design.k[0]": 6.0, "design.delta[1]": 0.2},
                         nominal)
    sc = apply_overrides(spec.base_scenario(), trial)
    assert [s.k for s in sc.design.steps] == [6.0, 3.0]
    assert [s.delta for s in sc.design.steps] == [0.05, 0.2]
    # the trial's keys as they are: the same scenario
    same = apply_overrides(spec.base_scenario(), {"design.k[0]": 6.0,
                                                  "design.delta[1]": 0.2})
    assert [s.k for s in same.design.steps] == [6.0, 3.0]
    assert [s.delta for s in same.design.steps] == [0.05, 0.2]


def test_a_scalar_setting_cannot_be_tuned_by_element(tmp_path):
    text = STUDY.replace('"design.delta[1]"', '"design.epsilon[1]"')
    with pytest.raises(ConfigError, match=r"tune.settings.design.epsilon"
                       r"\[1\]: design.epsilon is not a vector .*set it "
                       r"without \[1\]"):
        load_tune(_file(tmp_path, text))


def test_a_tuning_perturbation_may_not_share_the_files_name(tmp_path):
    # [perturbations.noise] applies to every run; [tune.perturbations.noise]
    # to max_abs_error@noise on top of it: the same name would mean both
    text = STUDY + ('\n[perturbations.noise]\nkind = "measurement_noise"\n'
                    'std = [0.001, 0.001, 0.01]\n')
    spec = load_tune(_file(tmp_path, text))      # (no @noise metric: fine)
    assert spec.base_scenario().perturbations[0].name == "noise"
    clash = text + ('\n[tune.perturbations.noise]\nkind = '
                    '"measurement_noise"\nstd = [0.0025, 0.0025, 0.015]\n')
    with pytest.raises(ConfigError, match="has a perturbation 'noise' too"):
        load_tune(_file(tmp_path, clash))


# --- one writer per study (issue 31, item 4) ------------------------------

@pytest.mark.slow
def test_two_tuners_on_one_study_one_refused_at_once_the_other_exact(
        tmp_path):
    path = _file(tmp_path, STUDY)
    out = tmp_path / "both"
    argv = [sys.executable, "-m", "avscctl.cli", "tune", str(path),
            "--workers", "1", "--out", str(out)]
    procs = [subprocess.Popen(argv, stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True)
             for _ in range(2)]
    started = time.monotonic()
    ended = {}
    while len(ended) < 2 and time.monotonic() - started < 300:
        for i, proc in enumerate(procs):
            if i not in ended and proc.poll() is not None:
                ended[i] = (time.monotonic() - started,
                            [p.poll() for p in procs])
        time.sleep(0.02)
    results = [(p.returncode,) + p.communicate(timeout=60) for p in procs]
    codes = sorted(r[0] for r in results)
    assert codes == [0, 2], results
    loser = next(i for i, r in enumerate(results) if r[0] == 2)
    seconds, at_end = ended[loser]
    # refused at once: while the other one was still running its trials
    assert at_end[1 - loser] is None, (seconds, at_end)
    err = results[loser][2]
    assert err.count("\n") == 1, err
    assert err.startswith(f"avscctl: error: {out / 'study.lock'}: study "
                          f"'study' is being written by process "), err
    assert "one writer per study" in err
    assert results[loser][1] == ""
    # the study is the one an uninterrupted run with the seed gives
    alone = run_tune(load_tune(path), tmp_path / "alone", workers=1,
                     progress=False)
    pd.testing.assert_frame_equal(
        _comparable(pd.read_csv(out / "study_trials.csv")),
        _comparable(pd.read_csv(tmp_path / "alone" / "study_trials.csv")))
    assert len(alone.trials) == 12
    assert not (out / "study.lock").exists()      # released, removed


def test_the_lock_nests_in_a_thread_and_refuses_another(tmp_path):
    import threading
    storage = f"sqlite:///{tmp_path / 'x.db'}"
    with tune_run.study_lock(storage, "x") as lock:
        assert lock == tmp_path / "x.lock"
        assert lock.read_text() == f"{__import__('os').getpid()}\n"
        with tune_run.study_lock(storage, "x"):      # run_tune, run_study
            pass
        assert lock.exists()
        seen = []

        def other():
            try:
                with tune_run.study_lock(storage, "x"):
                    seen.append("taken")
            except ConfigError as err:
                seen.append(str(err))
        thread = threading.Thread(target=other)
        thread.start()
        thread.join()
        assert "is being written by thread" in seen[0]
    assert not lock.exists()
    # no file to lock beside a server's database, or in memory
    with tune_run.study_lock("sqlite://", "x") as lock:
        assert lock is None

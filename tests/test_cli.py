"""The avscctl command: list, run, and one-line errors with exit status 2."""

import subprocess
import sys

import pandas as pd
import pytest

from avscctl.cli import main
from avscctl.scenarios import scenario_names


def test_list_names_every_scenario(capsys):
    assert main(["list"]) == 0
    out = capsys.readouterr().out
    assert [line.split()[0] for line in out.splitlines()] == scenario_names()


@pytest.mark.slow
def test_run_prints_metrics_and_writes_files(tmp_path, capsys):
    assert main(["run", "shaft-dsc", "--horizon", "2", "--out",
                 str(tmp_path)]) == 0
    assert "max_abs_error" in capsys.readouterr().out
    metrics = pd.read_csv(tmp_path / "shaft-dsc_metrics.csv")
    trajectory = pd.read_csv(tmp_path / "shaft-dsc_trajectory.csv")
    assert metrics["n_networks"].item() == 2
    assert trajectory["time"].iloc[-1] == pytest.approx(2.0)
    assert (tmp_path / "shaft-dsc.png").stat().st_size > 0


@pytest.mark.parametrize("argv, message", [
    (["run", "cstr-pid"], "unknown scenario 'cstr-pid'"),
    (["run", "cstr-dsc", "--horizon", "-1"], "horizon must be > 0"),
    (["run", "cstr-dsc", "--horizon", "abc"], "invalid float value"),
    (["run", "cstr-dsc", "--speed", "2"], "unrecognized arguments"),
    (["frob"], "invalid choice"),
    ([], "required"),
])
@pytest.mark.slow
def test_bad_arguments_give_one_line_and_status_2(argv, message, tmp_path):
    proc = subprocess.run([sys.executable, "-m", "avscctl.cli", *argv],
                          capture_output=True, text=True, cwd=tmp_path)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], proc.stderr
    assert "Traceback" not in proc.stderr
    assert not any(tmp_path.iterdir())          # nothing written


@pytest.mark.slow
def test_set_overrides_reach_the_run(tmp_path, capsys):
    assert main(["run", "cstr-dsc", "--set", "horizon=2", "--set",
                 "design.k=[3, 4]", "--out", str(tmp_path)]) == 0
    trajectory = pd.read_csv(tmp_path / "cstr-dsc_trajectory.csv")
    assert trajectory["time"].iloc[-1] == pytest.approx(2.0)
    # alpha_1 = -k_1 z_1 + nu(z_1): the linear part is -3 z_1 now; nu has the
    # sign of -z_1, so |alpha_1| >= 3 |z_1| wherever the loop is
    z, alpha = trajectory["z[0]"], trajectory["alpha[0]"]
    assert (abs(alpha) >= 3 * abs(z) - 1e-9).all()


def test_experiment_file_runs_with_set_on_top(tmp_path, capsys):
    path = tmp_path / "exp.toml"
    path.write_text('scenario = "shaft-pi"\nhorizon = 3.0\n'
                    '[plant]\ninertias = [0.6, 1.2]\n')
    out = tmp_path / "out"
    assert main(["run", str(path), "--set", "horizon=1.5", "--out",
                 str(out)]) == 0
    trajectory = pd.read_csv(out / "exp_trajectory.csv")  # after the file
    assert trajectory["time"].iloc[-1] == pytest.approx(1.5)


def test_linearize_reports_the_unstable_pair_at_the_cstr_saddle(tmp_path,
                                                                  capsys):
    assert main(["linearize", "cstr-dsc", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "equilibrium" in out and "2 not in the open left half plane" in out
    modes = pd.read_csv(tmp_path / "cstr-dsc_modes.csv")
    # the +2.61 +- 23.9j pair of the saddle with tau = 0.02 (README)
    assert modes["real"][0] == pytest.approx(2.61, abs=0.01)
    assert abs(modes["imag"][0]) == pytest.approx(23.9, abs=0.1)
    assert main(["linearize", "cstr-dsc", "--set", "design.tau=0.005"]) == 0
    assert "0 not in the open left half plane" in capsys.readouterr().out


@pytest.mark.parametrize("argv, message", [
    (["run", "cstr-dsc", "--set", "design.k=-1"], "--set: design.k: k must"),
    (["run", "cstr-dsc", "--set", "k=3"], "k: unknown key"),
    (["run", "cstr-dsc", "--set", "design.k"], "expected key=value"),
    (["run", "missing.toml"], "missing.toml: cannot read"),
    (["linearize", "cstr-pid"], "unknown scenario 'cstr-pid'"),
    (["sweep", "missing.toml"], "missing.toml: cannot read"),
    (["sweep", "bad.toml"], "bad.toml: not valid TOML"),
    (["sweep", "exp.toml"], "exp.toml: sweep: missing table"),
    (["sweep", "exp.toml", "--workers", "two"], "invalid int value"),
])
@pytest.mark.slow
def test_bad_files_keys_and_values_give_one_line_and_status_2(argv, message,
                                                              tmp_path):
    (tmp_path / "bad.toml").write_text("scenario = \n")
    (tmp_path / "exp.toml").write_text('scenario = "cstr-dsc"\n')
    before = set(tmp_path.iterdir())
    proc = subprocess.run([sys.executable, "-m", "avscctl.cli", *argv],
                          capture_output=True, text=True, cwd=tmp_path)
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], proc.stderr
    assert set(tmp_path.iterdir()) == before     # nothing written


def test_a_diverging_run_exits_1_and_writes_nothing(tmp_path, capsys):
    out = tmp_path / "out"
    status = main(["run", "third-order-dsc", "--set", "design.k=1e-4",
                   "--set", "design.gamma=1e-4", "--set", "x0=[0.5,0.5,0.5]",
                   "--out", str(out)])
    assert status == 1
    err = capsys.readouterr().err
    # the open loop escapes: it leaves the design's compact set long
    # before the numbers overflow
    assert "failed at t = " in err and "the loop diverged" in err
    assert not out.exists()


def test_reproduce_failures_and_bad_horizon_are_one_line(tmp_path, capsys,
                                                         monkeypatch):
    import avscctl.studies as studies
    out = tmp_path / "out"
    assert main(["reproduce", "--horizon", "-1", "--out", str(out)]) == 2
    assert "horizon must be > 0" in capsys.readouterr().err
    assert not out.exists()

    def failing(out, **kwargs):
        raise studies.ReproduceError(["chapter 3: boom"],
                                     tmp_path / "report.html")
    monkeypatch.setattr(studies, "reproduce", failing)
    assert main(["reproduce", "--out", str(out)]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "1 step(s) of the thesis studies failed" in err[0]
    assert "report.html" in err[0]


def test_horizon_given_twice_is_refused(capsys):
    assert main(["run", "cstr-dsc", "--horizon", "2", "--set",
                 "horizon=3"]) == 2
    assert "give the horizon once" in capsys.readouterr().err


def test_sweep_plot_of_string_settings_and_a_failed_plot(tmp_path, capsys,
                                                         monkeypatch):
    path = tmp_path / "s.toml"
    path.write_text('scenario = "cstr-dsc"\nhorizon = 0.4\nn_points = 41\n'
                    '[sweep]\nmetrics = ["max_abs_error"]\n[sweep.grid]\n'
                    '"design.k" = [1.0, 2.0]\n'
                    '"design.smooth" = ["rational", "tanh"]\n')
    out = tmp_path / "out"
    assert main(["sweep", str(path), "--workers", "1", "--out",
                 str(out)]) == 0
    assert (out / "s.png").stat().st_size > 0
    import avscctl.sweep as sweep

    def broken(*args):
        raise ValueError("no axes")
    monkeypatch.setattr(sweep, "plot_sweep", broken)
    assert main(["sweep", str(path), "--workers", "1", "--out",
                 str(out)]) == 0                 # the table is the result
    assert "warning: no plot: no axes" in capsys.readouterr().err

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
def test_bad_arguments_give_one_line_and_status_2(argv, message, tmp_path):
    proc = subprocess.run([sys.executable, "-m", "avscctl.cli", *argv],
                          capture_output=True, text=True, cwd=tmp_path)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], proc.stderr
    assert "Traceback" not in proc.stderr
    assert not any(tmp_path.iterdir())          # nothing written

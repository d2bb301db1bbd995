"""design.kind from an experiment file: a kind defined in a file of its own,
through run, sweep (pool), tune and export; a kind that is no code of the
user's refused before anything runs."""

import pathlib

import pandas as pd
import pytest

from avscctl.cli import main

EXAMPLE = (pathlib.Path(__file__).parents[1] / "examples"
           / "new_plant_and_kind.py").resolve()
HEAD = f'''scenario = "cstr-dsc"
horizon = 2.0
transient = 1.0

[design]
kind = "{EXAMPLE}:CommandFiltered"
'''


def _run(capsys, *argv):
    code = main([str(a) for a in argv])
    out = capsys.readouterr()
    return code, out.out, out.err


@pytest.mark.slow
def test_a_kind_from_a_file_runs_on_every_entry_point(tmp_path, capsys):
    exp = tmp_path / "exp.toml"
    exp.write_text(HEAD)
    code, _, err = _run(capsys, "run", exp, "--out", tmp_path / "run")
    assert code == 0, err
    metrics = pd.read_csv(tmp_path / "run" / "exp_metrics.csv")
    assert len(metrics) == 1
    # the sampled controller as C: the command filter's two states inside
    code, _, err = _run(capsys, "export", exp, "--dt", 0.001, "--out",
                        tmp_path / "c")
    assert code == 0, err
    header = next((tmp_path / "c").glob("*_controller.h")).read_text()
    assert "cfilter1_omega[0], cfilter1_omega_dot[0]" in header
    # a sweep on a process pool: each worker loads the kind from its file
    sweep = tmp_path / "sweep.toml"
    sweep.write_text(HEAD + '''
[sweep]
metrics = ["max_abs_error", "max_abs_u"]

[sweep.grid]
"design.tau" = [0.01, 0.05]
''')
    code, _, err = _run(capsys, "sweep", sweep, "--out", tmp_path / "sw",
                        "--workers", 2)
    assert code == 0, err
    table = pd.read_csv(next((tmp_path / "sw").glob("*.csv")))
    assert list(table["status"]) == ["ok", "ok"]
    assert table["max_abs_u"].nunique() == 2     # tau reaches the filter
    # a tuning study of its gains
    tune = tmp_path / "tune.toml"
    tune.write_text(HEAD + '''
[tune]
objectives = ["max_abs_error", "control_energy"]
trials = 4
population = 4
seed = 3

[tune.settings]
"design.k" = {low = 1.0, high = 4.0}
''')
    code, _, err = _run(capsys, "tune", tune, "--out", tmp_path / "tu",
                        "--workers", 1)
    assert code == 0, err
    trials = pd.read_csv(tmp_path / "tu" / "tune_trials.csv")
    assert len(trials) == 4


@pytest.mark.parametrize("where", ["design", "grid"])
def test_a_kind_from_a_module_not_allowed_is_refused(tmp_path, capsys,
                                                     where):
    if where == "design":
        path = tmp_path / "exp.toml"
        path.write_text('scenario = "cstr-dsc"\n[design]\n'
                        'kind = "subprocess:getoutput"\n')
        argv = ["run", path, "--out", tmp_path / "out"]
    else:
        path = tmp_path / "sweep.toml"
        path.write_text('scenario = "cstr-dsc"\nhorizon = 2.0\n'
                        'transient = 1.0\n[sweep]\nmetrics = '
                        '["max_abs_error"]\n[sweep.grid]\n'
                        '"design.kind" = ["dsc", "subprocess:getoutput"]\n')
        argv = ["sweep", path, "--out", tmp_path / "out", "--workers", 1]
    code, out, err = _run(capsys, *argv)
    assert code == 2
    assert len(err.strip().splitlines()) == 1
    assert "design.kind" in err
    assert "AVSCCTL_FACTORY_MODULES=subprocess" in err
    assert not (tmp_path / "out").exists()          # nothing ran

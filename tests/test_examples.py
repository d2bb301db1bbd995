"""Every example runs (with a short horizon where it has one)."""

import pathlib
import runpy

import pytest

EXAMPLES = pathlib.Path(__file__).parents[1] / "examples"
SHORT = {"dsc_user_plant.py": dict(horizon=4.0),
         "design_from_plant.py": dict(horizon=6.0),
         "shaft_modes.py": dict(horizon=1.0),
         "sweep_on_dask.py": dict(horizon=0.5)}


@pytest.mark.parametrize("path", sorted(EXAMPLES.glob("*.py")),
                         ids=lambda p: p.name)
def test_example_runs(path, capsys, tmp_path):
    module = runpy.run_path(str(path))
    options = dict(SHORT.get(path.name, {}))
    if path.name == "sweep_on_dask.py":
        options["out"] = tmp_path
    module["main"](**options)
    assert capsys.readouterr().out.strip()


def test_examples_give_the_documented_numbers():
    eigs = runpy.run_path(str(EXAMPLES / "linearize_closed_loop.py"))["main"]()
    assert max(eigs.real) < 0
    # README, "Adding a plant or a design kind": both track to 0.0087
    errors = runpy.run_path(str(EXAMPLES / "new_plant_and_kind.py"))["main"]()
    assert errors == pytest.approx({"dsc": 0.0087, "coupled-dsc": 0.0087},
                                   abs=5e-4)
    # README "Long shafts": the rule on a user's 12-mass line
    growth = runpy.run_path(str(EXAMPLES / "long_shaft.py"))["main"]()
    assert growth < 0
    step = runpy.run_path(str(EXAMPLES / "step_response.py"))["main"]()
    assert step.metrics["gain"] == pytest.approx(0.0922, abs=5e-4)

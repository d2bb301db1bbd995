"""Every public callable carries a numpydoc docstring."""

import importlib
import inspect

import pytest

MODULES = ["avscctl.rbf", "avscctl.smooth", "avscctl.plants",
           "avscctl.reference", "avscctl.analysis", "avscctl.controllers",
           "avscctl.controllers.shafting", "avscctl.controllers.baselines",
           "avscctl.loop", "avscctl.metrics", "avscctl.scenarios",
           "avscctl.cli", "avscctl.plants.perturbations",
           "avscctl.studies", "avscctl.studies.outputs",
           "avscctl.studies.runs", "avscctl.studies.figures",
           "avscctl.studies.tables", "avscctl.studies.report",
           "avscctl.studies.operating_points", "avscctl.studies.chapter2",
           "avscctl.studies.chapter3", "avscctl.studies.chapter4",
           "avscctl.studies.chapter5", "avscctl.config", "avscctl.sweep",
           "avscctl.sweep.spec", "avscctl.sweep.run", "avscctl.sweep.table",
           "avscctl.sweep.plot", "avscctl.scenarios.linearization",
           "avscctl.executors", "avscctl.tune", "avscctl.tune.spec",
           "avscctl.tune.run", "avscctl.tune.front",
           "avscctl.controllers.sampled", "avscctl.simulation.sampled",
           "avscctl.controllers.reduced",
           "avscctl.export", "avscctl.coverage", "avscctl.plotting",
           "avscctl.factory_refs", "avscctl.simulation.graph",
           "avscctl.simulation.backends", "avscctl.simulation.casadi_backend",
           "avscctl.simulation.python_backend", "avscctl._pycontrol",
           "avscctl.simulation.evaluation",
           "avscctl.simulation.linear_backend", "avscctl.observers",
           "avscctl.controllers.observed",
           "avscctl.controllers.kinds", "avscctl.config.errors",
           "avscctl.config.keys", "avscctl.config.systems",
           "avscctl.config.files", "avscctl.config.study"]


def public_callables():
    for name in MODULES:
        module = importlib.import_module(name)
        for attr in module.__all__:
            obj = getattr(module, attr)
            if callable(obj):
                yield f"{name}.{attr}", obj


@pytest.mark.parametrize("qualname, obj", list(public_callables()))
def test_numpydoc_sections(qualname, obj):
    doc = inspect.getdoc(obj)
    assert doc, f"{qualname} has no docstring"
    assert not doc.splitlines()[0].endswith(","), "summary line first"
    if inspect.isfunction(obj):
        params = [p for p in inspect.signature(obj).parameters
                  if p not in ("self",)]
        if params:
            assert "Parameters\n----------" in doc, f"{qualname}: Parameters"
        assert "Returns\n-------" in doc, f"{qualname}: Returns"


@pytest.mark.slow
def test_bad_input_table_regenerates(tmp_path):
    # every call listed in docs/bad_inputs.py fails with a clean error
    import pathlib
    import runpy
    script = pathlib.Path(__file__).parents[1] / "docs" / "bad_inputs.py"
    module = runpy.run_path(str(script))
    out = tmp_path / "bad_inputs.md"
    module["main"](out)
    rows = out.read_text().splitlines()
    assert len([r for r in rows if r.startswith("| `")]) == (
        len(module["CASES"]) + len(module["COMMANDS"]))
    assert "Traceback" not in out.read_text()

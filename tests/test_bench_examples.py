"""python-control's own example loops on the compiled path (issue 24).

The three loops of ``benchmarks/bench_examples.py`` (steering-gainsched.py,
pvtol-outputfbk.ipynb, cruise-control.py, built as the examples build them,
with the adaptations its docstring lists), imported from the benchmark
itself, each driven by its time-varying input array over a short horizon:
``simulate(..., backend="casadi")`` must take the compiled path (no
`CompiledPathWarning`, ``response.backend == "casadi"``) and give
`control.input_output_response`'s outputs (LSODA, rtol 1e-10, atol 1e-12)
to 1e-6 of their range. Both solvers run at tight tolerances, so the check
is on the loop the compiled path integrates, not on either solver's error
at simulate's defaults (those are in the benchmark's table).
"""

import importlib.util
import pathlib
import warnings

import control as ct
import numpy as np
import pytest

from avscctl import simulation
from avscctl.simulation import CompiledPathWarning, simulate
from avscctl.simulation.inputs import PiecewiseLinear

pytest.importorskip("casadi")

BENCHMARK = (pathlib.Path(__file__).resolve().parents[1] / "benchmarks"
             / "bench_examples.py")


def _benchmark_module():
    spec = importlib.util.spec_from_file_location("bench_examples",
                                                  BENCHMARK)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


bench = _benchmark_module()

#: the short horizon of each loop: past the start of its input's variation
#: (the lane change from 3 s, the hill from 5 s; the estimator's noise from
#: the start)
HORIZON = {"steering": 5.0, "pvtol-estimator": 1.0, "cruise": 8.0}
TIGHT = dict(rtol=1e-10, atol=1e-12)


@pytest.fixture(autouse=True)
def fresh_messages(monkeypatch):
    # each test sees the fall-back messages afresh (they are said once)
    monkeypatch.setattr(simulation.backends, "_said", set())


@pytest.mark.parametrize("name", list(HORIZON))
@pytest.mark.slow
def test_example_compiles_and_matches_python_control(name):
    build, T, inputs, X0 = bench.LOOPS[name]()
    sys = build()
    U = inputs(0)
    n = int(np.searchsorted(T, HORIZON[name], side="right"))
    T, U = T[:n], U[:, :n]
    assert PiecewiseLinear(T, U).stops.size > 0        # a varying input
    with warnings.catch_warnings():
        warnings.simplefilter("error", CompiledPathWarning)
        resp = simulate(sys, T, U, X0, backend="casadi", **TIGHT)
    assert resp.backend == "casadi"
    assert resp.outputs.shape == (sys.noutputs, n)
    with warnings.catch_warnings(), np.errstate(all="ignore"):
        warnings.simplefilter("ignore", RuntimeWarning)
        expected = ct.input_output_response(
            sys, T, U, X0, solve_ivp_method="LSODA",
            solve_ivp_kwargs=TIGHT).outputs
    error = np.max(np.abs(resp.outputs - expected)) / np.ptp(expected)
    assert error <= 1e-6, f"{name}: {error:.2e} of the outputs' range"


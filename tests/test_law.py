"""One law per block: LawSystem's derived functions, backends and caches."""

import control as ct
import numpy as np
import pytest

from avscctl.law import LawSystem, _once_per_point
from avscctl.namespaces import FLOATS, NUMPY, casadi_available


def _lag(feedthrough=False):
    # tau x' = u - x, y = x (+ u with feedthrough)
    def law(t, x, u, p, m):
        if u is None:
            return [x[0]], None
        y = x[0] + u[0] if feedthrough else x[0]
        return [y], [(u[0] - x[0]) / p["lag_tau"]]
    return LawSystem(law, inputs=["u"], outputs=["y"], states=["x"],
                     params={"lag_tau": 2.0}, name="lag",
                     feedthrough=feedthrough)


def test_once_per_point_recomputes_whenever_an_argument_differs():
    calls = []

    def law(t, x, u, p):
        calls.append(t)
        return t + x.sum() + u.sum() + p.get("k", 0.0)

    law = _once_per_point(law)
    x, u, p = np.array([1.0]), np.array([2.0, 3.0]), {"k": 1.0}
    assert law(0.5, x, u, p) == law(0.5, x.copy(), u.copy(), dict(p)) == 7.5
    assert len(calls) == 1                        # same point: computed once
    assert law(0.5, np.array([2.0]), u, p) == 8.5     # x differs
    assert law(0.5, np.array([2.0]), np.array([2.0, 4.0]), p) == 9.5
    p["k"] = 2.0                                  # changed in place
    assert law(0.5, np.array([2.0]), np.array([2.0, 4.0]), p) == 10.5
    assert law(0.7, np.array([2.0]), np.array([2.0, 4.0]), p) == 10.7
    assert len(calls) == 5
    law(0.7, np.array([-0.0]), u, p)
    law(0.7, np.array([0.0]), u, p)               # bitwise, not ==
    assert len(calls) == 7
    p["v"] = np.array([1.0, 2.0])
    law(0.7, np.array([0.0]), u, p)
    p["v"][0] = 5.0                               # an array changed in place
    law(0.7, np.array([0.0]), u, p)
    assert len(calls) == 9


def test_law_gives_python_control_functions_and_declared_feedthrough():
    lag = _lag()
    assert isinstance(lag, ct.NonlinearIOSystem)
    assert lag.direct_feedthrough is False and _lag(True).direct_feedthrough
    # x' = (u - x) / tau = (3 - 1) / 2
    assert lag.dynamics(0.0, [1.0], [3.0]).tolist() == [1.0]
    assert lag.output(0.0, [1.0], [3.0]).tolist() == [1.0]
    assert _lag(True).output(0.0, [1.0], [3.0]).tolist() == [4.0]
    # columns of points: x of shape (1, N)
    y = lag.outfcn(np.zeros(3), np.array([[1.0, 2.0, 3.0]]),
                   np.array([[0.0, 0.0, 0.0]]), lag.params)
    assert np.asarray(y).tolist() == [[1.0, 2.0, 3.0]]
    resp = ct.input_output_response(lag, [0, 2], U=1.0, X0=0.0,
                                    solve_ivp_kwargs={"rtol": 1e-10,
                                                      "atol": 1e-12})
    assert resp.states[0, -1] == pytest.approx(1 - np.exp(-1.0), rel=1e-7)


BACKENDS = ["floats", "numpy"] + (["casadi"] if casadi_available() else [])


@pytest.mark.parametrize("backend", BACKENDS)
def test_evaluate_is_the_same_law_on_every_backend(backend):
    lag = _lag(True)
    y, dx = lag.evaluate(0.0, [1.0], [3.0], params={"lag_tau": 4.0},
                         backend=backend)
    assert y.tolist() == [4.0] and dx.tolist() == [0.5]


def test_fast_law_falls_back_to_numpy_where_a_float_operation_raises():
    def law(t, x, u, p, m):
        return [m.exp(x[0])], [1.0 / x[0]]
    blk = LawSystem(law, inputs=[], outputs=["y"], states=["x"], name="b",
                    feedthrough=False)
    y, dx = blk.fast_law(0.0, [1000.0], [], {})      # math.exp overflows
    assert y == [np.inf] and dx == [0.001]
    y, dx = blk.fast_law(0.0, [0.0], [], {})         # division by zero
    assert y == [1.0] and dx == [np.inf]


def test_namespaces_share_every_name():
    names = {k for k in vars(FLOATS)}
    assert names == set(vars(NUMPY))
    if casadi_available():
        from avscctl.namespaces import casadi_namespace
        assert names == set(vars(casadi_namespace()))


def test_law_must_be_callable():
    with pytest.raises(TypeError, match="law must be callable"):
        LawSystem(None, inputs=[], outputs=["y"], name="b", feedthrough=False)


def test_float_path_sees_a_parameter_array_changed_in_place():
    def law(t, x, u, p, m):
        return [p["b_v"][0] * 2.0], []
    blk = LawSystem(law, inputs=[], outputs=["y"], name="b",
                    feedthrough=False, params={"b_v": np.array([1.0, 2.0])})
    p = blk.params
    assert blk.fast_law(0.0, [], [], p)[0] == [2.0]
    p["b_v"][0] = 5.0                         # the same array, new values
    assert blk.fast_law(0.0, [], [], p)[0] == [10.0]

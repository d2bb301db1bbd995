"""A user's own plant: known negative control gains, extra dynamics."""

import pathlib
import pickle
import re
import shutil
import sys

import control as ct
import numpy as np
import pandas as pd
import pytest

import avscctl
from avscctl.cli import main
from avscctl.config import ConfigError, apply_overrides, load_experiment
from avscctl.sweep import SweepSpec, load_sweep, run_sweep
from avscctl.controllers import coupled, decoupled, dsc
from avscctl.metrics import signal, tracking_metrics
from avscctl.namespaces import NUMPY
from avscctl.plants import MissingParameterError, pure_feedback
from avscctl.rbf import RBFNetwork
from avscctl.reference import sinusoid

T = np.linspace(0.0, 12.0, 1201)


def f2(xb, u):
    # the pendulum of issue 15: g_2 = 1 + 0.1 cos x1 + 0.15 u^2 > 0
    return (-9.8 * np.sin(xb[0]) - 0.5 * xb[1]
            + (1 + 0.1 * np.cos(xb[0])) * u + 0.05 * u ** 3)


# the same plant seen through a mirror: u -> -u flips g_2; x2 -> -x2 flips
# g_1 and g_2 (x2n' = -f2(x1, -x2n, u)); both flip g_1 only
PLANTS = {
    (1, 1): [lambda xb, x2: x2, f2],
    (1, -1): [lambda xb, x2: x2, lambda xb, u: f2(xb, -u)],
    (-1, -1): [lambda xb, x2: -x2,
               lambda xb, u: -f2([xb[0], -xb[1]], u)],
    (-1, 1): [lambda xb, x2: -x2,
              lambda xb, u: -f2([xb[0], -xb[1]], -u)],
}


def designs():
    # grids symmetric in x2, so a mirrored x2 meets the same bound
    z1 = RBFNetwork.grid([-1.5, -1.5], [1.5, 1.5], 5, 1.0)
    common = dict(k=3.0, gamma=0.5, sigma=0.05, delta=0.05)
    backstep = RBFNetwork.grid([-2, -3, 0, -1], [2, 3, 4, 1], 3, 2.0)
    return {"decoupled": decoupled([z1, backstep], **common),
            "coupled": coupled([z1, backstep], **common),
            "dsc": dsc([z1, RBFNetwork.grid([-2, -3], [2, 3], 5, 1.5)],
                       tau=0.01, **common)}


def run(plant, design, **kwargs):
    loop = avscctl.closed_loop(plant, design, sinusoid(0.5, 1.0, order=1),
                               **kwargs)
    resp = avscctl.simulate(loop, T, X0=avscctl.initial_state(loop, [0.2, 0.0]
                                                           + [0.0] * (
        plant.nstates - 2)), rtol=1e-9, atol=1e-11)
    return resp, tracking_metrics(resp, transient=6.0)


@pytest.mark.parametrize("kind", ["decoupled", "coupled", "dsc"])
@pytest.mark.parametrize("signs", [(1, -1), (-1, -1), (-1, 1)])
def test_negative_control_gains_track_as_their_mirror_image(kind, signs):
    design = designs()[kind]
    _, positive = run(pure_feedback(PLANTS[(1, 1)]), design)
    assert positive["max_abs_error"] < 0.05
    resp, mirrored = run(pure_feedback(PLANTS[signs], signs=signs), design)
    # the mirrored loop is the same loop: the same error, u flipped with
    # the sign of the last gain relative to the first
    assert mirrored["max_abs_error"] == pytest.approx(
        positive["max_abs_error"], rel=1e-5)
    assert mirrored["control_energy"] == pytest.approx(
        positive["control_energy"], rel=1e-5)
    # and the signs may be given to the design instead of the plant
    _, by_design = run(pure_feedback(PLANTS[signs]),
                       design.__class__(**{**design.__dict__,
                                           "signs": signs}))
    assert by_design["max_abs_error"] == pytest.approx(
        mirrored["max_abs_error"], rel=1e-9)


def test_a_negative_gain_without_its_sign_does_not_track():
    design = designs()["dsc"]
    plant = pure_feedback(PLANTS[(1, -1)])            # signs not declared
    try:
        _, metrics = run(plant, design)
    except avscctl.SimulationError:
        return
    assert metrics["max_abs_error"] > 0.5


def test_design_and_plant_signs_must_agree():
    design = dsc(designs()["dsc"].steps and [
        s.network for s in designs()["dsc"].steps], k=3.0, gamma=0.5,
        sigma=0.05, delta=0.05, tau=0.01, signs=(1, 1))
    plant = pure_feedback(PLANTS[(1, -1)], signs=(1, -1))
    with pytest.raises(ValueError, match="signs .* differ"):
        avscctl.closed_loop(plant, design, sinusoid(0.5, 1.0, order=1))
    with pytest.raises(ValueError, match="signs must be 2 values of"):
        dsc([s.network for s in design.steps], k=3.0, gamma=0.5, sigma=0.05,
            delta=0.05, tau=0.01, signs=(1, 0))


def lagged_plant(T_a=0.01, T_s=None):
    """The pendulum behind an actuator lag T_a (state ``ua``) and, with
    `T_s`, a first-order sensor filter on both states (``m1``, ``m2``): a
    plain python-control system, as a user would write it."""
    def update(t, x, u, params):
        x1, x2, ua = x[0], x[1], x[2]
        dx = [x2, f2([x1, x2], ua), (u[0] - ua) / T_a]
        if T_s is not None:
            dx += [(x1 - x[3]) / T_s, (x2 - x[4]) / T_s]
        return np.array(dx)

    def output(t, x, u, params):
        return np.array([x[i] for i in range(len(names))])

    names = ["theta", "omega", "ua"] + (["m1", "m2"] if T_s else [])
    return ct.nlsys(update, output, inputs=["u"], outputs=names,
                    states=names, name="pendulum")


def test_plants_with_actuator_and_sensor_dynamics():
    design = designs()["dsc"]
    _, ideal = run(pure_feedback(PLANTS[(1, 1)]), design)
    plant = lagged_plant()
    with pytest.raises(ValueError, match="measured=\\[...\\]"):
        avscctl.closed_loop(plant, design, sinusoid(0.5, 1.0, order=1))
    resp, lag = run(plant, design, measured=["theta", "omega"])
    assert lag["max_abs_error"] < 2 * ideal["max_abs_error"]
    # e is the measured theta minus the reference
    e = signal(resp, "theta") - signal(resp, "yd[0]")
    np.testing.assert_allclose(signal(resp, "e"), e, atol=1e-12)
    # with a sensor filter the design sees the filtered states only
    sensed = lagged_plant(T_s=0.002)
    resp, filt = run(sensed, design, measured=["m1", "m2"])
    true = signal(resp, "theta") - signal(resp, "yd[0]")
    after = T > 6.0
    assert np.max(np.abs(true[after])) < 3 * ideal["max_abs_error"]
    np.testing.assert_allclose(signal(resp, "e"),
                               signal(resp, "m1") - signal(resp, "yd[0]"),
                               atol=1e-12)
    # as an attribute of the plant too
    plant.measured = ("theta", "omega")
    _, again = run(plant, design)
    assert again["max_abs_error"] == pytest.approx(lag["max_abs_error"],
                                                   rel=1e-9)


@pytest.mark.parametrize("measured, message", [
    (["theta"], "measured names 1 output"),
    (["theta", "speed"], "does not output"),
    ("theta", "sequence of plant output names"),
])
def test_bad_measured_outputs_are_named(measured, message):
    with pytest.raises((TypeError, ValueError), match=message):
        avscctl.closed_loop(lagged_plant(), designs()["dsc"],
                            sinusoid(0.5, 1.0, order=1), measured=measured)


# --- a user's system in experiment files, runs and sweeps -----------------

EXAMPLE = pathlib.Path(__file__).parents[1] / "examples" / "user_system"


@pytest.fixture
def user_dir(tmp_path):
    # the user's module and files in a directory of their own
    for name in ("pendulum.py", "pendulum_dsc.toml", "pendulum_sweep.toml"):
        shutil.copy(EXAMPLE / name, tmp_path / name)
    return tmp_path


def test_avscctl_run_takes_a_users_system(user_dir, tmp_path, monkeypatch,
                                          capsys):
    monkeypatch.chdir(tmp_path.parent)          # paths relative to the file
    out = tmp_path / "out"
    assert main(["run", str(user_dir / "pendulum_dsc.toml"), "--out",
                 str(out)]) == 0
    metrics = pd.read_csv(out / "pendulum_dsc_metrics.csv").iloc[0]
    # the same system built by hand in Python
    sys.path.insert(0, str(user_dir))
    try:
        import pendulum as user
    finally:
        sys.path.remove(str(user_dir))
    loop = avscctl.closed_loop(user.pendulum(b=0.5), user.design(),
                               sinusoid(0.5, 1.0, order=1))
    resp = avscctl.simulate(loop, np.linspace(0, 20, 2001),
                            X0=avscctl.initial_state(loop, [0.2, 0.0]),
                            rtol=1e-8, atol=1e-10)
    by_hand = tracking_metrics(resp, transient=10.0)
    assert metrics["max_abs_error"] == pytest.approx(
        by_hand["max_abs_error"], rel=1e-6)
    assert metrics["max_abs_error"] < 0.01
    # overrides of its factory arguments and design fields
    sc = load_experiment(user_dir / "pendulum_dsc.toml")
    assert sc.name == "pendulum-dsc" and sc.plant_params == {"b": 0.5}
    other = apply_overrides(sc, {"plant.g": 5.0, "design.k": 4.0})
    assert other.system.plant.params["plant_g"] == 5.0
    assert [s.k for s in other.design.steps] == [4.0, 4.0]


@pytest.mark.slow
def test_a_users_system_sweeps_alike_on_a_pool_and_a_cluster(user_dir):
    spec = load_sweep(user_dir / "pendulum_sweep.toml")
    assert isinstance(spec.scenario, dict)
    assert spec.scenario["plant.factory"] == \
        f"{(user_dir / 'pendulum.py').resolve()}:pendulum"
    pickle.loads(pickle.dumps(spec))            # plain data for workers
    pool = run_sweep(spec, user_dir / "pool.csv", workers=2, progress=False)
    assert (pool["status"] == "ok").all() and len(pool) == 9
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1,
                                  processes=True, dashboard_address=None) \
            as cluster, distributed.Client(cluster) as client:
        on_dask = run_sweep(spec, user_dir / "dask.csv", client=client,
                            progress=False)
    pd.testing.assert_frame_equal(on_dask, pool)
    # delta sets the error, as on the CSTR
    by_delta = pool.groupby("design.delta")["max_abs_error"].max()
    assert by_delta.is_monotonic_increasing


def test_sweep_specs_check_their_scenario_when_built():
    with pytest.raises(ConfigError, match="unknown scenario 'pend-dsc'"):
        SweepSpec(scenario="pend-dsc", grid={"design.k": [1.0]})


@pytest.mark.parametrize("edit, message", [
    (('"pendulum.py:pendulum"', '"missing.py:pendulum"'),
     "plant.factory: plant .*missing.py:pendulum.*: no file"),
    (('"pendulum.py:pendulum"', '"pendulum.py:pendulm"'),
     "has no attribute 'pendulm'"),
    (('"pendulum.py:design"', '"pendulum.py:pendulum"'),
     "design.factory: .* must return a design"),
    # (a module the file may not name is refused before it is imported)
    (('"pendulum.py:pendulum"', '"no_such_module:pendulum"'),
     "'no_such_module' is none of these"),
    (('factory = "sinusoid"', 'factory = "sinus"'),
     "reference.factory: reference must be one of"),
    (('b = 0.5', 'bb = 0.5'), "plant.bb: unknown key"),
    (('horizon = 20.0\n', ''), "horizon: missing"),
])
def test_bad_user_systems_in_files_exit_2(user_dir, capsys, edit, message):
    path = user_dir / "pendulum_dsc.toml"
    old, new = edit
    text = path.read_text()
    assert old in text
    path.write_text(text.replace(old, new))
    assert main(["run", str(path), "--out", str(user_dir / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and re.search(message, err), err
    assert not (user_dir / "out").exists()


@pytest.mark.slow
def test_a_users_system_can_be_tuned_and_its_front_rerun(user_dir):
    from avscctl.tune import load_tune, run_tune
    path = user_dir / "tune.toml"
    path.write_text((user_dir / "pendulum_dsc.toml").read_text() + """
[tune]
objectives = ["max_abs_error", "control_energy"]
trials = 4
population = 4
[tune.settings]
"design.delta" = {low = 0.01, high = 0.2, log = true}
""")
    result = run_tune(load_tune(path), user_dir / "tuned", workers=1,
                      progress=False)
    assert (result.trials["status"] == "ok").all()
    row = result.front.iloc[0]
    sc = load_experiment(result.files["experiments"][0])
    assert sc.name == "pendulum-dsc"
    assert sc.run().metrics["max_abs_error"] == pytest.approx(
        row["max_abs_error"], rel=1e-9)


# --- errors that point the right way ---------------------------------------

def test_a_plant_function_returning_an_array_is_named():
    plant = pure_feedback([lambda xb, x2: np.array([x2, x2]), f2])
    with pytest.raises(ValueError, match=re.escape(
            "functions[0] must return one number, x[0]'")):
        run(plant, designs()["dsc"])


# not one number: a list, a tuple, an array of any size (size 1 too), and a
# function that uses xbar as a vector (on the float path xbar is a list:
# xb[:1] + x2 raised "can only concatenate list (not "float") to list")
NOT_ONE_NUMBER = {
    "list": (lambda xb, x2: [x2, x2], "list of length 2"),
    "list of one": (lambda xb, x2: [x2], "list of length 1"),
    "tuple": (lambda xb, x2: (x2,), "tuple of length 1"),
    "array of one": (lambda xb, x2: np.array([x2]),
                     r"ndarray of shape \(1,\)"),
    "xbar as a vector": (lambda xb, x2: xb[:1] + x2,
                         r"ndarray of shape \(1,\)"),
}
ONE_NUMBER_HINT = (r"return a scalar expression \(e.g. `x2`, not "
                   r"`np.array\(\[x2\]\)`")


@pytest.mark.parametrize("case", NOT_ONE_NUMBER)
@pytest.mark.parametrize("backend", ["casadi", "python"])
def test_a_plant_function_returning_a_vector_is_named_on_every_path(
        case, backend):
    f1, got = NOT_ONE_NUMBER[case]
    plant = pure_feedback([f1, f2])
    message = (re.escape("functions[0] must return one number, x[0]' (the "
                         "derivative of state 0), got ") + got + ".*"
               + ONE_NUMBER_HINT)
    with pytest.raises(ValueError, match=message):
        plant.dynamics(0.0, [0.2, 0.1], [1.0])
    with pytest.raises(ValueError, match=message):
        plant.evaluate(0.0, [0.2, 0.1], [1.0], backend="numpy")
    # as the README simulates a closed loop
    loop = avscctl.closed_loop(plant, designs()["dsc"],
                               sinusoid(0.5, 1.0, order=1))
    with pytest.raises(ValueError, match=message):
        avscctl.simulate(loop, np.linspace(0, 1, 11),
                         X0=avscctl.initial_state(loop, [0.2, 0.0]),
                         backend=backend)


@pytest.mark.parametrize("case", ["list", "list of one", "tuple",
                                  "array of one"])
def test_a_vector_traced_on_casadi_symbols_is_named(case):
    # (xb[:1] + x2 is a 1x1 symbol there: one number)
    f1, got = NOT_ONE_NUMBER[case]
    with pytest.raises(ValueError, match=r"functions\[0\] must return one "
                       r"number, .*got " + got):
        pure_feedback([f1, f2]).evaluate(0.0, [0.2, 0.1], [1.0],
                                         backend="casadi")


@pytest.mark.parametrize("f1", [
    lambda xb, x2: x2,                            # a float
    lambda xb, x2: np.float64(2.0) * x2,          # a numpy scalar
    lambda xb, x2: np.array(x2),                  # a 0-d array
    lambda xb, x2: 0,                             # an int
    lambda xb, x2: np.sum(xb ** 2) + x2,          # xbar as a vector, a scalar
], ids=["float", "numpy scalar", "0-d array", "int", "sum of xbar"])
def test_scalar_returns_work_on_every_backend(f1):
    plant = pure_feedback([f1, f2])
    x, u = [0.2, 0.1], [1.0]
    expected = f1(np.array(x[:1]), x[1])
    for backend in ("floats", "numpy", "casadi"):      # 1x1 SX on casadi
        y, dx = plant.evaluate(0.0, x, u, backend=backend)
        assert dx[0] == pytest.approx(expected, rel=1e-12), backend
    assert plant.dynamics(0.0, x, u)[0] == pytest.approx(expected,
                                                         rel=1e-12)
    # numpy rows of points: an array shaped like a state is one number each
    _, dx = plant.law(0.0, np.array([[0.2, 0.3], [0.1, 0.1]]),
                      np.array([[1.0, 1.0]]), plant.params, NUMPY)
    assert np.shape(dx[0]) in ((), (2,)) and np.shape(dx[1]) == (2,)


def test_a_missing_plant_parameter_names_the_function_and_the_parameters():
    def f2_mgl(xb, u, p):
        return -p["MgL"] * np.sin(xb[0]) - p["b"] * xb[1] + u

    plant = pure_feedback([lambda xb, x2: x2, f2_mgl],
                          params={"g": 9.8, "b": 0.5})
    message = (r"functions\[1\] reads parameter 'MgL', which the plant does "
               r"not have: its parameters are 'g', 'b' \(give it in "
               r"pure_feedback\(\.\.\., params=\{'MgL': \.\.\.\}\)")
    for call in (lambda: plant.dynamics(0.0, [0.2, 0.1], [1.0]),
                 lambda: plant.evaluate(0.0, [0.2, 0.1], [1.0],
                                        backend="casadi")):
        with pytest.raises(MissingParameterError, match=message) as info:
            call()
        assert isinstance(info.value, KeyError)
    # a close name is suggested
    plant = pure_feedback([lambda xb, u, p: p["bb"] * u], params={"b": 0.5})
    with pytest.raises(KeyError, match="did you mean 'b'\\?"):
        plant.dynamics(0.0, [0.2], [1.0])


def test_a_function_may_still_catch_keyerror_for_an_optional_parameter():
    def f(xb, u, p):
        try:
            c = p["c"]
        except KeyError:
            c = 2.0
        return c * u

    plant = pure_feedback([f], params={"b": 0.5})
    assert plant.dynamics(0.0, [0.2], [1.5])[0] == 3.0


def test_one_network_too_many_names_the_order():
    nets = [s.network for s in designs()["dsc"].steps]
    with pytest.raises(ValueError, match="design's order is its number of "
                       "networks, 3: is the plant of order 3"):
        dsc(nets + [nets[1]], k=3.0, gamma=0.5, sigma=0.05, delta=0.05,
            tau=0.01)


def test_simulate_refuses_unknown_and_non_positive_params():
    loop = avscctl.closed_loop(pure_feedback(PLANTS[(1, 1)]),
                               designs()["dsc"], sinusoid(0.5, 1.0, order=1))
    X0 = avscctl.initial_state(loop, [0.2, 0.0])
    with pytest.raises(ValueError, match="params names \\['step1_kk'\\].*"
                       "did you mean 'step1_k'"):
        avscctl.simulate(loop, [0, 1], X0=X0, params={"step1_kk": 3.0})
    for key in ("step2_gamma", "filter1_tau"):
        with pytest.raises(ValueError, match=re.escape(
                f"params['{key}'] must be > 0")):
            avscctl.simulate(loop, [0, 1], X0=X0, params={key: -0.1})
    with pytest.raises(ValueError, match="must be finite"):
        avscctl.simulate(loop, [0, 1], X0=X0, params={"step1_k": np.nan})
    # a user's python-control block may read undeclared keys: a warning
    lag = lagged_plant()
    loop = avscctl.closed_loop(lag, designs()["dsc"],
                               sinusoid(0.5, 1.0, order=1),
                               measured=["theta", "omega"])
    with pytest.warns(UserWarning, match="passed on to every block"):
        avscctl.simulate(loop, [0, 0.1], X0=avscctl.initial_state(
            loop, [0.2, 0, 0]), params={"T_a": 0.01})

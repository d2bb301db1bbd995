"""Output feedback: a design fed with an observer's estimates of y and its
derivatives (closed_loop(..., observer=), the cstr-dsc-output scenario)."""

import pathlib
import warnings

import numpy as np
import pytest

import avscctl
from avscctl.config import ConfigError, apply_overrides, get_value
from avscctl.controllers import dsc
from avscctl.controllers.observed import ObservedDesign
from avscctl.observers import high_gain_observer, observer_from
from avscctl.plants import cstr
from avscctl.rbf import RBFNetwork
from avscctl.reference import sinusoid


def _sampled_over_continuous(sc, dt):
    # max |e| of the true output after the transient, the controller
    # sampled at dt, over the continuous controller's
    loop = sc.closed_loop(dt=dt)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        resp = avscctl.simulate(loop, sc.timepts,
                                X0=avscctl.initial_state(loop, sc.x0))
    late = resp.time > sc.transient
    sampled = np.max(np.abs(sc.true_error(resp, loop)[late]))
    return sampled / _run(sc).metrics["max_abs_error"]


def _run(sc):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return sc.run()


@pytest.mark.parametrize("name", ["cstr-dsc-output", "cstr-decoupled-output",
                                  "cstr-coupled-output",
                                  "cstr-dsc-integral-output"])
def test_cstr_tracks_from_y_alone(name):
    # issue 25: only y measured, no noise: max |e| after 20 s below 0.01
    # (the full-state designs give 0.0057-0.0079); every kind, with and
    # without integral action
    sc = avscctl.scenario(name)
    result = _run(sc)
    assert result.metrics["max_abs_error"] < 0.01
    assert result.metrics["max_abs_u"] < 200
    loop = sc.system
    for name in ("xhat[0]", "xhat[1]", "xi[0]", "xi[1]"):
        assert name in loop.output_labels
    # the controller reads y (through the observer) and the reference,
    # never the plant's states
    read = {s for blk in loop.design.blocks() for s in blk.input_labels}
    assert not read & {"x[0]", "x[1]"}
    assert "y" in read


@pytest.mark.parametrize("seed", [0, 3])
@pytest.mark.slow
def test_cstr_tracks_from_y_alone_under_the_robustness_noise(seed):
    # issue 25: under the robustness study's 0.5 % noise on y (std 0.0025,
    # band-limited to 50 rad/s) max |e| of the true output after 20 s
    # below 0.01 with peak |u| <= 200 (the full-state designs give
    # 0.012-0.013 with noise on every state, the noise study); seeds 0 and
    # 3 (0.0088, 0.0092 measured) of five
    from avscctl.plants.perturbations import Perturbation
    sc = avscctl.scenario("cstr-dsc-output").replace(perturbations=(
        Perturbation("measurement_noise", {"std": [0.0025, 0.0025, 0.015],
                                           "seed": seed}),))
    result = _run(sc)
    resp = result.response
    late = resp.time > sc.transient
    true_error = np.max(np.abs(sc.true_error(resp)[late]))
    assert true_error < 0.01
    assert result.metrics["max_abs_u"] <= 200
    assert result.metrics["max_abs_error"] == pytest.approx(true_error)
    # the noise did reach the loop: the measured error is the noisy one,
    # and the true error is above the noise-free run's (0.0037)
    from avscctl.metrics import signal
    assert np.max(np.abs(signal(resp, "e")[late])) > true_error
    assert true_error > 0.006


@pytest.mark.parametrize("noisy, bound", [(False, 0.005), (True, 0.01)])
@pytest.mark.slow
def test_cstr_tracks_from_y_alone_through_levants_differentiator(noisy,
                                                                 bound):
    # the same design fed by Levant's differentiator (order 1, L = 20,
    # smoothed at 1e-4): 0.0038 without noise, 0.0088 under the 0.5 %
    # noise on y (L = 1 diverges under it: too slow)
    from avscctl.plants.perturbations import Perturbation
    sc = avscctl.scenario("cstr-dsc-output").replace(observer={
        "type": "levant", "order": 1, "lipschitz": 20.0,
        "resolution": 1e-4, "bounds": [1.0, 0.3]})
    if noisy:
        sc = sc.replace(perturbations=(Perturbation(
            "measurement_noise", {"std": [0.0025, 0.0025, 0.015]}),))
    result = _run(sc)
    assert result.metrics["max_abs_error"] < bound
    assert result.metrics["max_abs_u"] <= 200
    assert "zeta[1]" in sc.system.output_labels


def test_the_observer_estimates_y_and_its_derivative_in_the_loop():
    # after the observer's transient xhat[0] is y and xhat[1] is y' (the
    # derivative of the simulated y, a second method) to O(epsilon)
    sc = avscctl.scenario("cstr-dsc-output")
    loop = sc.system
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        resp = avscctl.simulate(loop, sc.timepts, X0=sc.initial_state,
                                rtol=1e-9, atol=1e-11)
    out = dict(zip(loop.output_labels, resp.outputs))
    late = resp.time > 5
    assert np.max(np.abs(out["xhat[0]"] - out["y"])[late]) < 1e-3
    dy = np.gradient(out["y"], resp.time)
    assert np.max(np.abs(out["xhat[1]"] - dy)[late][5:-5]) < 5e-3


@pytest.mark.slow
def test_the_sampled_controller_and_its_c_read_y_alone(tmp_path):
    sc = avscctl.scenario("cstr-dsc-output")
    design = sc.system.design
    ctrl = design.controller(1e-3)
    assert sorted(ctrl.inputs) == ["y", "yd[0]", "yd[1]"]
    assert "observer_xi[0]" in ctrl.state_labels
    from avscctl.export import export_controller
    files = export_controller(design, 1e-3, tmp_path, name="cstr_output")
    header = pathlib.Path(files["header"]).read_text()
    assert "observer_xi[0], observer_xi[1]" in header
    # the sampled loop at 1 ms tracks as the continuous one: its true error
    # within 5 % of the continuous error (issue 25; 1.000 measured)
    assert abs(_sampled_over_continuous(sc, 1e-3) - 1) < 0.05


def test_observer_keys_of_an_experiment():
    sc = avscctl.scenario("cstr-dsc-output")
    assert get_value(sc, "observer.epsilon") == 0.004
    new = apply_overrides(sc, {"observer.epsilon": 0.05})
    assert new.observer["epsilon"] == 0.05
    block = observer_from(new.observer)
    assert block.params["observer_epsilon"] == 0.05
    with pytest.raises(ConfigError, match="observer.radius"):
        apply_overrides(sc, {"observer.radius": 1.0})
    with pytest.raises(ConfigError, match="observer.epsilon"):
        apply_overrides(sc, {"observer.epsilon": -1.0})
    # a scenario without an observer has no observer keys
    with pytest.raises(ConfigError, match="observer.epsilon"):
        apply_overrides(avscctl.scenario("cstr-dsc"),
                        {"observer.epsilon": 0.05})


def test_bad_observers_are_refused_by_name():
    nets = [RBFNetwork.grid([0, 0], [1, 1], 3, 0.5)] * 2
    design = dsc(nets, k=1.0, gamma=0.5, sigma=0.05, delta=0.05, tau=0.02)
    with pytest.raises(ValueError, match=r"gives 1 estimates \('xhat\[0\]',\); "
                       r"the dsc design of order 2 reads 2"):
        ObservedDesign(design, high_gain_observer(1, 0.1), "y")
    with pytest.raises(ValueError, match="lacks \\['speed'\\]"):
        avscctl.closed_loop(cstr(), design, sinusoid(order=1),
                            observer=high_gain_observer(2, 0.1),
                            measured=["speed"])
    with pytest.raises(ValueError, match="one plant output"):
        avscctl.closed_loop(cstr(), design, sinusoid(order=1),
                            observer=high_gain_observer(2, 0.1),
                            measured=["y", "x[0]"])
    with pytest.raises(ValueError, match="observer type must be one of"):
        observer_from({"type": "kalman"})


def test_the_command_line_exports_the_observed_controller(tmp_path, capsys):
    # (it exported the full-state design of the scenario before)
    from avscctl.cli import main
    code = main(["export", "cstr-dsc-output", "--dt", "0.001", "--out",
                 str(tmp_path)])
    out = capsys.readouterr().out
    assert code == 0 and "inputs y, yd[0], yd[1]" in out


def test_a_diverging_output_feedback_loop_fails_fast_naming_y():
    # the observer saturates its estimates, so they never leave the
    # networks' compact set: the measured y carries the first estimate's
    # bound (a third-order plant from y alone with gains that diverge: it
    # took 10 s to fail when only a non-finite derivative stopped it)
    import time

    from avscctl.plants import third_order
    nets = [RBFNetwork.grid([-1.5] * 2, [1.5] * 2, 5, 1.0),
            RBFNetwork.grid([-2] * 2, [2] * 2, 5, 1.5),
            RBFNetwork.grid([-3] * 3, [3] * 3, 4, 2.0)]
    design = dsc(nets, k=[1.0, 2.0, 5.0], gamma=0.05, sigma=0.05,
                 delta=0.05, tau=(0.05, 0.05))
    loop = avscctl.closed_loop(third_order(), design,
                               sinusoid(0.5, 1.0, order=1),
                               observer=high_gain_observer(3, 0.02,
                                                           bounds=[5.0] * 3))
    assert "y" in loop.envelope.bounds
    start = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        resp = avscctl.simulate(loop, np.linspace(0, 30, 3001),
                                X0=avscctl.initial_state(loop, [0.2, 0, 0]),
                                ignore_errors=True)
    assert time.perf_counter() - start < 30
    assert not resp.success and "output 'y' reached the bound" in resp.message


@pytest.mark.slow
def test_the_epsilon_sweep_example_runs_its_slowest_observer(tmp_path):
    # examples/sweeps/cstr_output_epsilon.toml: the observer's epsilon is a
    # sweep key, the noise a [perturbations.noise] table of the file; the
    # fastest and the slowest observer of its grid
    from avscctl.sweep.run import run_task, tasks
    from avscctl.sweep.spec import load_sweep
    root = pathlib.Path(__file__).resolve().parents[1]
    spec = load_sweep(root / "examples" / "sweeps" / "cstr_output_epsilon.toml")
    todo = tasks(spec)
    assert [t["overrides"]["observer.epsilon"] for t in todo] == [
        0.001, 0.002, 0.004, 0.01, 0.02, 0.03, 0.05]
    assert all(t["base"]["perturbations.noise.kind"] == "measurement_noise"
               for t in todo)
    fast, slow = run_task(todo[0]), run_task(todo[-1])
    # under the noise (0.0087 measured, 0.0037 without), a slow observer
    # lags y'' inside step 2 until the loop diverges
    assert 0.006 < fast["max_abs_error"] < 0.01
    assert slow["status"] == "diverged"


def test_the_filters_start_at_alpha_of_the_started_observer():
    # initial_state: the observer starts at the measured y, and the DSC
    # filter, which reads the observer's estimate, at alpha_1(0) of that
    # estimate (it started from the observer's zero state before)
    sc = avscctl.scenario("cstr-dsc-output")
    loop = sc.system
    X = avscctl.initial_state(loop, sc.x0)
    state = dict(zip(loop.state_labels, X))
    out = dict(zip(loop.output_labels,
                   loop.output(0.0, X, np.zeros(loop.ninputs))))
    assert state["observer_xi[0]"] == out["y"] == sc.x0[0]
    assert out["xhat[0]"] == out["y"]
    assert state["filter1_omega[0]"] == pytest.approx(out["alpha[0]"],
                                                      abs=1e-15)
    assert out["alpha[0]"] != pytest.approx(0.0, abs=1e-3)


@pytest.mark.parametrize("name", ["third-order-dsc-output",
                                  "third-order-decoupled-output",
                                  "third-order-coupled-output"])
def test_the_third_order_plant_tracks_from_y_alone(name):
    # issue 25: only y measured: bounded signals and max |e| after the
    # transient below 0.02 (0.0158, 0.0153, 0.0155 measured); the
    # controller reads y, never x_2 or x_3
    sc = avscctl.scenario(name)
    result = _run(sc)
    assert result.metrics["max_abs_error"] < 0.02
    resp = result.response
    assert np.all(np.isfinite(resp.states))
    assert result.metrics["max_abs_u"] < 20
    from avscctl.metrics import signal
    late = resp.time > sc.transient
    assert np.max(np.abs(signal(resp, "u")[late])) < 2   # no chattering
    read = {s for blk in sc.system.design.blocks() for s in blk.input_labels}
    assert not read & {"x[0]", "x[1]", "x[2]"} and "y" in read


@pytest.mark.slow
def test_the_third_order_output_loop_sampled_at_1_ms():
    # within 5 % of the continuous error (+2 % measured)
    sc = avscctl.scenario("third-order-dsc-output")
    assert abs(_sampled_over_continuous(sc, 1e-3) - 1) < 0.05


def test_starts_that_never_settle_are_refused():
    # a start reading its own block's output through another block: the
    # walks alternate for ever (a = 1 - a); refused, naming the state
    import control as ct

    from avscctl.law import LawSystem
    from avscctl.loop import _started

    def law(t, x, u, p, m):
        return [x[0]], None if u is None else [u[0] - x[0]]
    a = LawSystem(law, inputs=["v"], outputs=["a"], states=["s"], name="a",
                  feedthrough=False, start=lambda t, x, u, p, m: [u[0]])
    b = ct.nlsys(None, lambda t, x, u, p: [1.0 - u[0]], inputs=["a"],
                 outputs=["v"], name="b")
    loop = ct.interconnect([a, b], inputs=[], outlist=["a.a"], outputs=["y"],
                           name="cycle")
    with pytest.raises(ValueError, match="starts do not settle.*a_s"):
        _started(loop, np.zeros(1), 0.0)
    # a start that settles: v = 1 + 0 a
    b2 = ct.nlsys(None, lambda t, x, u, p: [1.0 + 0.0 * u[0]], inputs=["a"],
                  outputs=["v"], name="b")
    ok = ct.interconnect([a, b2], inputs=[], outlist=["a.a"], outputs=["y"],
                         name="fine")
    assert _started(ok, np.zeros(1), 0.0).tolist() == [1.0]

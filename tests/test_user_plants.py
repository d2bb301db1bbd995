"""A user's own plant: known negative control gains, extra dynamics."""

import control as ct
import numpy as np
import pytest

import avscctl
from avscctl.controllers import coupled, decoupled, dsc
from avscctl.metrics import signal, tracking_metrics
from avscctl.plants import pure_feedback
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
    resp = avscctl.simulate(loop, T, avscctl.initial_state(loop, [0.2, 0.0]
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
        return np.array(list(x))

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

"""avscctl.simulate as a drop-in for control.input_output_response.

The systems replay python-control 0.10.2's own examples (cruise control
with a PI controller and anti-windup, MRAC by the MIT rule, predator-prey),
built here, and blocks whose feedthrough a probe would miss: a switch that
engages at t = 2 and a dead zone.
"""

import warnings

import control as ct
import numpy as np
import pytest

from avscctl import simulate
from avscctl.simulation import AlgebraicLoopError

MATCHED = dict(solve_ivp_method="RK45",
               solve_ivp_kwargs=dict(rtol=1e-10, atol=1e-12))


def _agree(ours, theirs, rel=1e-7):
    """Same time points, outputs within `rel` of their range."""
    np.testing.assert_array_equal(ours.time, theirs.time)
    y1, y2 = np.atleast_2d(ours.outputs), np.atleast_2d(theirs.outputs)
    scale = np.maximum(np.ptp(y2, axis=1, keepdims=True), 1e-12)
    assert np.max(np.abs(y1 - y2) / scale) < rel


# --- the cruise control of python-control's examples (cruise.py) ----------

def _vehicle():
    def update(t, x, u, p):
        v, throttle, gear, theta = x[0], np.clip(u[0], 0, 1), u[1], u[2]
        # engine torque at the motor speed of the gear, drag, rolling,
        # gravity on the slope (the example's numbers)
        omega = [40, 25, 16, 12, 10][int(gear) - 1] * v
        torque = 190 * (1 - 0.4 * (omega / 420 - 1) ** 2)
        force = [40, 25, 16, 12, 10][int(gear) - 1] * throttle * torque
        drag = 0.5 * 1.3 * 0.32 * 2.4 * abs(v) * v
        roll = 9.8 * 1600 * 0.01 * np.sign(v)
        return [(force - drag - roll - 1600 * 9.8 * np.sin(theta)) / 1600]
    return ct.nlsys(update, None, inputs=["u", "gear", "theta"],
                    outputs=["v"], states=["v"], name="vehicle")


def _pi_antiwindup():
    def update(t, z, u, p):
        v, vref = u[0], u[1]
        u_raw = p["kp"] * (vref - v) + p["ki"] * z[0]
        u_sat = np.clip(u_raw, 0, 1)
        return [(vref - v) + p["kaw"] / p["ki"] * (u_sat - u_raw)]

    def output(t, z, u, p):
        return [np.clip(p["kp"] * (u[1] - u[0]) + p["ki"] * z[0], 0, 1)]
    return ct.nlsys(update, output, inputs=["v", "vref"], outputs=["u"],
                    states=["z"], name="control",
                    params={"kp": 0.5, "ki": 0.1, "kaw": 2.0})


def test_cruise_control_with_pi_and_anti_windup():
    loop = ct.interconnect([_vehicle(), _pi_antiwindup()],
                           inplist=["control.vref", "vehicle.gear",
                                    "vehicle.theta"],
                           inputs=["vref", "gear", "theta"],
                           outlist=["vehicle.v", "control.u"],
                           outputs=["v", "u"], name="cruise")
    T = np.linspace(0, 25, 251)
    # a hill from t = 5 s, as in the example; gear 4, 20 m/s set point
    theta = np.where(T > 5, 4 * np.pi / 180, 0.0)
    U = [20.0, 4.0, theta]                  # a list of scalars and a row
    X0 = [20.0, 0.0]
    ours = simulate(loop, T, U, X0, **MATCHED)
    theirs = ct.input_output_response(loop, T, U, X0, **MATCHED)
    _agree(ours, theirs)
    assert ours.outputs[0, -1] == pytest.approx(theirs.outputs[0, -1])
    # python-control's keyword aliases and return_x
    t, y, x = simulate(loop, T=T, U=U, X0=X0, return_x=True, **MATCHED)
    np.testing.assert_allclose(y, ours.outputs)
    assert x.shape == (2, T.size)


# --- feedthrough that a probe at random points would miss ------------------

def _lag():
    # x' = -x + u, y = x: its output function traces and ignores u
    return ct.nlsys(lambda t, x, u, p: -x + u, lambda t, x, u, p: x,
                    inputs=["u"], outputs=["y"], states=1, name="lag")


def _pi():
    return ct.nlsys(lambda t, x, u, p: [u[0] - u[1]],
                    lambda t, x, u, p: [2.0 * (u[0] - u[1]) + x[0]],
                    inputs=["r", "y"], outputs=["v"], states=1, name="pi")


def test_an_engage_switch_is_feedthrough_after_t_2():
    # v passes only from t = 2: probed before t = 2 it looks static
    switch = ct.nlsys(None, lambda t, x, u, p: u if t >= 2 else 0 * u,
                      inputs=["v"], outputs=["u"], name="switch")
    loop = ct.interconnect([_pi(), switch, _lag()], inplist=["pi.r"],
                           inputs=["r"], outlist=["lag.y"], outputs=["y"])
    T = np.linspace(0, 10, 201)
    ours = simulate(loop, T, 5.0, 0.0, **MATCHED)
    theirs = ct.input_output_response(loop, T, 5.0, 0.0, **MATCHED)
    _agree(ours, theirs, rel=1e-6)
    assert ours.outputs[-1] == pytest.approx(5.1455, abs=1e-3)  # engaged
    # the default (compiled where it can) path agrees as well
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        default = simulate(loop, T, 5.0, 0.0, rtol=1e-9, atol=1e-11)
    _agree(default, theirs, rel=1e-5)


def test_a_dead_zone_between_controller_and_plant():
    def dead(t, x, u, p):
        v = u[0]
        return [np.where(abs(v) < 0.5, 0.0, v - 0.5 * np.sign(v))]
    zone = ct.nlsys(None, dead, inputs=["v"], outputs=["u"], name="zone")
    loop = ct.interconnect([_pi(), zone, _lag()], inplist=["pi.r"],
                           inputs=["r"], outlist=["lag.y", "zone.u"],
                           outputs=["y", "u"])
    T = np.linspace(0, 10, 201)
    ours = simulate(loop, T, 1.0, 0.0, **MATCHED)
    theirs = ct.input_output_response(loop, T, 1.0, 0.0, **MATCHED)
    _agree(ours, theirs, rel=1e-6)


def test_a_cycle_through_unreadable_blocks_is_refused_by_name():
    # two switches feeding each other: a real algebraic loop
    a = ct.nlsys(None, lambda t, x, u, p: u if t >= 0 else 0 * u,
                 inputs=["b"], outputs=["a"], name="a")
    b = ct.nlsys(None, lambda t, x, u, p: 0.5 * u, inputs=["a"],
                 outputs=["b"], name="b")
    loop = ct.interconnect([a, b], outlist=["a.a"], outputs=["y"])
    with pytest.raises(AlgebraicLoopError, match="algebraic loop through "
                       "blocks .*'a' cannot be read") as err:
        simulate(loop, [0, 1], 0.0, 0.0)
    assert isinstance(err.value, RuntimeError)      # as in python-control


# --- MRAC by the MIT rule (python-control's mrac_siso_mit.py) --------------

def test_mrac_by_the_mit_rule():
    a, b, am, bm, gam = -1.0, 0.5, 2.0, 2.0, 1.0

    def update(t, x, u, p):
        # states: plant y, model ym, filtered signals, theta1, theta2
        y, ym, uf, yf, th1, th2 = x
        r = u[0]
        uc = th1 * r - th2 * y
        e = y - ym
        return [-a * y + b * uc, -am * ym + bm * r, -am * uf + am * r,
                -am * yf + am * y, -gam * uf * e, gam * yf * e]

    sys = ct.nlsys(update, lambda t, x, u, p: [x[0], x[1], x[4], x[5]],
                   inputs=["r"], outputs=["y", "ym", "th1", "th2"],
                   states=6, name="mrac")
    T = np.linspace(0, 60, 601)
    r = np.sign(np.sin(2 * np.pi * T / 20))         # square wave
    ours = simulate(sys, T, r, 0.0, **MATCHED)
    theirs = ct.input_output_response(sys, T, r, 0.0, **MATCHED)
    _agree(ours, theirs, rel=1e-6)


# --- predator-prey, sized by python-control from X0 and the functions -----

def _predprey(t, x, u, p):
    H, L = x
    # the example's numbers: b=0.02, d=0.01, c=0.4, k=50, r=1.6, a=3.2
    dH = 1.6 * H * (1 - H / 50) - 3.2 * H * L / (0.4 + H)
    dL = 0.02 * 3.2 * H * L / (0.4 + H) * 50 - 0.01 * 50 * L
    return [dH, dL]


def test_undeclared_sizes_are_inferred_as_python_control_does():
    sys = ct.nlsys(_predprey, None)                    # no counts at all
    T = np.linspace(0, 20, 201)
    X0 = [10.0, 10.0]
    ours = simulate(sys, T, 0.0, X0, **MATCHED)
    theirs = ct.input_output_response(sys, T, 0.0, X0, **MATCHED)
    _agree(ours, theirs, rel=1e-6)
    assert ours.outputs.shape == (2, T.size)


def test_x0_and_u_forms_of_python_control():
    sys = ct.nlsys(lambda t, x, u, p: [-x[0] + u[0], -x[1] + u[1]],
                   None, inputs=2, states=2, name="two")
    T = np.linspace(0, 2, 21)
    ref = ct.input_output_response(sys, T, [1.0, 2.0], [0.5, 0.0],
                                   **MATCHED)
    # a column X0; U as a list of scalars
    col = simulate(sys, T, [1.0, 2.0], np.array([[0.5], [0.0]]), **MATCHED)
    _agree(col, ref)
    # a short X0 is padded with zeros, with python-control's warning
    with pytest.warns(UserWarning, match="X0 too short; padding with zeros"):
        short = simulate(sys, T, [1.0, 2.0], [0.5], **MATCHED)
    _agree(short, ref)
    # a row and a scalar
    rows = simulate(sys, T, [np.ones(T.size), 2.0], [0.5, 0.0], **MATCHED)
    _agree(rows, ref)
    # evaluation times within T
    some = simulate(sys, T, [1.0, 2.0], [0.5, 0.0], t_eval=T[::5],
                    **MATCHED)
    np.testing.assert_array_equal(some.time, T[::5])
    np.testing.assert_allclose(some.outputs, ref.outputs[:, ::5],
                               rtol=1e-7, atol=1e-9)


def test_the_old_positional_order_is_refused_clearly():
    loop = ct.interconnect([_lag(), ct.nlsys(
        None, lambda t, x, u, p: [1.0 - u[0]], inputs=["y"], outputs=["u"],
        name="k")], outlist=["lag.y"], outputs=["y"])
    assert loop.ninputs == 0
    with pytest.raises(ValueError, match=r"python-control's order \(sys, "
                       r"T, U, X0\); give the initial state as X0="):
        simulate(loop, [0, 1], [0.5, 0.0])       # X0 where U goes
    ours = simulate(loop, [0, 1], X0=[0.5], **MATCHED)
    theirs = ct.input_output_response(loop, [0, 1], X0=[0.5], **MATCHED)
    assert ours.outputs.shape == theirs.outputs.shape == (1, 2)
    _agree(ours, theirs)


# --- vehicle steering with gain scheduling (steering-gainsched.py) --------

def test_vehicle_steering_with_gain_scheduling():
    wheelbase, ref_point = 3.0, 1.5

    def vehicle_update(t, x, u, p):
        v, delta = u[0], np.clip(u[1], -0.5, 0.5)
        alpha = np.arctan2(ref_point * np.tan(delta), wheelbase)
        return [v * np.cos(x[2] + alpha), v * np.sin(x[2] + alpha),
                v / ref_point * np.sin(alpha)]

    vehicle = ct.nlsys(vehicle_update, lambda t, x, u, p: x,
                       inputs=["v", "delta"], outputs=["x", "y", "theta"],
                       states=3, name="vehicle")
    # LQR gains of the linearisation about straight driving at each speed
    speeds = np.array([2.0, 5.0, 10.0, 20.0])
    gains = []
    for vs in speeds:
        A = [[0, 0, 0], [0, 0, vs], [0, 0, 0]]
        B = [[1, 0], [0, ref_point * vs / wheelbase], [0, vs / wheelbase]]
        K, _, _ = ct.lqr(A, B, np.diag([1, 10, 1]), np.diag([1, 1]))
        gains.append(np.asarray(K))
    gains = np.array(gains)

    def control_output(t, x, u, p):
        xd, ud, xs = u[0:3], u[3:5], u[5:8]
        # the gains interpolated at the desired speed
        K = np.array([[np.interp(ud[0], speeds, gains[:, i, j])
                       for j in range(3)] for i in range(2)])
        return ud - K @ (xs - xd)

    control = ct.nlsys(None, control_output,
                       inputs=["xd", "yd", "thetad", "vd", "deltad",
                               "x", "y", "theta"], outputs=["v", "delta"],
                       name="control")
    loop = ct.interconnect([vehicle, control],
                           inplist=["control.xd", "control.yd",
                                    "control.thetad", "control.vd",
                                    "control.deltad"],
                           inputs=["xd", "yd", "thetad", "vd", "deltad"],
                           outlist=["vehicle.x", "vehicle.y", "control.v",
                                    "control.delta"],
                           outputs=["x", "y", "v", "delta"], name="steer")
    T = np.linspace(0, 10, 201)
    vd = np.where(T < 5, 10.0, 5.0)                  # a change of speed
    xd = np.cumsum(np.r_[0, vd[:-1] * np.diff(T)])   # straight, y = 0
    U = [xd, 0.0, 0.0, vd, 0.0]
    X0 = [0.0, -2.0, 0.0]                           # 2 m off the lane
    ours = simulate(loop, T, U, X0, **MATCHED)
    theirs = ct.input_output_response(loop, T, U, X0, **MATCHED)
    _agree(ours, theirs, rel=1e-6)
    assert abs(ours.outputs[1, -1]) < 0.05            # back on the lane


# --- MRAC by Lyapunov (python-control's mrac_siso_lyapunov.py) ------------

@pytest.mark.slow
def test_mrac_by_lyapunov():
    a, b, am, bm, gam = -1.0, 0.5, 2.0, 2.0, 1.0

    def update(t, x, u, p):
        y, ym, th1, th2 = x
        r = u[0]
        e = y - ym
        uc = th1 * r - th2 * y
        return [-a * y + b * uc, -am * ym + bm * r, -gam * r * e,
                gam * y * e]

    sys = ct.nlsys(update, lambda t, x, u, p: x, inputs=["r"],
                   outputs=["y", "ym", "th1", "th2"], states=4, name="mrac")
    T = np.linspace(0, 100, 1001)
    r = np.sign(np.sin(2 * np.pi * T / 20))
    ours = simulate(sys, T, r, 0.0, **MATCHED)
    theirs = ct.input_output_response(sys, T, r, 0.0, **MATCHED)
    _agree(ours, theirs, rel=1e-6)
    # it adapts: the model-following error shrinks
    e = np.abs(ours.outputs[0] - ours.outputs[1])
    assert e[T > 80].max() < 0.5 * e[T < 20].max()


# --- PVTOL with an estimator (python-control's pvtol examples) ------------

@pytest.mark.slow
def test_pvtol_with_an_estimator_and_state_feedback():
    m, J, r, g, c = 4.0, 0.0475, 0.25, 9.8, 0.05

    def update(t, x, u, p):
        th, F1, F2 = x[2], u[0], u[1]
        return [x[3], x[4], x[5],
                (F1 * np.cos(th) - F2 * np.sin(th) - c * x[3]) / m,
                (F1 * np.sin(th) + F2 * np.cos(th) - m * g - c * x[4]) / m,
                r * F1 / J]

    pvtol = ct.nlsys(update, lambda t, x, u, p: x[0:3], inputs=["F1", "F2"],
                     outputs=["x", "y", "theta"], states=6, name="pvtol")
    ue = np.array([0.0, m * g])
    lin = ct.linearize(pvtol, np.zeros(6), ue)
    K, _, _ = ct.lqr(lin, np.eye(6), np.eye(2))
    est = ct.create_estimator_iosystem(
        lin, np.diag([1e-4] * 2), np.diag([1e-4] * 3),
        measurement_labels=["x", "y", "theta"], control_labels=["F1", "F2"],
        name="est")
    _, loop = ct.create_statefbk_iosystem(
        pvtol, K, estimator=est, xd_labels=[f"xd[{i}]" for i in range(6)],
        ud_labels=["ud[0]", "ud[1]"])
    assert loop.nstates == 48            # plant, estimate, covariance
    T = np.linspace(0, 5, 101)
    U = [1.0, 0, 0, 0, 0, 0, *ue]       # move 1 m sideways
    X0 = np.zeros(loop.nstates)
    ours = simulate(loop, T, U, X0, **MATCHED)
    theirs = ct.input_output_response(loop, T, U, X0, **MATCHED)
    _agree(ours, theirs, rel=1e-9)
    assert theirs.outputs[0, -1] == pytest.approx(1.0, abs=0.3)

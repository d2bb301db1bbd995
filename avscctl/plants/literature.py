"""Plants from the literature, in pure-feedback form, that no scenario
here was tuned on: the designs' test of a plant a user brings."""

from __future__ import annotations

from .. import _checks
from .pure_feedback import PureFeedbackPlant, pure_feedback

__all__ = ["flexible_joint", "magnetic_levitation", "three_tank",
           "dc_motor_link", "fifth_order_chain"]


def _joint_link(xb, x3, p, m):
    # link: I q1'' = -MgL sin q1 - k (q1 - q2)
    return (-p["MgL"] * m.sin(xb[0]) - p["k"] * (xb[0] - x3)) / p["I"]


def _joint_motor(xb, u, p):
    # motor: J q2'' = k (q1 - q2) + u
    return (p["k"] * (xb[0] - xb[2]) + u) / p["J"]


def flexible_joint(*, MgL: float = 5.0, I: float = 1.0,  # noqa: E741
                   J: float = 1.0, k: float = 40.0,
                   name: str = "plant") -> PureFeedbackPlant:
    """Single-link robot with a flexible joint (Spong, 1987).

    ``x = (q1, q1', q2, q2')``, link angle and speed, motor angle and
    speed: ``x1' = x2``, ``x2' = (-MgL sin x1 - k (x1 - x3)) / I``,
    ``x3' = x4``, ``x4' = (k (x1 - x3) + u) / J``, ``y = x1``. A
    strict-feedback plant whose hidden gains are 1, ``k / I``, 1 and
    ``1 / J``: with the defaults, step 2's is 40 and the others 1. No
    scenario here was tuned on it.

    Parameters
    ----------
    MgL : float
        Gravity torque of the link (N m), >= 0.
    I, J : float
        Link and motor inertias (kg m^2), > 0.
    k : float
        Joint stiffness (N m/rad), > 0.
    name : str
        Block name.

    Returns
    -------
    PureFeedbackPlant
    """
    params = {"MgL": _checks.positive("MgL", MgL, allow_zero=True),
              "I": _checks.positive("I", I), "J": _checks.positive("J", J),
              "k": _checks.positive("k", k)}
    return pure_feedback([lambda xb, x2: x2, _joint_link,
                          lambda xb, x4: x4, _joint_motor],
                         params=params, name=name, key="flexible-joint")


def _levitation_ball(xb, x3, p, m):
    # m y'' = -k y' + m g - L0 a i^2 / (2 (a + y)^2)
    return (p["grav"] - p["k"] * xb[1] / p["m"]
            - p["L0"] * p["a"] * x3 * x3 / (2 * p["m"] * (p["a"] + xb[0]) ** 2))


def _levitation_coil(xb, u, p):
    # d(L(y) i)/dt = -R i + v with L(y) = L1 + L0 / (1 + y / a):
    # L(y) i' = -R i + v + L0 a i y' / (a + y)^2
    a, y = p["a"], xb[0]
    inductance = p["L1"] + p["L0"] * a / (a + y)
    return (-p["R"] * xb[2] + u
            + p["L0"] * a * xb[2] * xb[1] / (a + y) ** 2) / inductance


def magnetic_levitation(*, m: float = 0.1, k: float = 0.001,
                        grav: float = 9.81, a: float = 0.05,
                        L0: float = 0.01, L1: float = 0.02, R: float = 1.0,
                        name: str = "plant") -> PureFeedbackPlant:
    """Ball levitated by an electromagnet, with coil dynamics (Khalil,
    *Nonlinear Systems*, 3rd ed., 2002, exercise 1.18: the model and the
    values of its numerical part as we read them).

    ``x = (y, y', i)``: the ball's distance below the magnet (m), its speed
    and the coil current (A); input the coil voltage ``v``.
    ``x1' = x2``,
    ``x2' = g - k x2 / m - L0 a x3^2 / (2 m (a + x1)^2)``,
    ``x3' = (-R x3 + v + L0 a x3 x2 / (a + x1)^2) / (L1 + L0 a / (a + x1))``.
    Pure-feedback (step 2 is quadratic in the current) with the hidden gain
    ``g_2 = -L0 a x3 / (m (a + x1)^2)``: **negative**, and nonzero only
    while the current is: the chain structure holds on ``x1 > -a``,
    ``x3 > 0``, so the plant declares ``signs = (1, -1, 1)`` and a
    reference must keep the ball below the magnet with current flowing
    (e.g. ``y_d = 0.05 + 0.01 sin t``; at rest at 0.05 m the current is
    ``sqrt(2 m g (a + y)^2 / (L0 a)) = 6.26`` A).

    Parameters
    ----------
    m : float
        Ball mass (kg), > 0.
    k : float
        Viscous friction (N s/m), >= 0.
    grav : float
        Gravity (m/s^2), > 0.
    a, L0, L1 : float
        Inductance model ``L(y) = L1 + L0 / (1 + y / a)``: m, H, H; > 0.
    R : float
        Coil resistance (ohm), > 0.
    name : str

    Returns
    -------
    PureFeedbackPlant
    """
    params = {"m": _checks.positive("m", m),
              "k": _checks.positive("k", k, allow_zero=True),
              "grav": _checks.positive("grav", grav),
              "a": _checks.positive("a", a), "L0": _checks.positive("L0", L0),
              "L1": _checks.positive("L1", L1), "R": _checks.positive("R", R)}
    return pure_feedback([lambda xb, x2: x2, _levitation_ball,
                          _levitation_coil], params=params, signs=(1, -1, 1),
                         name=name, key="magnetic-levitation")


def _torricelli(level, area, p, m):
    # outflow through an orifice: a sqrt(2 g h)
    return area * m.sqrt(2 * p["grav"] * level)


def _tank_1(xb, x2, p, m):
    # A h1' = a2 sqrt(2 g h2) - a1 sqrt(2 g h1)
    return (_torricelli(x2, p["a2"], p, m)
            - _torricelli(xb[0], p["a1"], p, m)) / p["A"]


def _tank_2(xb, x3, p, m):
    return (_torricelli(x3, p["a3"], p, m)
            - _torricelli(xb[1], p["a2"], p, m)) / p["A"]


def _tank_3(xb, u, p, m):
    # A h3' = k_p u - a3 sqrt(2 g h3)
    return (p["kp"] * u - _torricelli(xb[2], p["a3"], p, m)) / p["A"]


def three_tank(*, A: float = 28.0, a1: float = 0.071, a2: float = 0.071,
               a3: float = 0.071, kp: float = 3.33, grav: float = 981.0,
               name: str = "plant") -> PureFeedbackPlant:
    """Three gravity-drained tanks in cascade, the pump filling the top one
    (tank and orifice values of Johansson, "The quadruple-tank process",
    IEEE Trans. Control Syst. Technol. 8(3), 2000: lower tanks, cm and s).

    ``x = (h1, h2, h3)`` (cm), ``u`` the pump voltage (V); tank 3 drains
    into tank 2, tank 2 into tank 1, tank 1 out; ``y = h1``:
    ``A x1' = a2 sqrt(2 g x2) - a1 sqrt(2 g x1)``,
    ``A x2' = a3 sqrt(2 g x3) - a2 sqrt(2 g x2)``,
    ``A x3' = kp u - a3 sqrt(2 g x3)``.
    Pure-feedback, non-affine in the levels, with hidden gains
    ``g_i = a_{i+1} sqrt(2 g) / (2 A sqrt(x_{i+1}))`` (> 0, and finite only
    for ``x_{i+1} > 0``) and ``kp / A``: keep the levels positive (e.g.
    ``y_d = 10 + 1 sin(0.1 t)`` cm; 10 cm needs about 3.0 V).

    Parameters
    ----------
    A : float
        Tank cross-section (cm^2), > 0.
    a1, a2, a3 : float
        Outlet areas (cm^2), > 0.
    kp : float
        Pump gain (cm^3 / (V s)), > 0.
    grav : float
        Gravity (cm/s^2), > 0.
    name : str

    Returns
    -------
    PureFeedbackPlant
    """
    params = {key: _checks.positive(key, value) for key, value in
              dict(A=A, a1=a1, a2=a2, a3=a3, kp=kp, grav=grav).items()}
    return pure_feedback([_tank_1, _tank_2, _tank_3], params=params,
                         name=name, key="three-tank")


def _motor_link(xb, x3, p, m):
    # M q'' + B q' + N sin q = I  (torque constant folded into N, M, B)
    return (x3 - p["B"] * xb[1] - p["N"] * m.sin(xb[0])) / p["M"]


def _motor_armature(xb, u, p):
    # L I' = V - R I - K_B q'
    return (u - p["R"] * xb[2] - p["KB"] * xb[1]) / p["L"]


def dc_motor_link(*, M: float = 1.0, B: float = 1.0, N: float = 10.0,
                  L: float = 0.1, R: float = 1.0, KB: float = 0.2,
                  name: str = "plant") -> PureFeedbackPlant:
    """Single-link robot turned by a brush DC motor, armature dynamics
    included (the model of Dawson, Carroll and Schneider, "Integrator
    backstepping control of a brush DC motor turning a robotic load", IEEE
    Trans. Control Syst. Technol. 2(3), 1994; the values here are ours, in
    normalised units).

    ``x = (q, q', I)``, ``u`` the armature voltage: ``x1' = x2``,
    ``x2' = (x3 - B x2 - N sin x1) / M``, ``x3' = (u - R x3 - KB x2) / L``.
    Strict-feedback, hidden gains 1, ``1 / M`` and ``1 / L`` (1, 1, 10).

    Parameters
    ----------
    M, B, N : float
        Inertia, damping and gravity load of the link; M > 0, B, N >= 0.
    L, R, KB : float
        Armature inductance and resistance (> 0) and back-emf (>= 0).
    name : str

    Returns
    -------
    PureFeedbackPlant
    """
    params = {"M": _checks.positive("M", M),
              "B": _checks.positive("B", B, allow_zero=True),
              "N": _checks.positive("N", N, allow_zero=True),
              "L": _checks.positive("L", L), "R": _checks.positive("R", R),
              "KB": _checks.positive("KB", KB, allow_zero=True)}
    return pure_feedback([lambda xb, x2: x2, _motor_link, _motor_armature],
                         params=params, name=name, key="dc-motor-link")


def _chain_step(i):
    # x_i' = c_i (x_{i+1} + x_{i+1}^3 / 10) + 0.5 sin(x_1 .. x_i sum)
    def f(xb, x_next, p, m):
        drift = 0.5 * m.sin(sum(xb[j] for j in range(i + 1)))
        return p[f"c{i + 1}"] * (x_next + x_next ** 3 / 10) + drift
    return f


def fifth_order_chain(*, gains=(0.1, 1.0, 5.0, 20.0, 50.0),
                      name: str = "plant") -> PureFeedbackPlant:
    """A fifth-order pure-feedback chain whose hidden gains span 0.1 to 50.

    ``x_i' = c_i (x_{i+1} + x_{i+1}^3 / 10) + 0.5 sin(x_1 + .. + x_i)``
    (``x_6 = u``), so ``g_i = c_i (1 + 3 x_{i+1}^2 / 10) >= c_i``. Ours,
    built after the non-affine chains of the pure-feedback literature (Wang,
    Huang, "Adaptive neural network control for a class of uncertain
    nonlinear systems in pure-feedback form", Automatica 38, 2002, uses
    ``x + x^3/5``-type terms): what it tests is a ladder of hidden gains
    over nearly three decades, which none of the thesis plants has.

    Parameters
    ----------
    gains : sequence of 5 float
        ``c_1..c_5`` (> 0).
    name : str

    Returns
    -------
    PureFeedbackPlant
    """
    c = _checks.vector("gains", gains, length=5, positive=True)
    params = {f"c{i + 1}": float(v) for i, v in enumerate(c)}
    return pure_feedback([_chain_step(i) for i in range(5)], params=params,
                         name=name, key="fifth-order-chain")

"""Marine shafting: a chain of N masses and springs (methods.md section 5).

Mass 1 is the propeller, mass N the engine driven by ``u``. State order
``(theta_1, omega_1, .., theta_N, omega_N)``:

    theta_j' = omega_j
    J_1 omega_1' = k_1 (theta_2 - theta_1) - c_1 omega_1 - l(t) Q(omega_1)
                   - F(omega_1) + d_1
    J_j omega_j' = k_j (theta_{j+1} - theta_j) - k_{j-1} (theta_j - theta_{j-1})
                   - c_j omega_j - F(omega_j) + d_j
    J_N omega_N' = u - k_{N-1} (theta_N - theta_{N-1}) - c_N omega_N
                   - F(omega_N) + d_N

with ``l(t)`` the propeller loss factor (ventilation, emergence).
"""

from dataclasses import dataclass

import control as ct
import numpy as np

from .. import _checks
from .pure_feedback import prefixed

__all__ = ["PropellerLoad", "Friction", "LoadDrop", "ShaftingPlant",
           "shafting"]

_FLOAT = np.dtype(float)


@dataclass(frozen=True)
class PropellerLoad:
    """Propeller torque ``Q(w) = kQ |w| w`` (Wageningen form at bollard pull)."""

    kQ: float = 0.25

    def __post_init__(self):
        _checks.positive("kQ", self.kQ, allow_zero=True)

    def __call__(self, w):
        return self.kQ * np.abs(w) * w


@dataclass(frozen=True)
class Friction:
    """Smooth Coulomb plus viscous friction ``F(w) = Fc tanh(w/ws) + b w``."""

    Fc: float = 0.5
    ws: float = 0.1
    b: float = 0.02

    def __post_init__(self):
        _checks.positive("Fc", self.Fc, allow_zero=True)
        _checks.positive("ws", self.ws)
        _checks.positive("b", self.b, allow_zero=True)

    def __call__(self, w):
        return self.Fc * np.tanh(w / self.ws) + self.b * w


@dataclass(frozen=True)
class LoadDrop:
    """Loss factor that drops to `factor` at `start` for `duration` seconds.

    ``duration=None`` keeps the drop to the end of the run.
    """

    start: float
    factor: float
    duration: float = None

    def __post_init__(self):
        _checks.finite("start", self.start)
        f = _checks.positive("factor", self.factor, allow_zero=True)
        if f > 1:
            raise ValueError(f"factor must be in [0, 1], got {f}")
        if self.duration is not None:
            _checks.positive("duration", self.duration)

    def __call__(self, t):
        end = np.inf if self.duration is None else self.start + self.duration
        return self.factor if self.start <= t < end else 1.0


class ShaftingPlant(ct.NonlinearIOSystem):
    """N-mass shafting chain as a python-control block (built by `shafting`).

    Attributes
    ----------
    n_masses : int
    inertias, stiffness, damping : ndarray
        The values the block was built with (also in ``params`` as
        ``{name}_J``, ``{name}_k``, ``{name}_c``).
    """

    def __init__(self, updfcn, outfcn, *, n_masses, inertias, stiffness,
                 damping, **kwargs):
        super().__init__(updfcn, outfcn, **kwargs)
        self.n_masses = n_masses
        self.inertias = inertias
        self.stiffness = stiffness
        self.damping = damping


def _default_inertias(n):
    # Propeller 0.5, engine 1.0, intermediate flywheels 0.3 (methods.md 7)
    return [0.5] + [0.3] * (n - 2) + [1.0]


def _default_stiffness(n):
    return [50.0] + [80.0] * (n - 2)


def _model(what, value, default):
    if value == "default":
        return default
    if value is not None and not callable(value):
        raise TypeError(f"{what} must be callable, None or 'default', "
                        f"got {value!r}")
    return value


def shafting(n_masses=2, *, inertias=None, stiffness=None, damping=0.05,
             load="default", friction="default", load_factor=None,
             disturbances=False, name="plant"):
    """Build the N-mass marine shafting plant.

    Parameters
    ----------
    n_masses : int
        Number of masses ``N >= 2``; mass 1 is the propeller, mass N the
        engine.
    inertias : float or array_like, shape (N,), optional
        ``J_j > 0`` in kg m^2. Default ``(0.5, 1.0)`` for N = 2, else
        ``(0.5, 0.3, .., 0.3, 1.0)``.
    stiffness : float or array_like, shape (N-1,), optional
        Shaft stiffness ``k_j > 0`` in N m/rad. Default 50 for the first
        section and 80 for the others.
    damping : float or array_like, shape (N,)
        Bearing damping to ground ``c_j >= 0``.
    load : callable, None or "default"
        Propeller torque ``Q(omega_1)``; default ``PropellerLoad(0.25)``.
    friction : callable, None or "default"
        Friction torque ``F(omega_j)`` on every mass; default
        ``Friction(0.5, 0.1, 0.02)``.
    load_factor : float or callable, optional
        Propeller loss factor ``l(t)`` in [0, 1] multiplying ``Q``; a constant
        or a function of time such as `LoadDrop`.
    disturbances : bool
        Add inputs ``d[0]..d[N-1]``: disturbance torques on each mass.
    name : str
        Block name, also the parameter prefix.

    Returns
    -------
    ShaftingPlant
        Inputs ``u`` (and ``d[j]``); outputs ``y`` (propeller speed
        ``omega_1``) and ``x[0]..x[2N-1]``. Attributes ``fast_law`` and
        ``vectorized_output`` (see `avscctl.simulate`); its update function
        evaluates the same float form as ``fast_law``, the friction and
        load models as given (``F`` on an ndarray of the N speeds).

    Raises
    ------
    ValueError
        If a count, inertia or stiffness is not positive, a damping is
        negative, a length does not match `n_masses`, or a value is NaN/inf.

    Examples
    --------
    >>> shaft = shafting()
    >>> shaft.state_labels
    ['x[0]', 'x[1]', 'x[2]', 'x[3]']
    """
    N = _checks.count("n_masses", n_masses, minimum=2)
    J = _checks.vector("inertias", _default_inertias(N) if inertias is None
                       else inertias, length=N, positive=True)
    k = _checks.vector("stiffness", _default_stiffness(N) if stiffness is None
                       else stiffness, length=N - 1, positive=True)
    c = _checks.vector("damping", damping, length=N, positive=True,
                       allow_zero=True)
    Q = _model("load", load, PropellerLoad())
    F = _model("friction", friction, Friction())
    if load_factor is None:
        load_factor = 1.0
    if not callable(load_factor):
        lf = _checks.positive("load_factor", load_factor, allow_zero=True)
        if lf > 1:
            raise ValueError(f"load_factor must be in [0, 1], got {lf}")
    prefix = f"{name}_"
    kJ, kk, kc = prefix + "J", prefix + "k", prefix + "c"

    # Q(omega_1): the kQ |w| w of PropellerLoad on floats (abs is exact,
    # so equal to its numpy form); any other model on a numpy scalar.
    if type(Q) is PropellerLoad:
        kQ = Q.kQ

        def _load(w):
            return kQ * abs(w) * w
    else:
        def _load(w):
            return float(Q(np.float64(w)))

    if type(F) is Friction:
        Fc, ws, b = F.Fc, F.ws, F.b

        def friction(omega):
            # Fc tanh(w/ws) + b w: Python floats but for np.tanh, on the N
            # speeds at once (math.tanh rounds differently), so equal to
            # F(omega) bit for bit
            th = np.tanh([w / ws for w in omega]).tolist()
            return [Fc * tj + b * w for tj, w in zip(th, omega)]
    else:
        def friction(omega):
            # any other model on an ndarray of the N speeds
            f = np.asarray(F(np.array(omega, dtype=float)), dtype=float)
            return np.broadcast_to(f, (N,)).tolist()

    def floats(v, n):
        # a parameter as n floats, broadcast as numpy would (ndarray, list
        # or scalar)
        if type(v) is np.ndarray and v.dtype is _FLOAT and v.shape == (n,):
            return v.tolist()
        return np.broadcast_to(np.asarray(v, dtype=float), (n,)).tolist()

    def rhs_floats(t, x, u, params):
        # The equations, per mass in this order: springs added, then
        # subtracted, u, friction, load, disturbance; then / J. On Python
        # floats, or on numpy scalars (rhs)
        J, k, c = (floats(params[kJ], N), floats(params[kk], N - 1),
                   floats(params[kc], N))
        theta, omega = x[0::2], x[1::2]
        spring = [kj * (theta[j + 1] - theta[j]) for j, kj in enumerate(k)]
        f = friction(omega) if F is not None else None
        if Q is not None:
            lf = load_factor(t) if callable(load_factor) else load_factor
            load = lf * _load(omega[0])
        dx = [0.0] * (2 * N)
        dx[0::2] = omega                      # theta_j' = omega_j
        for j in range(N):
            tq = -c[j] * omega[j]
            if j < N - 1:
                tq += spring[j]
            if j:
                tq -= spring[j - 1]
            if j == N - 1:
                tq += u[0]
            if f is not None:
                tq -= f[j]
            if j == 0 and Q is not None:
                tq -= load
            if disturbances:
                tq += u[1 + j]
            dx[2 * j + 1] = tq / J[j]         # J_j omega_j' = torque_j
        return dx

    def rhs(t, x, u, params):
        # x, u: sequences of floats; numpy where a float operation raises
        try:
            return rhs_floats(t, x, u, params)
        except (ArithmeticError, ValueError):
            # the same operations on numpy scalars: inf or NaN (with a
            # warning) where Python floats raise, e.g. a zero inertia
            dx = rhs_floats(t, list(map(np.float64, x)),
                            list(map(np.float64, u)), params)
            return [float(v) for v in dx]

    def updfcn(t, x, u, params):
        # python-control's entry: the float form, so that simulate (which
        # calls fast_law) and python-control integrate one ODE
        return np.array(rhs(t, np.asarray(x, dtype=float).tolist(),
                            np.asarray(u, dtype=float).tolist(), params))

    def outfcn(t, x, u, params):
        # y = omega_1, then the state (one point or columns of points)
        return np.concatenate((x[1:2], x))

    def fast_law(t, x, u, params):
        # simulate's entry: lists of floats; u None for the output only
        y = [x[1], *x]
        if u is None:
            return y, None
        return y, rhs(t, x, u, params)

    states = [f"x[{i}]" for i in range(2 * N)]
    inputs = ["u"] + ([f"d[{j}]" for j in range(N)] if disturbances else [])
    plant = ShaftingPlant(
        updfcn, outfcn, n_masses=N, inertias=J, stiffness=k, damping=c,
        inputs=inputs, outputs=["y"] + states, states=states,
        params=prefixed(name, {"J": J, "k": k, "c": c}), name=name)
    plant.fast_law, plant.vectorized_output = fast_law, True
    return plant

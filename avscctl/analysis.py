"""Operating points, linearisation, steps about an operating point, modes.

Wraps python-control where it falls short: `control.find_operating_point`
returns ``None`` states when its solver fails, and `control.linearize` uses
a forward difference (about 1e-5 off); here a failed search raises and the
default linearisation is a central difference.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import control as ct
import numpy as np
import scipy.linalg
import scipy.optimize
from numpy.typing import ArrayLike

from . import _checks, _pycontrol
from .plants.shafting import stiffness_matrix
from .simulation.backends import Unavailable

if TYPE_CHECKING:
    import pandas as pd             # on first use: a command starts sooner

    from .plants.shafting import ShaftingPlant

__all__ = ["operating_point", "settle", "linearize", "step_about",
           "StepAboutResult", "natural_frequencies", "steady_rotation",
           "OperatingPointError", "Linearization"]


class Linearization(ct.StateSpace):
    """A `control.StateSpace` from `linearize`, saying how it was made.

    Our own subclass, so that no attribute is set on python-control's
    objects; everything python-control does with a ``StateSpace`` works
    (its operations return plain ``StateSpace`` systems).

    Parameters
    ----------
    *args, **kwargs
        As `control.StateSpace` takes them (``A, B, C, D``, names).
    method : {"exact", "central", "forward"}, optional
        How the Jacobians were taken (`linearize`).

    Attributes
    ----------
    method : str or None
    """

    def __init__(self, *args: Any, method: str | None = None,
                 **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.method = method


class OperatingPointError(RuntimeError):
    """The search for an operating point did not converge."""


def _state_vector(sys, x, what="x0"):
    return _checks.vector(what, x, length=sys.nstates)


def _input_vector(sys, u, what="u0"):
    if u is None:
        return np.zeros(sys.ninputs)
    return _checks.vector(what, u, length=sys.ninputs)


def operating_point(sys: ct.NonlinearIOSystem, x0: ArrayLike,
                    u0: ArrayLike | None = None, *,
                    y0: ArrayLike | None = None, t: float = 0.0,
                    params: dict[str, Any] | None = None,
                    tol: float = 1e-8) -> ct.OperatingPoint:
    """Find an equilibrium of `sys` and raise if there is none nearby.

    Parameters
    ----------
    sys : control.NonlinearIOSystem
    x0 : array_like, shape (nstates,)
        Initial guess of the state.
    u0 : array_like, shape (ninputs,), optional
        The input held fixed (or, with `y0`, the initial guess of the input);
        zero by default.
    y0 : array_like, shape (noutputs,), optional
        Required outputs; the input is then solved for as well. Entries that
        are NaN are left free.
    t : float
        Time at which the dynamics are evaluated.
    params : dict, optional
        Parameter values overriding the block's own.
    tol : float
        Largest accepted norm of the state derivative (and output error).

    Returns
    -------
    control.OperatingPoint
        With ``states``, ``inputs``, ``outputs`` and the solver ``result``.

    Raises
    ------
    OperatingPointError
        If the root finders (`ROOT_METHODS`, in turn) all fail or leave a
        residual above `tol`; the message gives each one's residual or
        message.
    ValueError
        If a vector has the wrong length or is not finite.

    Examples
    --------
    >>> from avscctl.plants import cstr
    >>> op = operating_point(cstr(), [0.45, 2.7], [0.0])
    >>> round(float(op.states[0]), 4)
    0.4472
    """
    x_start = _state_vector(sys, x0)
    u_start = _input_vector(sys, u0)
    tol = _checks.positive("tol", tol)
    kwargs: dict[str, Any] = {}
    y_target = None
    if y0 is not None:
        y_target = np.asarray(y0, dtype=float)
        if y_target.shape != (sys.noutputs,):
            raise ValueError(f"y0 must have length {sys.noutputs}, "
                             f"got shape {y_target.shape}")
        free = np.isnan(y_target)
        kwargs = dict(outputs=np.where(free, 0.0, y_target),
                      output_indices=[int(i) for i in np.flatnonzero(~free)])
        if free.any():
            kwargs["input_indices"] = []
    failures = []
    for method in ROOT_METHODS:
        op, why = _root(sys, x_start, u_start, t, params, tol, y_target,
                        method, kwargs)
        if why is None:
            return op
        failures.append(f"{method}: {why}")
    raise OperatingPointError(
        f"no operating point of {sys.name!r} found from "
        f"x0={x_start.tolist()}, u0={u_start.tolist()}: "
        + "; ".join(failures))


#: Root finders of `operating_point`, in order: python-control's default
#: (Powell's hybrid method), then Levenberg-Marquardt, which keeps its steps
#: bounded where the hybrid method's leave the finite numbers (the AVSC
#: laws' |z| near the resting third-order loop).
ROOT_METHODS = ("hybr", "lm")


def _root(sys, x0, u0, t, params, tol, y0, method, kwargs):
    """One root search: ``(op, None)``, or ``(None, why it failed)``."""
    try:
        with np.errstate(all="ignore"):
            op = ct.find_operating_point(sys, x0, u0, t=t, params=params,
                                         return_result=True,
                                         root_method=method, **kwargs)
    except (RuntimeError, FloatingPointError, ValueError) as err:
        # python-control evaluates the loop at the root finder's points:
        # a NaN there shows up as an "algebraic loop"
        return None, f"the search left the finite numbers ({err})"
    result = op.result
    message = " ".join(str(result.message).split())     # scipy's: lines
    if op.states is None or not np.all(np.isfinite(op.states)):
        return None, message
    from .simulation.evaluation import Evaluation
    ev = Evaluation(sys, params)        # the root checked by our own
    residual = np.linalg.norm(ev.derivative(t, op.states, op.inputs))
    if y0 is not None:
        out = ev.outputs(t, op.states, op.inputs)
        residual = max(residual, np.linalg.norm(
            np.where(np.isnan(y0), 0.0, out - np.nan_to_num(y0))))
    if not result.success or residual > tol:
        return None, f"residual {residual:.3g} > tol {tol:g} ({message})"
    return op, None


def settle(sys: ct.NonlinearIOSystem, x0: ArrayLike,
           u0: ArrayLike | None = None, *, T: float = 300.0,
           params: dict[str, Any] | None = None, tol: float = 1e-6,
           rtol: float = 1e-9, atol: float = 1e-11,
           return_end: bool = False
           ) -> ct.OperatingPoint | tuple[ct.OperatingPoint, np.ndarray]:
    """Operating point reached by simulating with a constant input.

    A closed loop's equilibrium (adapted psi_i, filter states) is hard to
    guess; simulating to steady state and polishing the end point with
    `operating_point` finds the one the loop actually settles to.

    Parameters
    ----------
    sys : control.NonlinearIOSystem
    x0 : array_like, shape (nstates,)
        Initial state of the simulation.
    u0 : array_like, shape (ninputs,), optional
        The constant input (zero by default).
    T : float
        Simulated time before polishing.
    params : dict, optional
    tol : float
        Accepted residual of the polished point.
    rtol, atol : float
        Solver tolerances of the simulation.
    return_end : bool
        Also return the state at the end of the run (how far it is from
        the polished point says whether the loop came to rest there).

    Returns
    -------
    control.OperatingPoint
        Or ``(point, end_state)`` with `return_end`.

    Raises
    ------
    OperatingPointError
        If the end of the run is not near an equilibrium (the loop
        oscillates or drifts).
    """
    from .simulation import simulate
    x0 = _state_vector(sys, x0)
    u0 = _input_vector(sys, u0)
    T = _checks.positive("T", T)
    end = simulate(sys, np.linspace(0.0, T, 301), X0=x0, U=u0, params=params,
                   rtol=rtol, atol=atol).states[:, -1]
    op = operating_point(sys, end, u0, params=params, tol=tol)
    return (op, end) if return_end else op


def _point(sys, op):
    if isinstance(op, ct.OperatingPoint):
        x, u = op.states, op.inputs
    else:
        try:
            x, u = op
        except (TypeError, ValueError):
            raise TypeError("op must be a control.OperatingPoint or a pair "
                            f"(x, u), got {op!r}") from None
    return _state_vector(sys, x, "op.states"), _input_vector(sys, u,
                                                            "op.inputs")


def _jacobian(fun, z, eps, method):
    # Column j: derivative of fun along z_j, step scaled by |z_j|
    f0 = fun(z)
    J = np.empty((f0.size, z.size))
    for j in range(z.size):
        h = eps * max(1.0, abs(z[j]))
        dz = np.zeros_like(z)
        dz[j] = h
        if method == "central":
            J[:, j] = (fun(z + dz) - fun(z - dz)) / (2 * h)
        else:
            J[:, j] = (fun(z + dz) - f0) / h
    return J


def _exact_jacobians(sys, t, x, u):
    """``(F, G)``: the Jacobians of the state derivative and of the outputs
    in ``[x, u]``, asked of the compiled backend's runner (`Unavailable`
    where it cannot trace the system)."""
    from .simulation.backends import Request, prepare
    from .simulation.plan import Plan
    plan = Plan(sys, u.size)
    held = np.repeat(u.reshape(-1, 1), 2, axis=1)
    request = Request(np.array([t, t + 1.0]), x, held, lambda s: u, None,
                      1e-8, 1e-10, np.inf)
    return prepare("casadi", sys, plan, request).jacobians(t, x, u)


def linearize(sys: ct.NonlinearIOSystem,
              op: ct.OperatingPoint | tuple[ArrayLike, ArrayLike], *,
              method: str | None = None, eps: float | None = None,
              t: float = 0.0, params: dict[str, Any] | None = None,
              name: str | None = None) -> ct.StateSpace:
    """Linearise `sys` about an operating point.

    Parameters
    ----------
    sys : control.NonlinearIOSystem
    op : control.OperatingPoint or (x, u)
        The point; it need not be an equilibrium.
    method : {None, "exact", "central", "forward"}
        ``"exact"``: the Jacobians of the loop traced into CasADi (the
        compiled path of `avscctl.simulate`), exact to rounding.
        ``"central"``: central differences (error O(eps^2)); ``"forward"``:
        forward differences (O(eps), as `control.linearize`). None (the
        default): exact where CasADi is installed and every block traces,
        central differences otherwise.
    eps : float, optional
        Relative step of the differences; default ``6e-6`` for central
        (cube root of machine epsilon) and ``1.5e-8`` for forward.
    t : float
    params : dict, optional
    name : str, optional
        Name of the result; default ``sys.name + "$linearized"``.

    Returns
    -------
    Linearization
        A `control.StateSpace`: ``A, B, C, D`` with the state, input and
        output names of `sys`; its ``method`` says which method gave it.

    Raises
    ------
    ValueError
        If `method` is unknown, or ``"exact"`` and `sys` does not trace
        (the message names the block).

    Examples
    --------
    >>> from avscctl.plants import cstr
    >>> lin = linearize(cstr(), ([0.4472, 2.7520], [0.0]))
    >>> lin.input_labels, lin.state_labels
    (['u'], ['x[0]', 'x[1]'])
    """
    if method not in (None, "exact", "central", "forward"):
        raise ValueError("method must be None, 'exact', 'central' or "
                         f"'forward', got {method!r}")
    if eps is not None:
        eps = _checks.positive("eps", eps)
    x, u = _point(sys, op)
    n = sys.nstates
    _pycontrol.apply_params(sys, params)
    z = np.concatenate((x, u))
    F: Any = None
    G: Any = None
    if method in (None, "exact"):
        try:
            F, G = _exact_jacobians(sys, t, x, u)
            method = "exact"
        except (Unavailable, NotImplementedError) as err:
            if method == "exact":
                raise ValueError(f"method 'exact' cannot linearise "
                                 f"{sys.name!r}: {err}") from None
            method = "central"
    if F is None:
        if eps is None:
            eps = 6e-6 if method == "central" else 1.5e-8

        # the package's own evaluation (each block once), not
        # python-control's sweeps
        from .simulation.evaluation import Evaluation
        ev = Evaluation(sys, params)

        def rhs(z):
            return ev.derivative(t, z[:n], z[n:])

        def out(z):
            return ev.outputs(t, z[:n], z[n:])

        F = _jacobian(rhs, z, eps, method) if n else np.zeros((0, z.size))
        G = _jacobian(out, z, eps, method)
    return Linearization(F[:, :n], F[:, n:], G[:, :n], G[:, n:],
                         states=sys.state_labels, inputs=sys.input_labels,
                         outputs=sys.output_labels,
                         name=name or f"{sys.name}$linearized",
                         method=method)


def _index(labels, key, what):
    if isinstance(key, str):
        if key not in labels:
            raise ValueError(f"{what} {key!r} is not one of {labels}")
        return labels.index(key)
    idx = _checks.count(what, key, minimum=0)
    if idx >= len(labels):
        raise ValueError(f"{what} index must be < {len(labels)}, got {idx}")
    return idx


@dataclass
class StepAboutResult:
    """Response to a step about an operating point and its metrics.

    Attributes
    ----------
    response : control.TimeResponseData
        Nonlinear response, outputs and states in absolute values.
    metrics : dict
        From `control.step_info` on the output deviation: ``RiseTime``,
        ``SettlingTime``, ``Overshoot``, ``Peak``, ``SteadyStateValue``...,
        plus ``gain`` (final deviation / du).
    operating_point : tuple of ndarray
        ``(x, u)`` of the operating point.
    """

    response: ct.TimeResponseData
    metrics: dict
    operating_point: tuple = field(repr=False)

    def to_pandas(self) -> pd.DataFrame:
        """Metrics as a one-row `pandas.DataFrame`."""
        import pandas as pd
        return pd.DataFrame([self.metrics])


def step_about(sys: ct.NonlinearIOSystem,
               op: ct.OperatingPoint | tuple[ArrayLike, ArrayLike],
               du: float, T: float, *, input: int | str = 0,
               output: int | str = 0,
               params: dict[str, Any] | None = None, n_points: int = 1000,
               method: str | None = None, rtol: float = 1e-8,
               atol: float = 1e-10, settling_threshold: float = 0.02,
               rise_limits: tuple[float, float] = (0.1, 0.9)
               ) -> StepAboutResult:
    """Response of `sys` to an input step of size `du` about `op`.

    python-control's `step_response` steps a nonlinear system from 0 to 1;
    this starts at the operating point and steps its input by `du`.

    Parameters
    ----------
    sys : control.NonlinearIOSystem
    op : control.OperatingPoint or (x, u)
    du : float
        Step size (non-zero).
    T : float
        Horizon in seconds.
    input, output : int or str
        Which input is stepped and which output is measured.
    params : dict, optional
    n_points : int
        Number of time points.
    method : str, optional
        Integrator of `avscctl.simulate` (None: the default of the path
        taken).
    rtol, atol : float
        Solver tolerances.
    settling_threshold : float
        Settling band as a fraction of the final deviation.
    rise_limits : (float, float)
        Fractions of the final deviation between which rise time is measured.

    Returns
    -------
    StepAboutResult

    Raises
    ------
    RuntimeError
        If the solver fails or the response is not finite.
    """
    x, u = _point(sys, op)
    du = _checks.finite("du", du)
    if du == 0:
        raise ValueError("du must be non-zero")
    T = _checks.positive("T", T)
    n_points = _checks.count("n_points", n_points, minimum=2)
    i_in = _index(sys.input_labels, input, "input")
    i_out = _index(sys.output_labels, output, "output")
    timepts = np.linspace(0.0, T, n_points)
    U = u.copy()
    U[i_in] += du
    from .simulation import SimulationError, simulate
    try:
        resp = simulate(sys, timepts, X0=x, U=U, params=params, method=method,
                        rtol=rtol, atol=atol)
    except SimulationError as err:
        raise RuntimeError(f"step about the operating point of "
                           f"{sys.name!r} failed: {err}") from err
    from .simulation.evaluation import outputs
    y0 = outputs(sys, 0.0, x, u, params=params)[i_out]
    dev = resp.outputs[i_out] - y0
    info = ct.step_info(dev, timepts, SettlingTimeThreshold=settling_threshold,
                        RiseTimeLimits=rise_limits)
    info["gain"] = float(dev[-1] / du)
    return StepAboutResult(resp, info, (x, u))


def natural_frequencies(shaft: ShaftingPlant | None = None, *,
                        inertias: ArrayLike | None = None,
                        stiffness: ArrayLike | None = None,
                        modes: bool = False
                        ) -> np.ndarray | tuple[np.ndarray, np.ndarray]:
    """Undamped torsional natural frequencies of a free-free shaft chain.

    Solves ``K v = w^2 J v`` with ``J = diag(J_j)`` and the tridiagonal
    stiffness matrix of the chain, and drops the rigid-body mode (w = 0).

    Parameters
    ----------
    shaft : ShaftingPlant, optional
        A plant from `avscctl.plants.shafting`; or give the arrays:
    inertias : array_like, shape (N,)
    stiffness : array_like, shape (N-1,)
    modes : bool
        Also return the mode shapes.

    Returns
    -------
    frequencies : ndarray, shape (N-1,)
        Non-zero natural frequencies in rad/s, ascending.
    shapes : ndarray, shape (N, N-1)
        Only with ``modes=True``: column r is the angle pattern of mode r,
        scaled so its largest entry is +1 in magnitude, propeller (mass 1)
        entry non-negative.

    Examples
    --------
    >>> natural_frequencies(inertias=[0.5, 1.0], stiffness=[50.0]).round(3)
    array([12.247])
    """
    if shaft is not None:
        if inertias is not None or stiffness is not None:
            raise TypeError("give either shaft or inertias and stiffness")
        try:
            J, K = np.asarray(shaft.inertias), shaft.stiffness_matrix()
        except AttributeError:
            raise TypeError("shaft must be a ShaftingPlant (from "
                            f"avscctl.plants.shafting), got {shaft!r}") from None
    else:
        if inertias is None or stiffness is None:
            raise TypeError("natural_frequencies() needs shaft, or inertias "
                            "and stiffness")
        J = _checks.vector("inertias", inertias, positive=True,
                           broadcast=False)
        if J.size < 2:
            raise ValueError("inertias must hold at least 2 masses")
        K = stiffness_matrix(_checks.vector(
            "stiffness", stiffness, length=J.size - 1, positive=True))
    w2, V = scipy.linalg.eigh(K, np.diag(J))
    freqs = np.sqrt(np.clip(w2[1:], 0.0, None))
    if not modes:
        return freqs
    V = V[:, 1:]
    V = V / np.abs(V).max(axis=0)
    V = V * np.where(V[0] < 0, -1.0, 1.0)
    return freqs, V


def steady_rotation(shaft: ShaftingPlant, speed: float, *,
                    tol: float = 1e-9) -> tuple[np.ndarray, np.ndarray]:
    """Operating point of a shaft chain turning at a constant speed.

    The angles grow, so this is no equilibrium: every mass turns at `speed`
    (``omega_j' = 0``), ``theta_1 = 0``, and the twists and the engine torque
    balance the load, friction and damping.

    Parameters
    ----------
    shaft : ShaftingPlant
    speed : float
        Propeller speed in rad/s.
    tol : float
        Largest accepted residual of the speed equations.

    Returns
    -------
    x : ndarray, shape (2N,)
    u : ndarray, shape (ninputs,)
        The engine torque first, disturbances zero.

    Raises
    ------
    OperatingPointError
        If the torque balance has no solution.
    """
    speed = _checks.finite("speed", speed)
    N = _checks.count("shaft.n_masses", getattr(shaft, "n_masses", 0),
                      minimum=2)
    x = np.zeros(2 * N)
    x[1::2] = speed

    def balance(z):
        # unknowns: twists phi_1..phi_{N-1}, torque u; equations: omega_j' = 0
        x[2::2] = np.cumsum(z[:-1])
        u = np.zeros(shaft.ninputs)
        u[0] = z[-1]
        return shaft.dynamics(0.0, x, u)[1::2]

    result = scipy.optimize.root(balance, np.zeros(N))
    residual = np.max(np.abs(balance(result.x)))
    if residual > tol:      # hybr may report "no progress" at an exact root
        raise OperatingPointError(
            f"no steady rotation of {shaft.name!r} at {speed} rad/s: "
            f"residual {residual:.3g} ({result.message})")
    u = np.zeros(shaft.ninputs)
    u[0] = result.x[-1]
    x[2::2] = np.cumsum(result.x[:-1])
    return x.copy(), u

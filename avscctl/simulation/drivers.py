"""The Python drivers of a simulation: LSODA point to point, or solve_ivp."""

import contextlib
import functools
import math
import warnings

import numpy as np
from scipy.integrate import ode, solve_ivp
from threadpoolctl import ThreadpoolController

__all__ = ["integrate", "limit_blas_threads"]


@functools.cache
def _threadpools():
    # scans the loaded libraries: once, on first use
    return ThreadpoolController()


def limit_blas_threads(threads):
    """Context limiting the BLAS libraries to `threads` (None: as they are).

    The implicit solvers factor the Jacobian with LAPACK at every few
    steps: for the loops' few hundred states one thread is faster than two
    (shaft4-dsc: 4.55 against 4.92 s wall, half the CPU), and threads that
    wait on each other cost most where processes share the cores (sweeps).
    """
    if threads is None:
        return contextlib.nullcontext()
    return _threadpools().limit(limits=threads, user_api="blas")


class _Stop(Exception):
    # Raised from the right-hand side to stop the solver at (t, x): a
    # derivative that is not finite (LSODA does not recover from an
    # infinite derivative, it retries forever; `reason` None), a signal
    # outside the envelope, or the budget of evaluations spent.
    def __init__(self, t, x, reason=None):
        super().__init__(t)
        self.t, self.x, self.reason = t, x, reason


#: Derivative calls between two checks of the envelope on the Python path
#: (each check evaluates the outputs once: a few per cent of the calls).
_CHECK_EVERY = 16


def _derivative(plan, ufun, last, envelope=None, budget=None, marks=(),
                solver="LSODA"):
    """The solver's ``fun(t, x)``: the plan's derivative, checked finite.

    Records the time of each call in ``last[0]``; raises `_Stop` on a
    derivative that is not finite, every `_CHECK_EVERY` calls when a
    signal is outside `envelope` (a `ResolvedEnvelope`), and after
    `budget` calls between two of the times `marks` (as CVODES counts its
    steps between two time points: a run that stalls stops there, a long
    one has the budget of its marks).
    """
    from .backends import budget_spent
    # all finite? In Python for a few states (a third of numpy's time)
    finite = ((lambda dx: all(map(math.isfinite, dx.tolist())))
              if plan.nstates <= 32 else (lambda dx: np.isfinite(dx).all()))
    marks = np.asarray(marks, dtype=float)
    # [calls in all, calls since the last mark passed, the next mark (set
    # at the first call: a run may start between marks)]
    count = [0, 0, -np.inf]

    def check(t, x, u):
        count[0] += 1
        if budget is not None:
            if t >= count[2]:                 # a mark passed: counted anew
                k = int(np.searchsorted(marks, t, side="right"))
                count[1], count[2] = 0, (marks[k] if k < marks.size
                                         else np.inf)
            count[1] += 1
            if count[1] > budget:
                raise _Stop(t, x.copy(), "the solver stopped: "
                            + budget_spent(solver, f"{budget} derivative "
                                           "evaluations"))
        if envelope and count[0] % _CHECK_EVERY == 0:
            y = plan.outputs(np.array([t]), x[:, None], u[:, None])
            hit = envelope.first_violation(x[:, None], y)
            if hit is not None:
                raise _Stop(t, x.copy(), envelope.reason(hit[1]))

    def fun(t, x):
        last[0] = t
        u = ufun(t)
        dx = plan.rhs(t, x, u)
        if not finite(dx):
            raise _Stop(t, x.copy())
        if envelope or budget is not None:
            check(t, x, u)
        return dx
    return fun


def _lsoda_first_step(plan, ufun, t, x, tout, rtol, atol, max_step):
    """LSODA's own first step from `x` at `t` towards `tout` (ODEPACK's
    formula; 0, LSODA's choice, where the derivative is not finite).

    LSODA takes `tout` from its first call, the next time point: given
    the next stop instead, the run does not depend on the time points.
    """
    eps = np.finfo(float).eps
    tdist, w0 = abs(tout - t), max(abs(t), abs(tout))
    if tdist < 2 * eps * w0:
        return 0.0
    try:
        with np.errstate(all="ignore"):
            f0 = np.asarray(plan.rhs(t, x, ufun(t)), dtype=float)
    except Exception:                     # noqa: BLE001 (LSODA's own call
        return 0.0                        # reports it)
    if not np.all(np.isfinite(f0)):
        return 0.0
    tol = min(max(rtol, 100 * eps), 1e-3)
    ewt = rtol * np.abs(x) + atol
    size = float(np.max(np.abs(f0) / ewt)) if f0.size else 0.0
    h0 = min(1.0 / math.sqrt(1.0 / (tol * w0 * w0) + tol * size * size),
             tdist)
    return min(h0, max_step)


def _integrate_lsoda(plan, T, X0, ufun, rtol, atol, max_step, envelope,
                     budget, marks, stops=()):
    """`_integrate` by LSODA, driven from one time point to the next.

    The ODEPACK solver of ``solve_ivp(method="LSODA")``, through
    `scipy.integrate.ode`: the same method and error control, without
    ``solve_ivp``'s Python work at every step (a fifth to a quarter of
    the time of the hand-fused CSTR loop). A failure keeps the points
    already reached, with no second solve. Where LSODA stops (it reports
    istate < 0, for example repeated convergence failures in a chattering
    loop), it starts afresh from the last time point reached, once: a
    second stop before the next point is the failure. The restart times
    are returned as well.

    `stops`: times (points of `T`) where the input's slope changes. LSODA
    never steps across one (its critical time, ``tcrit``, is the next stop
    or ``T[-1]``) and its first step is taken towards the first: the other
    points of `T` are interpolated, so adding time points does not change
    the run.
    """
    last = [T[0]]
    fun = _derivative(plan, ufun, last, envelope, budget, marks)
    stops = np.asarray(stops, dtype=float)
    crit = np.union1d(stops[(stops > T[0]) & (stops < T[-1])], [T[-1]])

    def start(x, t):
        solver = ode(fun)
        tout = crit[min(np.searchsorted(crit, t, side="right"),
                        crit.size - 1)]
        # nsteps: steps allowed between two time points (solve_ivp: no
        # limit)
        solver.set_integrator(
            "lsoda", rtol=rtol, atol=atol, nsteps=2**31 - 1,
            max_step=0.0 if max_step == np.inf else max_step,
            first_step=_lsoda_first_step(plan, ufun, t, x, tout, rtol,
                                         atol, max_step))
        solver.set_initial_value(x, t)
        # Never step past T[-1] (LSODA's itask 4 with tcrit = T[-1]), as
        # solve_ivp does: the system is not evaluated beyond the horizon.
        lsoda = solver._integrator
        lsoda.call_args[2], lsoda.rwork[0] = 4, T[-1]
        return solver

    X = np.empty((X0.size, T.size))
    X[:, 0] = X0
    solver, failure, restarts, k = start(X0, T[0]), None, [], 1
    try:
        with np.errstate(over="ignore", invalid="ignore"), \
                warnings.catch_warnings():
            # scipy's warning on a stop: the stop is handled here
            warnings.filterwarnings("ignore", message="lsoda: ")
            while k < T.size:
                # the next stop at or after T[k] (a knot of the input)
                solver._integrator.rwork[0] = crit[np.searchsorted(crit,
                                                                   T[k])]
                X[:, k] = solver.integrate(T[k])
                if solver.successful():
                    k += 1
                    continue
                code = solver.get_return_code()
                if restarts and restarts[-1] == T[k - 1]:
                    reason = solver._integrator.messages.get(
                        code, f"LSODA status {code}")
                    failure = (last[0], f"the solver stopped: {reason} "
                               f"(also after a restart at t = {T[k - 1]:.6g})",
                               None)
                    break
                restarts.append(T[k - 1])
                solver = start(X[:, k - 1], T[k - 1])
    except _Stop as err:
        failure = _failure(err)
    return T[:k], X[:, :k], failure, restarts


def _failure(stop):
    # (time, reason, point): the point only where a derivative was not
    # finite, for the diagnosis of the block
    if stop.reason is None:
        return stop.t, None, (stop.t, stop.x)
    return stop.t, stop.reason, None


def integrate(plan, T, X0, ufun, envelope=None, budget=None, *, marks=None,
              stops=(), **solver):
    """Solve from T[0] to T[-1]; return times, states and the failure.

    The failure is None or ``(time, reason, point)``, with `point` the
    ``(t, x)`` at which a derivative was not finite (else None); last, the
    times of solver restarts (see `_integrate_lsoda`). A run that leaves
    `envelope` (a `ResolvedEnvelope`) stops there, one that takes more
    than `budget` derivative evaluations between two of the times `marks`
    (default `T`; `backends.evaluation_marks`) stops too. `stops`: the
    knots of the input, where LSODA stops (`_integrate_lsoda`; the
    `solve_ivp` methods step across them, their steps chosen from
    ``T[-1]``, not from the time points). `solver` holds the keywords of
    `solve_ivp`.
    """
    marks = T if marks is None else marks
    if solver["method"] == "LSODA":
        return _integrate_lsoda(plan, T, X0, ufun, solver["rtol"],
                                solver["atol"], solver["max_step"], envelope,
                                budget, marks, stops)
    last = [T[0]]       # time of the last derivative call
    name = getattr(solver["method"], "__name__", solver["method"])
    fun = _derivative(plan, ufun, last, envelope, budget, marks, name)

    failure, t_end = None, T[-1]
    while True:
        keep = T <= t_end
        if keep.sum() < 2:
            # Failed before the second time point: keep the initial state
            return T[:1], X0[:, None], failure, []
        try:
            # overflow on the way to inf is reported as a SimulationError
            # that names the block and the signal, not as a numpy warning
            with np.errstate(over="ignore", invalid="ignore"):
                sol = solve_ivp(fun, (T[0], t_end), X0, t_eval=T[keep],
                                **solver)
            break
        except _Stop as err:
            # solve_ivp keeps nothing once stopped: solve again up to the
            # last time point before the failure, to report the response
            if failure is None:
                failure = _failure(err)
            t_end = T[np.searchsorted(T, err.t, side="left") - 1]
    if failure is None and sol.status != 0:
        failure = (last[0], f"the solver stopped: {sol.message}", None)
    return sol.t, sol.y, failure, []

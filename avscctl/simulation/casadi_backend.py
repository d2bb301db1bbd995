"""The compiled backend of `simulate`: the loop traced into CasADi,
integrated by CVODES (or IDAS) in C with the exact sparse Jacobian.

`prepare` traces the loop once per structure (`compile_loop`; parameters
are symbols, so new values reuse the trace) and says why not where it
cannot: CasADi missing, a block that does not trace, a solve_ivp method
asked for, an input that varies in time on a loop with sampled blocks. An
input given as an array is linear between the time points, as in
python-control, and integrated exactly: affine in time on each piece, the
pieces the integrator's controls (one trace and one integrator serve every
input array on the same time points). A run that leaves its envelope is
stopped at the crossing, found on 64 steps and interpolated; a run whose
state or derivative goes non-finite is located by the Python path within a
budget; a stop of CVODES itself is not final (``"auto"`` goes on to the
Python path).
"""

import warnings

import numpy as np

from .backends import (Solution, TraceMismatchWarning, Unavailable,
                       budget_refusal, say_once)
from .drivers import integrate
from .inputs import PiecewiseLinear
from .sampled import sampled_blocks

__all__ = ["CompiledRunner"]

#: Derivative evaluations allowed to the search for where a compiled run
#: failed (the Python path on the interval after the last point).
_LOCATE_BUDGET = 20_000

#: The crossing search (`_crossing`): guarded spans allowed, and spans on
#: which CVODES spends its step budget before the search gives up (each
#: costs a failed interval's steps: a loop that stalls fails in seconds).
_SEARCH_CALLS = 32
_SEARCH_STALLS = 3

#: Periods to a map in the search for the period a sampled run stopped in.
_CHUNK = 64

#: Width of the bracket of a crossing, relative to the horizon.
_CROSSING_TOL = 1e-9

#: CVODES' (IDAS') words for a derivative it could not use: the guard's
#: NaN outside the envelope (or a state's own non-finite derivative).
_TRIPPED = ("CV_RHSFUNC_FAIL", "CV_REPTD_RHSFUNC_ERR", "IDA_RES_FAIL",
            "IDA_REP_RES_ERR")


class CompiledRunner:
    """A loop on the compiled path (see the module)."""

    name = "casadi"

    def __init__(self, sys, plan, compiled):
        self.sys, self.plan, self.compiled = sys, plan, compiled
        self.pvals = compiled.parameter_values(sys)
        self.hybrid = bool(sampled_blocks(plan)[0])

    def solve(self, request):
        from .compiled import _LOCATE_STEPS, _MAX_STEPS
        T = request.T
        # CVODES' budget: steps between two time points, or in a period
        # of a sampled loop; a max_step that alone asks for more is
        # refused before the first step (another path may take it)
        marks, steps = ((T, _MAX_STEPS) if not self.hybrid else (
            T[0] + sampled_blocks(self.plan)[1] * np.arange(2),
            _LOCATE_STEPS))
        refused = budget_refusal(request.max_step, marks, steps,
                                 "CVODES steps", "the compiled path")
        if refused is not None:
            return Solution(T[:1], request.X0[:, None], (T[0], refused, None),
                            False)
        if self.hybrid:
            t, X, failure = _run_sampled_compiled(
                self.compiled, self.plan, T, request.X0,
                request.piecewise, self.pvals, request.rtol, request.atol,
                request.max_step, request.method, request.envelope)
            if isinstance(failure, str):
                raise Unavailable(failure)
            return Solution(t, X, failure)
        t, X, failure, final = _run_compiled(
            self.compiled, self.plan, request.T, request.X0, request.piecewise,
            request.ufun, self.pvals, request.method, request.rtol,
            request.atol, request.max_step, request.jit, request.envelope)
        return Solution(t, X, failure, final)

    def outputs(self, t, X, U):
        with np.errstate(all="ignore"):
            return self.compiled.outputs(t, X, U, self.pvals)

    def jacobians(self, t, x, u):
        return self.compiled.jacobians(t, x, u, self.sys)


def prepare(sys, plan, request):
    """The compiled runner of `sys`, or `Unavailable` saying why not."""
    from .compiled import METHODS, TraceMismatch, Untraceable, compile_loop
    method = request.method
    if method is not None and method not in METHODS:
        raise Unavailable(
            "a solve_ivp method is asked for", quiet=True,
            error=ValueError(f"method {method!r} is a solve_ivp method: the "
                             f"compiled path takes None or one of "
                             f"{METHODS}"))
    try:
        compiled = compile_loop(sys, plan)
        runner = CompiledRunner(sys, plan, compiled)  # the values fit
    except ImportError:
        raise Unavailable("CasADi is not installed", error=ImportError(
            "backend='casadi' needs CasADi: pip install casadi")) from None
    except TraceMismatch as err:
        raise Unavailable(str(err), category=TraceMismatchWarning) from None
    except Untraceable as err:
        raise Unavailable(str(err)) from None
    if runner.hybrid:
        reason = _sampled_grid_reason(plan, request.T, method)
        if reason is not None:
            raise Unavailable(reason)
    return runner


def _run_compiled(compiled, plan, T, X0, u, ufun, pvals, method, rtol, atol,
                  max_step, jit, envelope):
    """The compiled solve: strict first (a non-finite derivative, or a
    signal outside the envelope, stops CVODES at once), and where the stop
    is neither a crossing of the envelope nor a blow-up that the Python
    path finds on the interval, once more with such points as failed steps
    (a trial point outside the domain of a stiff loop).

    Returns ``t, X, failure, final``; `final`: the failure is the loop's
    (a crossing or a blow-up), not the solver's, so no other path is tried.
    """
    options = dict(method=method or "cvodes", rtol=rtol, atol=atol,
                   max_step=max_step, jit=_jit_available(jit))
    # `u`: the input, linear between the points of T as python-control's
    # (a `PiecewiseLinear`), integrated piece by piece (`CompiledLoop.solve`)
    t, X, failure = compiled.solve(T, X0, u, pvals, envelope=envelope,
                                   **options)
    if failure is None:
        return t, X, None, True
    if envelope and t.size < T.size:
        found = _crossing(compiled, T, t, X, u, pvals, envelope, options)
        if found is not None:
            return (*found, True)
    failure = _locate(plan, T, t, X, ufun, failure, rtol, atol, max_step)
    if failure[2] is not None:
        return t, X, failure, True
    # (not located again: a failing lenient solve can be slow; the strict
    # one's points and reason stand)
    t2, X2, again = compiled.solve(T, X0, u, pvals, strict=False,
                                   locate=False, envelope=envelope,
                                   **options)
    if again is None:
        return t2, X2, None, True
    return t, X, failure, False


def _crossing(compiled, T, t, X, u, pvals, envelope, options):
    """Where a compiled run stopped by its envelope left it.

    The guard (`CompiledLoop._guarded`) looks at every derivative CVODES
    evaluates, so the crossing is searched with it, not on samples of the
    trajectory (64 samples of an interval alias an oscillation: a crossing
    at a peak between two samples was missed, and the run handed on as
    "the solver stopped"). From the last time point reached, guarded
    spans (`CompiledLoop.advance`) march to the first one the guard
    stops, halved where CVODES spends its step budget (a long interval:
    the budget is per call), and that span is bisected to
    `_CROSSING_TOL` of the horizon; the signal nearest its bound there is
    named, the time interpolated from its margins at the bracket's ends.

    Parameters
    ----------
    compiled : CompiledLoop
    T : ndarray
        The run's time points.
    t, X : ndarray
        The points the run reached, ``X[:, -1]`` at ``t[-1]``.
    u : ndarray or PiecewiseLinear
        The input.
    pvals : ndarray
    envelope : ResolvedEnvelope
    options : dict
        Of `CompiledLoop.advance`.

    Returns
    -------
    (t, X, failure) or None
        The points reached, with those the search passed, and the
        crossing ``(time, reason, None)``; None when the trajectory stays
        inside (the guard met a trial point of the solver, not the
        trajectory), or a state goes non-finite first, or the search
        gives up (its calls, or CVODES' budget, spent).
    """
    def margins(x, time):
        ut = (u(np.array([time])) if isinstance(u, PiecewiseLinear)
              else np.asarray(u, dtype=float)[:, None])
        with np.errstate(all="ignore"):
            y = compiled.outputs(np.array([time]), x[:, None], ut, pvals)
        return envelope.margins(x[:, None], y)[:, 0], \
            envelope.values(x[:, None], y)[:, 0]

    def advance(t0, t1, x, guard=envelope):
        return compiled.advance(t0, t1, x, u, pvals, envelope=guard,
                                **options)

    # march to the first span the guard stops
    j, lo, x_lo = t.size, float(t[-1]), X[:, -1]
    ts, xs = [], []
    span = ceiling = np.inf
    stalls, hi = 0, None
    for _ in range(_SEARCH_CALLS):
        target = min(lo + span, T[j])
        try:
            x = advance(lo, target, x_lo)
        except RuntimeError as err:
            if any(code in str(err) for code in _TRIPPED):
                hi = target
                break
            # CVODES' budget (or its error test) spent on the span: half
            stalls += 1
            if stalls > _SEARCH_STALLS:
                return None
            ceiling = span = 0.5 * (target - lo)
            continue
        if (margins(x, target)[0] < 0).any():
            hi = target
            break
        span, lo, x_lo = min(2 * (target - lo), ceiling), target, x
        if target == T[j]:
            ts.append(target)
            xs.append(x)
            j += 1
            if j == T.size:
                return None              # through: no crossing
    if hi is None:
        return None
    # bisected: [lo, hi] holds the first guarded evaluation outside
    tol = _CROSSING_TOL * float(T[-1] - T[0])
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        try:
            x = advance(lo, mid, x_lo)
        except RuntimeError:
            hi = mid
            continue
        if (margins(x, mid)[0] < 0).any():
            hi = mid
        else:
            lo, x_lo = mid, x
    try:
        # the state at hi, past the bound (guarded ten times wider)
        x_hi = advance(lo, hi, x_lo, envelope.widened(10.0))
    except RuntimeError:
        return None                  # not finite: `_locate` names it
    before, _ = margins(x_lo, lo)
    after, values = margins(x_hi, hi)
    k = int(np.argmin(after))
    # outside, or on the bound to the solver's accuracy (the guard met an
    # evaluation outside within the bracket)
    near = 10 * (options["rtol"] * abs(values[k])
                 + float(np.min(options["atol"])))
    if not after[k] < near:
        return None
    a, b = before[k], after[k]
    time = lo + (hi - lo) * (a / (a - b) if a > 0 > b else 1.0)
    t = np.concatenate([t, ts])
    X = np.hstack([X, np.array(xs).T.reshape(X.shape[0], -1)])
    return t, X, (float(time), envelope.reason(k), None)


def _locate(plan, T, t, X, ufun, failure, rtol, atol, max_step):
    """Where a compiled run failed: the Python path redoes the interval
    after the last point reached (within a budget of evaluations), to find
    the time (and the block) of a state or derivative that is not finite;
    else CVODES' own reason."""
    k = t.size
    if k >= T.size:
        return (*failure, None)
    # where a value stops being finite needs no tight tolerance, and a
    # tight one spends the budget before the blow-up (1e-10 on x' = x^2)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        _, _, found, _ = integrate(plan, T[k - 1:k + 1], X[:, -1], ufun,
                                   None, _LOCATE_BUDGET, method="LSODA",
                                   rtol=max(rtol, 1e-6), atol=max(atol, 1e-8),
                                   max_step=max_step)
    if found is not None and found[2] is not None:
        return found
    return (*failure, None)


def _jit_available(jit):
    # jit needs a C compiler: said once and dropped where none works
    if not jit:
        return False
    from .compiled import jit_works
    if jit_works():
        return True
    say_once("simulate: jit=True but no C compiler works; integrating "
              "without jit")
    return False


def _sampled_grid_reason(plan, T, method):
    """Why a loop with sampled blocks cannot take the compiled path on
    these time points (None: it can)."""
    from .compiled import METHODS as COMPILED
    if method is not None and method not in COMPILED:
        return "a solve_ivp method is asked for"
    _, dt = sampled_blocks(plan)
    k = (T - T[0]) / dt
    if not np.allclose(k, np.round(k), rtol=0, atol=1e-9):
        return (f"the time points are not sample instants (every "
                f"{dt:g} s from T[0])")
    return None


def _run_sampled_compiled(compiled, plan, T, X0, pieces, pvals, rtol, atol,
                          max_step, method=None, envelope=None):
    """The sampled loop on the compiled path: every period (update, then
    CVODES to the next instant) in one CasADi map; states at `T`.

    `pieces`: the input's `PiecewiseLinear` on `T` (sample instants, so
    each period lies in one piece). With an `envelope` the periods are
    guarded (`CompiledLoop.sampled_map`): a run that stops is stepped
    again period by period to the one it stops in, and the crossing found
    there (`_crossing`, or at the instant when the update itself leaves
    the bound).

    Returns
    -------
    t, X, failure
        The points of `T` reached and their states; the failure is None,
        a crossing ``(time, reason, None)``, or a string: why the Python
        path is taken instead (t and X None).
    """
    from .compiled import Untraceable, _input_parts, _LOCATE_STEPS, _reason
    _, dt = sampled_blocks(plan)
    index = np.round((T - T[0]) / dt).astype(int)
    periods = int(index[-1])
    base, varying = _input_parts(pieces, pieces.U.shape[0])
    tks = T[0] + dt * np.arange(periods)
    if varying is None:
        controls = np.zeros((1 + 2 * base.size, max(periods, 1)))
    else:
        # the piece of the interval of T each period starts in
        j = np.clip(np.searchsorted(T, tks + 0.5 * dt) - 1, 0, T.size - 2)
        controls = varying.controls()[:, j]
    guard, bounds = compiled._guard_values(envelope)
    pe = np.concatenate([pvals, bounds])      # the envelope's ends follow
    try:
        mapped, update, period = compiled.sampled_map(
            dt, max(periods, 1), rtol, atol, max_step, method or "cvodes",
            guard)
        pluses, last = np.zeros((X0.size, 0)), X0
        if periods:
            ends, pluses = (np.array(a) for a in mapped(
                X0, tks.reshape(1, -1), base, pe, controls))
            last = ends[:, -1]
        # the update at the last instant
        final = np.array(update(last, T[0] + dt * periods, pieces.U[:, -1],
                                pvals))
        states = np.hstack([pluses, final.reshape(-1, 1)])
    except Untraceable as err:
        return None, None, str(err)
    except RuntimeError as err:
        def periods_map(n):
            # n periods in one map (built once per n)
            return compiled.sampled_map(dt, n, rtol, atol, max_step,
                                        method or "cvodes", guard)[0]

        found = None if not envelope else _sampled_crossing(
            compiled, update, period, periods_map, T, X0, index, tks, dt,
            base, pieces, controls, pvals, pe, envelope, dict(
                method=method or "cvodes", rtol=rtol, atol=atol,
                max_step=max_step))
        if found is not None:
            return found
        return None, None, f"CVODES stopped ({_reason(err, _LOCATE_STEPS)})"
    except Exception as err:         # noqa: BLE001 (a step that does not
        return None, None, _reason(err)        # trace: the Python path)
    return T, states[:, index], None


def _sampled_crossing(compiled, update, period, periods_map, T, X0, index,
                      tks, dt, base, pieces, controls, pvals, pe, envelope,
                      options):
    """Where a guarded sampled run left its envelope: the periods again,
    `_CHUNK` to a map (`periods_map(n)`: n periods in one CasADi map) to
    the first map that stops, then one by one in it (`period`) to the
    first period that stops; the crossing in that period (`_crossing` from
    the state after its update, or the instant itself where the update
    left the bound). ``(t, X, failure)`` as `_run_sampled_compiled` gives
    it, or None (not a crossing)."""
    x, pluses, done = X0, [], 0
    chunk = periods_map(_CHUNK) if tks.size >= _CHUNK else None
    while chunk is not None and done + _CHUNK <= tks.size:
        part = slice(done, done + _CHUNK)
        try:
            ends, plus = (np.array(a) for a in chunk(
                x, tks[part].reshape(1, -1), base, pe, controls[:, part]))
        except RuntimeError:
            break
        pluses += list(plus.T)
        x, done = ends[:, -1], done + _CHUNK
    for i in range(done, tks.size):
        try:
            end, plus = (np.array(a).ravel() for a in period(
                x, tks[i], base, pe, controls[:, i]))
        except RuntimeError:
            break
        pluses.append(plus)
        x = end
    else:
        return None                          # every period got through
    tk = tks[i]
    plus = np.array(update(x, tk, pieces.at(tk), pvals)).ravel()
    pluses.append(plus)
    reached = index <= i
    t, X = T[reached], np.array(pluses).T[:, index[reached]]
    u = pieces.at(tk)
    y = compiled.outputs(np.array([tk]), plus[:, None], u[:, None], pvals)
    hit = envelope.first_violation(plus[:, None], y)
    if hit is not None:
        return t, X, (float(tk), envelope.reason(hit[1]), None)
    found = _crossing(compiled, np.array([tk, tk + dt]), np.array([tk]),
                      plus[:, None], pieces, pvals, envelope, options)
    if found is None:
        return None
    return t, X, found[2]

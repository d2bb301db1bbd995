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

from .backends import (Solution, TraceMismatchWarning,
                       Unavailable, say_once)
from .drivers import integrate
from .inputs import PiecewiseLinear
from .sampled import sampled_blocks

__all__ = ["CompiledRunner"]

#: Derivative evaluations allowed to the search for where a compiled run
#: failed (the Python path on the interval after the last point).
_LOCATE_BUDGET = 20_000


class CompiledRunner:
    """A loop on the compiled path (see the module)."""

    name = "casadi"

    def __init__(self, sys, plan, compiled):
        self.sys, self.plan, self.compiled = sys, plan, compiled
        self.pvals = compiled.parameter_values(sys)
        self.hybrid = bool(sampled_blocks(plan)[0])

    def solve(self, request):
        if self.hybrid:
            t, X, failure = _run_sampled_compiled(
                self.compiled, self.plan, request.T, request.X0,
                request.piecewise, self.pvals, request.rtol, request.atol,
                request.max_step, request.method)
            if failure is not None:
                raise Unavailable(failure)
            return Solution(t, X)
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
    if envelope:
        crossing = (None if t.size >= T.size else _crossing(
            compiled, T[t.size - 1], T[t.size], X[:, -1], u, pvals, envelope,
            options))
        if crossing is not None:
            return t, X, crossing, True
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


def _crossing(compiled, t0, t1, x0, u, pvals, envelope, options, depth=3):
    """Where a compiled run stopped by its envelope left it.

    From the last time point reached (`x0` at `t0`) to the next (`t1`),
    64 steps one by one (`CompiledLoop.advance`), guarded by the envelope
    widened ten times, so that the search stops soon after the crossing
    instead of following a blow-up (`u`: a vector, or the
    `PiecewiseLinear` input); at the first point outside the signal
    is named and the crossing time interpolated from its margins there and
    at the point before. A step that stops first (a blow-up within it) is
    searched the same way, `depth` times in all. None when the run stays
    inside (the guard met a trial point of the solver, not the
    trajectory).
    """
    from .compiled import _LOCATE_STEPS
    wide = envelope.widened(10.0)
    ts = np.linspace(t0, t1, 65)

    def margins(x, t):
        ut = (u(np.array([t])) if isinstance(u, PiecewiseLinear)
              else np.asarray(u, dtype=float)[:, None])
        with np.errstate(all="ignore"):
            y = compiled.outputs(np.array([t]), x[:, None], ut, pvals)
        return envelope.margins(x[:, None], y)[:, 0]

    x, before = x0, margins(x0, t0)
    for k in range(1, ts.size):
        try:
            x_next = compiled.advance(ts[k - 1], ts[k], x, u, pvals,
                                      envelope=wide,
                                      max_steps=_LOCATE_STEPS, **options)
        except RuntimeError:
            if depth <= 1:
                return None
            return _crossing(compiled, ts[k - 1], ts[k], x, u, pvals,
                             envelope, options, depth - 1)
        after = margins(x_next, ts[k])
        outside = after < 0
        if outside.any():
            j = int(np.argmax(outside))
            a, b = before[j], after[j]
            time = ts[k - 1] + (ts[k] - ts[k - 1]) * (a / (a - b)
                                                     if a > 0 else 0.0)
            return float(time), envelope.reason(j), None
        x, before = x_next, after
    return None


def _locate(plan, T, t, X, ufun, failure, rtol, atol, max_step):
    """Where a compiled run failed: the Python path redoes the interval
    after the last point reached (within a budget of evaluations), to find
    the time (and the block) of a state or derivative that is not finite;
    else CVODES' own reason."""
    k = t.size
    if k >= T.size:
        return (*failure, None)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        _, _, found, _ = integrate(plan, T[k - 1:k + 1], X[:, -1], ufun,
                                   None, _LOCATE_BUDGET, method="LSODA",
                                   rtol=rtol, atol=atol, max_step=max_step)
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
                          max_step, method=None):
    """The sampled loop on the compiled path: every period (update, then
    CVODES to the next instant) in one CasADi map; states at `T`.

    `pieces`: the input's `PiecewiseLinear` on `T` (sample instants, so
    each period lies in one piece)."""
    from .compiled import Untraceable, _input_parts, _reason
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
    try:
        mapped, update = compiled.sampled_map(dt, max(periods, 1), rtol,
                                              atol, max_step,
                                              method or "cvodes")
        pluses, last = np.zeros((X0.size, 0)), X0
        if periods:
            ends, pluses = (np.array(a) for a in mapped(
                X0, tks.reshape(1, -1), base, pvals, controls))
            last = ends[:, -1]
        # the update at the last instant
        final = np.array(update(last, T[0] + dt * periods, pieces.U[:, -1],
                                pvals))
        states = np.hstack([pluses, final.reshape(-1, 1)])
    except Untraceable as err:
        return None, None, str(err)
    except RuntimeError as err:
        return None, None, f"CVODES stopped ({_reason(err)})"
    except Exception as err:         # noqa: BLE001 (a step that does not
        return None, None, _reason(err)        # trace: the Python path)
    return T, states[:, index], None


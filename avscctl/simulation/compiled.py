"""The compiled path: a whole loop traced into one CasADi function.

Each block's law (`avscctl.law.LawSystem`) is called once on CasADi ``SX``
symbols, in the order of the Python plan, so the loop's right-hand side
and outputs become two expressions of ``(t, x, u, p)``: the external inputs
``u`` and every block parameter ``p`` are symbols, so one trace serves
every parameter value (a sweep traces once per worker). CVODES integrates
it with the exact sparse Jacobian, in C. Linear `StateSpace` blocks trace
from their matrices; any other python-control block is tried with its own
functions on symbols (numpy ufuncs trace) and, like every trace, checked
against the Python plan at two points before it is used.
"""

import contextlib
import functools
import warnings
import weakref
from typing import Any
from collections import OrderedDict

import control as ct
import numpy as np

from .. import _pycontrol
from ..law import LawSystem
from ..namespaces import casadi_namespace, casadi_tracing
from .graph import call_on_symbols, to_column, walk
from .inputs import PiecewiseLinear
from .plan import Plan

__all__ = ["Untraceable", "CompiledLoop", "compile_loop", "METHODS"]

# CasADi's integrator plugin and options of each method: CVODES' BDF with
# Newton iteration (stiff loops, the default), IDAS, and CVODES' Adams-
# Moulton with fixed-point iteration (no Jacobian nor linear solve: the
# non-stiff method LSODA starts with and keeps where a loop is not stiff)
_PLUGINS = {"cvodes": ("cvodes", {}), "idas": ("idas", {}),
            "adams": ("cvodes", {"linear_multistep_method": "adams",
                                 "nonlinear_solver_iteration": "functional"})}

#: CasADi integrators of the compiled path.
METHODS = tuple(_PLUGINS)

# CVODES steps allowed between two output points: in a run, and in the
# attempts that locate where a failed run stopped
_MAX_STEPS = 100_000
_LOCATE_STEPS = 5000

# CVODES' (IDAS') failures of its error test or Newton iteration, where
# another step sequence may get through (not a non-finite derivative,
# CV_RHSFUNC_FAIL, nor a spent step budget, CV_TOO_MUCH_WORK)
_GAVE_UP = ("CV_ERR_FAILURE", "CV_CONV_FAILURE", "IDA_ERR_FAIL",
            "IDA_CONV_FAIL")

# Traces kept per loop structure (a sweep builds a new loop for every run).
_CACHE_SIZE = 16
_cache: OrderedDict[Any, "CompiledLoop"] = OrderedDict()
# Traces of loops without a structure key, kept as long as the loop lives
# (not an attribute set on a python-control object)
_by_system: weakref.WeakKeyDictionary[Any, "CompiledLoop"] = \
    weakref.WeakKeyDictionary()


class Untraceable(Exception):
    """A loop the compiled path cannot take, and why.

    Attributes
    ----------
    block : str or None
        The block that did not trace (None: the loop as a whole).
    reason : str
    """

    def __init__(self, block, reason):
        where = f"block {block!r}" if block else "the loop"
        super().__init__(f"{where}: {reason}")
        self.block, self.reason = block, reason


def _column(ca, x, span):
    # x[span] as a column (CasADi slices a 1x1 symbol into a row)
    if span.stop <= span.start:
        return ca.SX(0, 1)
    return ca.reshape(x[span.start:span.stop], span.stop - span.start, 1)


def _trace_block(ca, blk, t, x, u, p, output_only):
    """``(y, dx)`` of one block on symbols (dx None with `output_only`)."""
    sys = blk.sys
    if isinstance(sys, LawSystem):
        y, dx = sys.trace(t, x, None if output_only else u, p)
        return y, None if output_only else dx
    if isinstance(sys, ct.StateSpace) and not isinstance(
            sys, ct.InterconnectedSystem):
        A, B, C, D = (ca.DM(np.asarray(M, dtype=float).reshape(
            np.shape(M))) for M in (sys.A, sys.B, sys.C, sys.D))
        # y = C x + D u;  x' = A x + B u
        y = ca.mtimes(C, x) + (0 if output_only else ca.mtimes(D, u))
        return y, None if output_only else ca.mtimes(A, x) + ca.mtimes(B, u)
    from .sampled import SampledBlock
    if isinstance(sys, SampledBlock):
        # between instants: the held outputs, constant states
        n = sys.n_discrete
        return (x[n:x.numel()] if x.numel() > n else ca.SX(0, 1),
                None if output_only else ca.SX.zeros(x.numel(), 1))
    if type(sys) is not ct.NonlinearIOSystem:
        raise TypeError(f"a {type(sys).__name__} has no law to trace")
    ny, nx = blk.ys.stop - blk.ys.start, blk.xs.stop - blk.xs.start
    # (no output function: the outputs are the states, as python-control)
    y = x if sys.outfcn is None else to_column(
        ca, call_on_symbols(sys.outfcn, t, x, u, p), ny, "output")
    dx = None if output_only else to_column(
        ca, call_on_symbols(sys.updfcn, t, x, u, p) if nx else [], nx,
        "derivative")
    return y, dx


def _symbols(ca, plan):
    """One symbol per block parameter: ``[(block, key, symbol, shape)]``."""
    out = []
    for blk in plan.blocks:
        for key in blk.sys.params:
            value = _pycontrol.params_of(blk.sys).get(key,
                                                       blk.sys.params[key])
            shape = np.shape(value)
            if len(shape) > 1 or not np.issubdtype(
                    np.asarray(value).dtype, np.number):
                raise Untraceable(blk.name, f"parameter {key!r} is not a "
                                  "number or a vector of numbers")
            if np.iscomplexobj(value):
                raise Untraceable(blk.name, f"parameter {key!r} is complex, "
                                  f"{value!r} (a symbol holds a real number)")
            out.append((blk, key, ca.SX.sym(key, int(np.prod(shape))), shape))
    return out


class CompiledLoop:
    """A loop traced once: its right-hand side and outputs as CasADi
    functions of ``(t, x, u, p)``, and the integrators built from them.

    Built by `compile_loop`; `simulate` uses it, `avscctl.analysis` takes
    its exact Jacobians.
    """

    def __init__(self, sys, plan):
        import casadi as ca
        self.n_ext, self.nstates = plan.n_ext, plan.nstates
        t = ca.SX.sym("t")
        x = ca.SX.sym("x", plan.nstates)
        u = ca.SX.sym("u", plan.n_ext)
        params = _symbols(ca, plan)
        self._param_keys = [(b.name, key, shape) for b, key, _, shape in params]
        local = {}
        for blk, key, sym, shape in params:
            local.setdefault(blk.name, {})[key] = sym if shape else sym[0]
        # signals: [block outputs | external inputs | 0]
        schedule = plan.schedule
        sig = [None] * plan.n_signals
        sig[plan.ext] = [u[j] for j in range(plan.n_ext)]
        sig[-1] = ca.SX(0)

        def gather(slot, sig):
            col = (ca.vertcat(*[sig[j] for j in slot.sel]) if len(slot.sel)
                   else ca.SX(0, 1))
            return (col if slot.gain is None
                    else ca.mtimes(ca.DM(slot.gain), col))

        def evaluate(slot, t, xb, ub):
            try:
                y, dx = _trace_block(ca, slot, t, xb, ub,
                                     local.get(slot.name, {}), ub is None)
            except Untraceable:
                raise
            except Exception as err:     # noqa: BLE001 (any trace error)
                raise Untraceable(slot.name, _reason(err)) from None
            y = ca.vec(y)
            if y.numel() != slot.noutputs:
                raise Untraceable(slot.name, f"it gives {y.numel()} "
                                  f"outputs, not {slot.noutputs}")
            return [y[j] for j in range(slot.noutputs)], dx

        with casadi_tracing():
            inputs, derivs = walk(schedule, t, [_column(ca, x, b.xs)
                                                for b in schedule.blocks],
                                  sig, evaluate, gather)
        dx = ca.vertcat(*[ca.vec(derivs[b.index]) for b in schedule.dynamic
                          ]) if plan.nstates else ca.SX(0, 1)
        if dx.numel() != plan.nstates:
            raise Untraceable(None, "the derivatives do not match the states")
        # system outputs: output_matrix @ [block outputs | block inputs]
        block_inputs = ca.vertcat(*[
            inputs[b.index] if inputs[b.index] is not None
            else gather(b, sig) for b in schedule.blocks])
        signals = ca.vertcat(*sig[:plan.n_out], block_inputs)
        y = ca.mtimes(ca.DM(plan.output_matrix), signals)
        p = ca.vertcat(*[sym for _, _, sym, _ in params]) if params else \
            ca.SX(0, 1)
        self.t, self.x, self.u, self.p = t, x, u, p
        self.dx, self.y = dx, y
        self._block_inputs, self._local = inputs, local
        self._plan_blocks = plan.blocks
        self.rhs = ca.Function("rhs", [t, x, u, p], [dx])
        self.out = ca.Function("out", [t, x, u, p], [ca.densify(y)])
        self._integrators = OrderedDict()
        self._output_maps = OrderedDict()
        self._jacobians = None

    def sampled_map(self, dt, n_periods, rtol, atol, max_step,
                    method="cvodes", guard=None):
        """``n_periods`` sample periods of a loop with sampled blocks, as
        one CasADi function (`casadi.Function.mapaccum`).

        Returns a function of ``(x_0, t_instants (1 x n), u, p, pieces
        (1 + 2 ninputs x n))`` giving the states just after each instant's
        update (``nx x n``) and the state at the end of the last period
        (before its instant), and the update alone, ``(x, t, u, p)``. The
        input is ``u`` plus each period's piece ``(t_a, u_a, slope)``
        (`PiecewiseLinear.controls`, zeros for a constant input): affine in
        time over a period, as python-control's interpolation between time
        points that are sample instants. `guard`: the bounded outputs and
        states of an envelope (`_guarded`), its interval ends following
        the parameters in ``p``: a run that leaves it stops in the period
        it crosses. Third, one period alone, ``(x_0, t_0, u, p, piece) ->
        (x_end, x_plus)``, to find that period.
        """
        import casadi as ca
        from .sampled import SampledBlock
        key = ("sampled", dt, n_periods, rtol, np.asarray(atol).tobytes(),
               max_step, method, guard)
        if key in self._integrators:
            return self._integrators[key]
        for blk in self._plan_blocks:
            if isinstance(blk.sys, SampledBlock) and blk.sys.law is None:
                raise Untraceable(blk.name, "its step is a Python function "
                                  "(give SampledBlock a law to trace it)")
        tk = ca.SX.sym("tk")
        tau = ca.SX.sym("tau")
        # the update at t_k, block after block, each seeing the ones before
        xk, xcur = self.x, self.x
        with casadi_tracing():
            for blk in self._plan_blocks:
                if not isinstance(blk.sys, SampledBlock):
                    continue
                ub = ca.substitute(self._block_inputs[blk.index], ca.vertcat(
                    self.t, self.x), ca.vertcat(tk, xcur))
                xs = xcur[blk.xs.start:blk.xs.stop]
                n = blk.sys.n_discrete
                y, x_next = blk.sys.law(
                    tk, [xs[i] for i in range(n)],
                    [ub[i] for i in range(ub.numel())],
                    self._local.get(blk.name, {}), casadi_namespace())
                new = ca.vertcat(*([ca.SX(v) for v in x_next]
                                   + [ca.SX(v) for v in y]))
                parts = [xcur[:blk.xs.start], new, xcur[blk.xs.stop:]]
                xcur = ca.vertcat(*[q for q in parts if q.numel()])
        update = ca.Function("update", [xk, tk, self.u, self.p], [xcur])
        # the continuous part over one period, the holds constant, the
        # input affine in time (its piece of the period)
        ode, ends = ((self.dx, ca.SX(0, 1)) if guard is None
                     else self._guarded(guard))
        ode, base, piece = self._input_ode(ode)
        ode = ca.substitute(ode, self.t, tk + tau)
        # (a non-finite derivative stops it at once: a diverging sampled
        # loop fails in milliseconds)
        plugin, opts = _plugin(method, self.nstates, rtol, atol, max_step,
                               _LOCATE_STEPS, True)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            flow = ca.integrator("period", plugin, {
                "t": tau, "x": self.x,
                "p": ca.vertcat(tk, base, self.p, ends, piece), "ode": ode},
                0.0, float(dt), opts)
        x0, t0 = ca.MX.sym("x0", self.nstates), ca.MX.sym("t0")
        # p: the block parameters, then the envelope's ends
        um = ca.MX.sym("u", self.u.numel())
        pm = ca.MX.sym("p", self.p.numel() + ends.numel())
        cm = ca.MX.sym("piece", piece.numel())
        # the input at the instant t_0, from the period's piece
        plus = update(x0, t0, _on_piece(um, cm, t0, self.n_ext),
                      pm[:self.p.numel()])
        end = flow(x0=plus, p=ca.vertcat(t0, um, pm, cm))["xf"]
        period = ca.Function("period", [x0, t0, um, pm, cm], [end, plus])
        mapped = period.mapaccum("periods", n_periods, [0], [0])
        self._integrators[key] = (_Quietly(mapped), update, _Quietly(period))
        while len(self._integrators) > 4:
            self._integrators.popitem(last=False)
        return self._integrators[key]

    def jacobians(self, t, x, u, sys):
        """Exact Jacobians of the derivative and the outputs at a point.

        Parameters
        ----------
        t : float
        x : array_like, shape (nstates,)
        u : array_like, shape (ninputs,)
        sys : control.NonlinearIOSystem
            The traced system, for its current parameter values.

        Returns
        -------
        F, G : ndarray
            ``d(x')/d(x, u)`` and ``dy/d(x, u)``.
        """
        import casadi as ca
        if self._jacobians is None:
            z = ca.vertcat(self.x, self.u)
            self._jacobians = ca.Function(
                "jacobians", [self.t, self.x, self.u, self.p],
                [ca.jacobian(self.dx, z), ca.jacobian(self.y, z)])
        F, G = self._jacobians(t, np.asarray(x, dtype=float),
                               np.asarray(u, dtype=float),
                               self.parameter_values(sys))
        return np.array(F, dtype=float), np.array(G, dtype=float)

    def parameter_values(self, sys):
        """The current parameter values of `sys`'s blocks, as one vector."""
        if isinstance(sys, ct.InterconnectedSystem):
            blocks = dict(zip(_pycontrol.block_names(sys), sys.syslist))
        else:
            blocks = {sys.name: sys}
        values = []
        for name, key, shape in self._param_keys:
            blk = blocks[name]
            value = _pycontrol.params_of(blk).get(key, blk.params[key])
            if (callable(value) or np.shape(value) != shape
                    or np.iscomplexobj(value)):
                raise Untraceable(name, f"parameter {key!r} is now "
                                  f"{value!r}, traced as numbers of shape "
                                  f"{shape}")
            values.append(np.ravel(np.asarray(value, dtype=float)))
        return np.concatenate(values) if values else np.zeros(0)

    def _guarded(self, guard):
        """The derivative, NaN where a bounded signal is outside its
        interval, and the symbols of the intervals' ends.

        `guard` holds the indices of the bounded outputs and states
        (`ResolvedEnvelope`); the ends are parameters, so one integrator
        serves every envelope on the same signals. With the solver's
        regularity check the NaN stops it at the crossing: a diverging loop
        fails there instead of integrating a blow-up.
        """
        import casadi as ca
        outputs, states = guard
        signals = ca.vertcat(*([self.y[i] for i in outputs]
                               + [self.x[i] for i in states]))
        n = signals.numel()
        low, high = ca.SX.sym("low", n), ca.SX.sym("high", n)
        outside = ca.mmax(ca.fmax(low - signals, signals - high)) > 0
        nan = ca.DM.nan(self.nstates, 1)
        return ca.if_else(outside, nan, self.dx), ca.vertcat(low, high)

    def _input_ode(self, ode):
        """`ode` with the input affine in time, ``u(t) = u + u_a + s (t -
        t_a)``, and the symbols ``u`` and ``(t_a, u_a, s)``.

        `u` is the constant part (a parameter); ``(t_a, u_a, s)``, the
        piece of a piecewise-linear input (`PiecewiseLinear.controls`), are
        the integrator's controls, constant between its output points: it
        stops only where they change, at the knots of the input. Zero for a
        constant input (CasADi's default), so the integrator is also called
        with ``p = [u, parameters]`` alone.
        """
        import casadi as ca
        n = self.n_ext
        base = ca.SX.sym("u", n)
        piece = ca.vertcat(ca.SX.sym("t_a"), ca.SX.sym("u_a", n),
                           ca.SX.sym("slope", n))
        u = _on_piece(base, piece, self.t, n)
        return ca.substitute(ode, self.u, u), base, piece

    def integrator(self, T, method, rtol, atol, max_step, jit, strict=True,
                   max_steps=None, guard=None, step0=None):
        """A CasADi integrator from ``T[0]`` to the points ``T[1:]``.

        Its parameters are ``[u, block parameters, envelope ends]``; its
        controls (``u`` of the CasADi integrator, one column per output
        interval) the pieces of a varying input (`_input_ode`).
        `strict`: a NaN or Inf derivative stops it at once (a blow-up is
        found in milliseconds); otherwise it is a failed step that CVODES
        retries with a smaller one (a trial point outside the domain).
        `max_steps`: steps per output interval (default 100000).
        `guard`: ``(output indices, state indices)`` of an envelope
        (`_guarded`); its interval ends follow ``u`` and ``p`` in the
        integrator's parameters. `step0`: the first step (default
        `_first_step` of `T`).
        """
        import casadi as ca
        max_steps = _MAX_STEPS if max_steps is None else max_steps
        step0 = _first_step(T) if step0 is None else float(step0)
        key = (T.tobytes(), method, rtol, np.asarray(atol).tobytes(),
               max_step, jit, strict, max_steps, guard, step0)
        if key not in self._integrators:
            # abstol: one for all states (the smallest of a vector);
            # steps per output interval bounded (a run to a finite-time
            # blow-up would halve its step for ever); an Inf or NaN
            # derivative stops the solver at once (regularity_check)
            plugin, opts = _plugin(method, self.nstates, rtol, atol,
                                   max_step, max_steps, strict)
            opts["step0"] = step0
            if jit:
                opts.update(jit=True, compiler="shell",
                            jit_options={"flags": ["-O2"], "verbose": False,
                                         "directory": _jit_directory()})
            ode, ends = ((self.dx, ca.SX(0, 1)) if guard is None
                         else self._guarded(guard))
            ode, base, controls = self._input_ode(ode)
            dae = {"t": self.t, "x": self.x, "u": controls,
                   "p": ca.vertcat(base, self.p, ends), "ode": ode}
            # (CasADi writes the C source of jit to the working directory)
            where = (contextlib.chdir(_jit_directory()) if jit
                     else contextlib.nullcontext())
            with warnings.catch_warnings(), where:
                warnings.simplefilter("ignore")
                self._integrators[key] = ca.integrator(
                    "loop", plugin, dae, float(T[0]), T[1:].tolist(), opts)
            while len(self._integrators) > 8:
                self._integrators.popitem(last=False)
        return self._integrators[key]

    def advance(self, t0, t1, x0, u, pvals, *, method="cvodes", rtol=1e-6,
                atol=1e-8, max_step=np.inf, jit=False, strict=True,
                envelope=None, max_steps=None):
        """The state at `t1` from `x0` at `t0` (raises `RuntimeError`
        where the integrator stops).

        `u`: the inputs, constant (a vector) or a `PiecewiseLinear`; the
        span is then integrated piece by piece, restarted at each knot
        inside it. One integrator serves every interval: it runs in
        normalised time ``s = (t - t0) / h`` on [0, 1] with ``t0``, ``h``
        and the input's piece among its parameters, so a search that steps
        many intervals (where a run stopped, where it crossed its envelope)
        builds it once, not once per interval. With a finite `max_step` the
        interval gets its own.
        """
        base, varying = _input_parts(u, self.n_ext)
        if varying is None:
            zero = np.zeros(self.n_ext)
            parts = [(float(t0), float(t1), (0.0, zero, zero))]
        else:
            parts = varying.pieces(float(t0), float(t1))
        x = np.asarray(x0, dtype=float)
        for lo, hi, piece in parts:
            x = self._advance_piece(lo, hi, x, base, piece, pvals, method,
                                    rtol, atol, max_step, jit, strict,
                                    envelope, max_steps)
        return x

    def _advance_piece(self, t0, t1, x0, base, piece, pvals, method, rtol,
                       atol, max_step, jit, strict, envelope, max_steps):
        # `advance` over [t0, t1], where the input is one affine piece
        import casadi as ca
        h = float(t1) - float(t0)
        guard, ends = self._guard_values(envelope)
        p = np.concatenate([base, pvals, ends])
        ta, ua, slope = piece
        controls = np.concatenate([[ta], ua, slope])
        if np.isfinite(max_step):
            F = self.integrator(np.array([t0, t1], dtype=float), method,
                                rtol, atol, max_step, jit, strict,
                                max_steps, guard)
            with _quiet():
                return _call(F, {0: x0, 2: p, 3: controls},
                             (self.nstates, 1))[:, 0]
        max_steps = _MAX_STEPS if max_steps is None else max_steps
        key = ("span", method, rtol, np.asarray(atol).tobytes(), jit,
               strict, max_steps, guard)
        if key not in self._integrators:
            s, start, span = (ca.SX.sym(n) for n in ("s", "t0", "h"))
            ode, symbols = ((self.dx, ca.SX(0, 1)) if guard is None
                            else self._guarded(guard))
            ode, u, affine = self._input_ode(ode)
            ode = span * ca.substitute(ode, self.t, start + span * s)
            dae = {"t": s, "x": self.x, "ode": ode, "p": ca.vertcat(
                start, span, u, self.p, symbols, affine)}
            plugin, opts = _plugin(method, self.nstates, rtol, atol, np.inf,
                                   max_steps, strict)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                self._integrators[key] = ca.integrator(
                    "span", plugin, dae, 0.0, [1.0], opts)
        F = self._integrators[key]
        self._integrators.move_to_end(key)
        p = np.concatenate([[t0, h], p, controls])
        with _quiet():
            return _call(F, {0: x0, 2: p}, (self.nstates, 1))[:, 0]

    def _guard_values(self, envelope):
        # (guard indices or None, the interval ends as parameters)
        if not envelope:
            return None, np.zeros(0)
        return ((tuple(envelope.outputs), tuple(envelope.states)),
                np.concatenate([envelope.low, envelope.high]))

    def solve(self, T, X0, u, pvals, *, method="cvodes", rtol=1e-6,
              atol=1e-8, max_step=np.inf, jit=False, strict=True,
              locate=True, envelope=None, max_steps=None):
        """States at the time points `T`, and the failure if any.

        `u`: the inputs, constant (shape ``(ninputs,)``) or sampled at `T`
        and linear between its points (shape ``(ninputs, len(T))``, or a
        `PiecewiseLinear`), python-control's semantics. A varying input is
        integrated exactly: affine in time on each piece (`_input_ode`),
        the solver stopping at its knots only; the first step is fixed by
        the horizon (`_first_step`), so the trajectory does not depend on
        the output points in between (a run whose error test or Newton
        iteration CVODES gives up on is tried once more from CVODES' own
        first step). `envelope` (a `ResolvedEnvelope`): a run that leaves
        it stops at the crossing (`_guarded`). `max_steps`: CVODES steps
        per interval.

        Returns
        -------
        t : ndarray, shape (k,)
        X : ndarray, shape (nstates, k)
        failure : None or (time, reason)
            Where the integrator stopped: the points up to the last one it
            reached are kept (if `locate`: those before the time CVODES
            reports, as the same run reaches them, else found by a search
            from the start; without `locate` only the initial point).
        """
        u = _sampled_input(T, u)
        base, varying = _input_parts(u, self.n_ext)
        guard, ends = self._guard_values(envelope)
        p = np.concatenate([base, pvals, ends])
        step0 = _first_step(T)
        quiet = _quiet()
        for first in (step0, 0.0):
            F = self.integrator(T, method, rtol, atol, max_step, jit, strict,
                                max_steps, guard, first)
            try:
                with quiet if first else _quiet():
                    # (inputs 0, 2 and 3 of an integrator: x0, p and u)
                    X = _call(F, _arguments(X0, p, varying),
                              (self.nstates, T.size - 1))
            except RuntimeError as err:
                if first:
                    reason = _reason(err, max_steps)
                if not any(code in str(err) for code in _GAVE_UP):
                    break
            else:
                return T, np.hstack([X0[:, None], X]), None
            # A loop at the edge of what CVODES can do (a law that chatters
            # at the solver's scale) gets through or not by its step
            # sequence: once more from CVODES' own first step (which
            # depends on T[1]); the points and the reason of a failure are
            # the first run's.
        if not locate:
            return T[:1], X0[:, None], (T[0], f"the solver stopped: {reason}")
        options = dict(method=method, rtol=rtol, atol=atol,
                       max_step=max_step, jit=jit, strict=strict,
                       envelope=envelope)
        settings = (method, rtol, atol, max_step, jit, strict, max_steps,
                    guard, step0)
        stop = _stop_time(quiet.text)
        if stop is not None:
            # the points before the time CVODES gives, as the same run
            # reaches them (one run: the trajectory is the failed one's)
            k = int(np.searchsorted(T, stop * (1 - 1e-5) - 1e-12))
            if 1 <= k < T.size:
                X = self._points(T[:k], X0, u, pvals, options, settings, p,
                                 varying)
                if X.shape[1] == k:
                    return T[:k], X, (T[k - 1],
                                      f"the solver stopped: {reason}")
        # Else the last point reached: from the start again on one
        # integrator (`advance`), in spans that double while they succeed
        # and halve when one fails, each from the last point reached (a
        # few dozen restarts, about two runs to the stop); then the points
        # up to it as one run.
        good, x_good, span = 1, X0, 1
        while good < T.size:
            k = min(good + span, T.size)     # try to reach T[k - 1]
            try:
                x_good = self.advance(T[good - 1], T[k - 1], x_good, u,
                                      pvals, **options)
            except RuntimeError:
                if span == 1:
                    break
                span //= 2
            else:
                good, span = k, span * 2
        X = self._points(T[:good], X0, u, pvals, options, settings, p,
                         varying)
        k = X.shape[1]
        if k == T.size:                     # (the search got through)
            return T, X, None
        return T[:k], X, (T[k - 1], f"the solver stopped: {reason}")

    def _points(self, T, X0, u, pvals, options, settings, p, varying):
        """The states at `T` that a search reached: as one run gives them,
        else point to point (to the last it reaches)."""
        if T.size > 2:
            F = self.integrator(T, *settings)
            try:
                with _quiet():
                    return np.hstack([X0[:, None], _call(
                        F, _arguments(X0, p, varying, T.size),
                        (self.nstates, T.size - 1))])
            except RuntimeError:
                pass
        X = [X0]
        for j in range(1, T.size):
            try:
                X.append(self.advance(T[j - 1], T[j], X[-1], u, pvals,
                                      **options))
            except RuntimeError:
                break
        return np.array(X).T

    def outputs(self, T, X, U, pvals):
        """System outputs at the points: ``(noutputs, N)``."""
        N = T.size
        if N not in self._output_maps:
            self._output_maps[N] = self.out.map(N)
            while len(self._output_maps) > 4:
                self._output_maps.popitem(last=False)
        f = self._output_maps[N]
        return _call(f, {0: T, 1: X, 2: U,
                         3: np.repeat(pvals[:, None], N, axis=1)},
                     (f.size1_out(0), N))


def _first_step(T):
    """CVODES' first step on `T`: a fixed fraction of the horizon.

    Its own estimate depends on the first output time, so that adding time
    points would change the whole trajectory (by about the tolerance); a
    step this small costs CVODES three or four steps to grow out of (by
    up to 1e4 after the first), and keeps its first trial points next to
    the initial state. (Global errors on the test loops are the same as
    with CVODES' estimate, within a factor of two either way, for fixed
    steps from 1e-12 to 1e-6 of the horizon.)
    """
    span = float(T[-1] - T[0])
    return max(1e-10 * span, 1e3 * np.finfo(float).eps
               * max(abs(float(T[0])), abs(float(T[-1]))))


def _sampled_input(T, u):
    # an array of samples at T as its PiecewiseLinear; else as given
    if isinstance(u, PiecewiseLinear) or np.ndim(u) < 2:
        return u
    return PiecewiseLinear(T, u)


def _on_piece(base, piece, t, n):
    """The input at `t` on one affine piece, ``u(t) = base + u_a + s (t -
    t_a)`` with ``piece = (t_a, u_a, s)`` (symbols, SX or MX)."""
    if not n:
        return base
    return base + piece[1:1 + n] + piece[1 + n:] * (t - piece[0])


def _input_parts(u, n):
    """``(base, varying)``: the constant input (zeros for a varying one)
    and the `PiecewiseLinear` of a varying one (else None)."""
    if isinstance(u, PiecewiseLinear):
        if u.constant:
            return u.U[:, 0].copy(), None
        return np.zeros(n), u
    return np.asarray(u, dtype=float).ravel(), None


def _arguments(X0, p, varying, end=None):
    # an integrator's x0, p and, for a varying input, its controls (of the
    # points T[:end])
    args = {0: X0, 2: p}
    if varying is not None:
        args[3] = varying.controls(end)
    return args


def _call(F, args, shape):
    """The first output of `F` as an array of `shape`, from numpy arguments
    by input index, through CasADi's buffer interface: the memory is bound
    as it is (converting a DM result with ``full()`` costs several times
    an integration of the loop)."""
    buf, run = F.buffer()
    # column-major, as CasADi stores matrices; kept alive until run()
    bound = {i: np.ascontiguousarray(np.asarray(a, dtype=float).ravel(
        order="F")) for i, a in args.items()}
    for i, a in bound.items():
        buf.set_arg(i, memoryview(a))
    out = np.zeros(F.sparsity_out(0).nnz())
    buf.set_res(0, memoryview(out))
    run()
    if buf.ret():
        raise RuntimeError(f"{F.name()} returned status {buf.ret()}")
    return out.reshape(shape, order="F")


def _reason(err, steps=None):
    # the last line of an error: CasADi puts its call trace before it;
    # `steps`: the integrator's step budget between two time points
    from .backends import budget_spent
    if isinstance(err, KeyError) and err.args:
        # a block's law reads a parameter it does not declare (given to
        # the interconnection, say): the trace knows declared ones only
        return (f"it reads params[{err.args[0]!r}], which it does not "
                f"declare (the trace holds a block's declared parameters "
                f"only: give it in the block's params)")
    lines = [s.strip() for s in str(err).splitlines() if s.strip()]
    text = lines[-1] if lines else type(err).__name__
    if "truth value" in text and "CasADi" in text:
        return ("it branches in Python on a signal (an `if` or a comparison "
                "on a symbol); write the branch with m.if_else, np.where, "
                "abs, m.fmin or m.fmax to compile it")
    if "CV_TOO_MUCH_WORK" in text or "IDA_TOO_MUCH_WORK" in text:
        return budget_spent("IDAS" if "IDA_" in text else "CVODES",
                            f"{steps or _MAX_STEPS} steps")
    return text.split("casadi/core/", 1)[-1] if "casadi/core/" in text \
        else text


def _plugin(method, nstates, rtol, atol, max_step, max_steps, strict):
    """CasADi's integrator plugin for `method` and its options."""
    plugin, extra = _PLUGINS[method]
    opts = _cvodes_options(nstates, rtol, atol, max_step, max_steps, strict,
                           newton=method != "adams")
    return plugin, {**opts, **extra}


def _cvodes_options(nstates, rtol, atol, max_step, max_steps, strict,
                    newton=True):
    # abstol: one for all states (the smallest of a vector)
    opts = {"abstol": float(np.min(atol)), "reltol": float(rtol),
            "max_num_steps": max_steps, "regularity_check": strict}
    if np.isfinite(max_step):
        opts["max_step_size"] = float(max_step)
    if newton and nstates > 16:
        # sparse LU for the large loops' sparse Jacobians (shaft4-dsc: 22
        # against 38 ms; no gain on cstr-dsc)
        opts["linear_solver"] = "csparse"
    return opts


class _Quietly:
    # a CasADi function called with its printed failure silenced
    def __init__(self, f):
        self.f = f

    def __call__(self, *args):
        with _quiet():
            return self.f(*args)


class _quiet:
    # CVODES and CasADi print a failure on stdout and stderr as well as
    # raising it: the exception is what is reported; what they printed is
    # kept in `text` (CVODES says there at which time it stopped)
    def __enter__(self):
        import os
        import sys
        import tempfile
        self._saved, self.text = [], ""
        try:
            sys.stdout.flush()
            sys.stderr.flush()
            self._sink = tempfile.TemporaryFile()
            for fd in (1, 2):
                self._saved.append((fd, os.dup(fd)))
                os.dup2(self._sink.fileno(), fd)
        except OSError:
            self.__exit__()
        return self

    def __exit__(self, *exc):
        import os
        for fd, saved in self._saved:
            os.dup2(saved, fd)
            os.close(saved)
        if self._saved:
            self._sink.seek(0)
            self.text = self._sink.read().decode(errors="replace")
            self._sink.close()
        self._saved = []
        return False


def _stop_time(text):
    """The time at which CVODES says it stopped (its message "At t = ..."),
    or None."""
    import re
    found = re.findall(r"At t\s*=\s*([-+0-9.eE]+)", text)
    try:
        return float(found[-1]) if found else None
    except ValueError:
        return None


def _structure(sys, plan):
    """A hashable key of the loop's structure, or None when a block has no
    declared law structure (then the trace is kept on `sys` only)."""
    parts = []
    for blk in plan.blocks:
        s = blk.sys
        if isinstance(s, LawSystem) and s.law_key is not None:
            law = s.law_key
        elif isinstance(s, ct.StateSpace) and not isinstance(
                s, ct.InterconnectedSystem):
            law = ("ss",) + tuple(np.asarray(M, dtype=float).tobytes()
                                  for M in (s.A, s.B, s.C, s.D))
        else:
            return None
        shapes = tuple((k, np.shape(_pycontrol.params_of(s).get(k, v)))
                       for k, v in s.params.items())
        parts.append((blk.name, law, s.nstates, s.ninputs, s.noutputs,
                      tuple(s.state_labels), blk.feedthrough, shapes,
                      tuple(blk.sel), None if blk.gain is None
                      else blk.gain.tobytes()))
    try:
        key = (tuple(parts), plan.output_matrix.tobytes(), plan.n_ext)
        hash(key)
    except TypeError:
        return None
    return key


def compile_loop(sys, plan=None):
    """The `CompiledLoop` of `sys`, traced once per loop structure.

    Parameters
    ----------
    sys : control.NonlinearIOSystem
        With its parameters applied (`avscctl._pycontrol.apply_params`).
    plan : Plan, optional
        Its Python plan (built if not given).

    Returns
    -------
    CompiledLoop

    Raises
    ------
    Untraceable
        Naming the block that does not trace, and why.
    ImportError
        If CasADi is not installed.
    """
    import casadi  # noqa: F401  (ImportError here, not mid-trace)
    if plan is None:
        plan = Plan(sys, sys.ninputs or 0)
    key = _structure(sys, plan)
    if key is not None:
        kept = _cache.get(key)
    else:
        try:
            kept = _by_system.get(sys)
        except TypeError:                      # not weakly referable
            kept = None
    if kept is not None:
        # a trace is reused only where it still gives the float law's
        # derivative: the key cannot see closed-over values, module
        # constants or parameters a block reads but does not declare
        try:
            _check_against_plan(kept, sys, plan)
        except Untraceable:
            pass                                  # traced again below
        else:
            if key is not None:
                _cache.move_to_end(key)
            return kept
    loop = CompiledLoop(sys, plan)
    _check_against_plan(loop, sys, plan)
    if key is not None:
        _cache[key] = loop
        while len(_cache) > _CACHE_SIZE:
            _cache.popitem(last=False)
    else:
        try:
            _by_system[sys] = loop
        except TypeError:                      # not weakly referable
            pass
    return loop


class TraceMismatch(Untraceable):
    """A loop that traced but whose trace computes another derivative than
    its Python plan: a law that dropped a symbol, or a fault in the
    package (`simulate` says so with a `TraceMismatchWarning`)."""


def _check_against_plan(loop, sys, plan):
    """The trace must give the Python plan's derivative and outputs: at the
    origin shifted by 0.1 and at a pseudo-random point (a law that traced
    but computes something else, e.g. a numpy call that ignored a symbol,
    or a column-major reshape)."""
    rng = np.random.default_rng(12345)
    pvals = loop.parameter_values(sys)
    for scale in (0.0, 0.3):
        x = 0.1 + scale * rng.standard_normal(plan.nstates)
        u = 0.1 + scale * rng.standard_normal(plan.n_ext)
        t = 0.25 + scale
        with warnings.catch_warnings(), np.errstate(all="ignore"):
            warnings.simplefilter("ignore")
            try:
                expected = plan.rhs(t, x, u)
                expected_y = plan.outputs(np.array([t]), x[:, None],
                                          u[:, None])[:, 0]
            except Exception:                # noqa: BLE001 (outside domain)
                continue
        got = np.array(loop.rhs(t, x, u, pvals)).ravel()
        got_y = loop.outputs(np.array([t]), x[:, None], u[:, None],
                             pvals)[:, 0]
        for what, labels, g, e in (
                ("derivative", sys.state_labels, got, expected),
                ("output", sys.output_labels, got_y, expected_y)):
            _check_values(what, labels, g, e)


def _check_values(what, labels, got, expected):
    # the traced values against the plan's where the plan's are finite
    ok = np.isfinite(expected)
    if np.allclose(got[ok], expected[ok], rtol=1e-9, atol=1e-9):
        return
    with np.errstate(invalid="ignore"):
        worst = int(np.argmax(np.where(
            ok, np.nan_to_num(np.abs(got - expected), nan=np.inf), 0)))
    hint = ""
    if np.isnan(got[worst]):
        # a NaN constant in the trace
        hint = ("; a NaN on symbols: a function converted a signal to a "
                "float (math.sin, math.exp, float(), int() of a state): "
                "write it with numpy (np.sin) or the math namespace m "
                "(m.sin) to compile it")
    raise TraceMismatch(None, f"the trace disagrees with the Python plan on "
                        f"the {what} {labels[worst]!r} ({got[worst]:.6g} "
                        f"against {expected[worst]:.6g}){hint}")


@functools.cache
def _jit_directory():
    """A temporary folder for the C sources and libraries of jit (CasADi
    writes them to the working directory otherwise, and removes them
    itself when the functions are freed)."""
    import tempfile
    return tempfile.mkdtemp(prefix="avscctl-jit-")


@functools.cache
def jit_works():
    """Whether CasADi can compile a function with the system C compiler."""
    import casadi as ca
    x = ca.SX.sym("x")
    try:
        with _quiet():
            f = ca.Function("jit_probe", [x], [x * x],
                            {"jit": True, "compiler": "shell",
                             "jit_options": {"verbose": False,
                                             "directory": _jit_directory()}})
            return float(f(3.0)) == 9.0
    except RuntimeError:
        return False

"""Simulation of python-control systems, each block evaluated once per call.

`control.input_output_response` evaluates an `InterconnectedSystem` by
fixed-point iteration: every block's output is recomputed, sweep after
sweep, until the block inputs stop changing (up to ``len(syslist) + 1``
sweeps per derivative call). `simulate` orders the blocks once, before the
solve, so that every block's inputs are ready when it is reached; each
derivative call then evaluates each block's output and derivative at most
once (not at all where its time, state and inputs are those of one of the
last calls: the solver repeats points). The order and the index arrays come
from the interconnect's own connection maps (``connect_map``,
``input_map``, ``output_map``), so the system simulated is the one
python-control would simulate.
"""

import contextlib
import functools
import math
import numbers
import operator
import warnings
from collections.abc import Mapping

import control as ct
import numpy as np
from scipy.integrate import OdeSolver, ode, solve_ivp
from threadpoolctl import ThreadpoolController

from . import _checks

__all__ = ["simulate", "SimulationError"]

#: Solvers of `scipy.integrate.solve_ivp` accepted by name.
METHODS = ("RK45", "RK23", "DOP853", "Radau", "BDF", "LSODA")

# Random points at which a block is probed for direct feedthrough.
_N_PROBES = 3


@functools.cache
def _threadpools():
    # scans the loaded libraries: once, on first use
    return ThreadpoolController()


def _blas_threads(threads):
    """Context limiting the BLAS libraries to `threads` (None: as they are).

    The implicit solvers factor the Jacobian with LAPACK at every few
    steps: for the loops' few hundred states one thread is faster than two
    (shaft4-dsc: 4.55 against 4.92 s wall, half the CPU), and threads that
    wait on each other cost most where processes share the cores (sweeps).
    """
    if threads is None:
        return contextlib.nullcontext()
    return _threadpools().limit(limits=threads, user_api="blas")


#: Smallest relative tolerance: 100 machine epsilons, as in solve_ivp.
_RTOL_MIN = 100 * np.finfo(float).eps


class SimulationError(RuntimeError):
    """A simulation stopped before the last time point.

    Raised by `simulate` when the solver fails, a state or output becomes
    NaN or infinite, or a state leaves the given bound.

    Parameters
    ----------
    message : str
        What stopped the run, and when.
    response : control.TimeResponseData
        The response up to the last time point where every state and
        output was finite, with ``success=False``.
    time : float
        Time at which the run stopped.

    Attributes
    ----------
    response : control.TimeResponseData
    time : float
    """

    def __init__(self, message, response, time):
        super().__init__(message)
        self.response = response
        self.time = time


class _NonFinite(Exception):
    # Raised from the right-hand side to stop the solver: LSODA does not
    # recover from an infinite derivative, it retries forever.
    def __init__(self, t, x):
        super().__init__(t)
        self.t, self.x = t, x


def _has_feedthrough(blk, rng):
    """Whether the output of `blk` depends on its input."""
    flag = getattr(blk, "direct_feedthrough", None)
    if flag is not None:
        return bool(flag)
    if blk.ninputs == 0:
        return False
    if isinstance(blk, ct.StateSpace):
        return bool(np.any(blk.D != 0))
    # Probe: any change of the output when the input moves is feedthrough.
    usable = 0
    with warnings.catch_warnings(), np.errstate(all="ignore"):
        warnings.simplefilter("ignore")
        for _ in range(_N_PROBES):
            t = rng.uniform(0.0, 1.0)
            x = rng.standard_normal(blk.nstates)
            u = rng.standard_normal(blk.ninputs)
            du = rng.standard_normal(blk.ninputs)
            try:
                y0, y1 = blk._out(t, x, u), blk._out(t, x, u + du)
            except Exception:   # a probe point outside the block's domain
                continue
            if not (np.all(np.isfinite(y0)) and np.all(np.isfinite(y1))):
                continue
            usable += 1
            if np.any(y0 != y1):
                return True
    # With no usable probe point, assume feedthrough: a false algebraic loop
    # is reported, a wrong answer would not be.
    return usable == 0


def _direct(blk, method, name, nx, nu, size):
    """``(f, params)`` evaluating ``blk.method`` as ``f(t, x, u, params)``.

    The block's own function with its current parameters, skipping
    python-control's reshaping wrapper (a tenth of the run time), when the
    class does not override the wrapper and the function returns a flat
    vector of `size` (checked once, at zero); else the wrapper.
    """
    fcn, params = getattr(blk, name), blk._current_params
    wrapper = getattr(blk, method)
    if fcn is not None and (getattr(type(blk), method)
                            is getattr(ct.NonlinearIOSystem, method)):
        with warnings.catch_warnings(), np.errstate(all="ignore"):
            warnings.simplefilter("ignore")
            try:
                shape = np.shape(fcn(0.0, np.zeros(nx), np.zeros(nu), params))
            except Exception:   # outside the block's domain: keep the wrapper
                shape = None
        if shape == (size,) or (size == 1 and shape == ()):
            return fcn, params
    return (lambda t, x, u, p: wrapper(t, x, u)), None


class _Block:
    """One block of a plan: its functions and where its signals live."""

    __slots__ = ("sys", "name", "xs", "us", "ys", "sel", "gain",
                 "feedthrough", "out", "out_params", "rhs", "rhs_params",
                 "law", "law_params", "vectorized", "zero_u")

    def gather(self, buf):
        # Block input from the signal buffer (last axis: signals).
        u = buf[..., self.sel]
        return u if self.gain is None else u @ self.gain.T


def _fast_law(blk):
    """The block's ``fast_law`` (see `simulate`), or None."""
    law = getattr(blk, "fast_law", None)
    plain = all(getattr(type(blk), m) is getattr(ct.NonlinearIOSystem, m)
                for m in ("_out", "_rhs"))
    return law if callable(law) and plain else None


def _values(y):
    # A block's output or derivative as a list (or tuple) of numbers
    if isinstance(y, np.ndarray):
        y = y.tolist()
        return y if isinstance(y, list) else [y]
    return y if isinstance(y, (list, tuple)) else [y]


def _getter(sel, gain, floats):
    """``get(sig)``: a block's input from the signal list `sig`.

    A tuple or list of floats if `floats`, else an ndarray.
    """
    sel = tuple(int(i) for i in sel)
    if not sel:
        get = lambda sig: ()                              # noqa: E731
    elif sel == tuple(range(sel[0], sel[0] + len(sel))):
        span = slice(sel[0], sel[0] + len(sel))           # contiguous
        get = lambda sig: sig[span]                       # noqa: E731
    elif len(sel) == 1:
        j = sel[0]
        get = lambda sig: (sig[j],)                       # noqa: E731
    else:
        get = operator.itemgetter(*sel)                   # a tuple, in C
    if gain is not None:
        if floats:
            return lambda sig: (gain @ np.array(get(sig), dtype=float)).tolist()
        return lambda sig: gain @ np.array(get(sig), dtype=float)
    if floats:
        return get
    return lambda sig: np.array(get(sig), dtype=float)


def _law_op(blk, first, memo=False):
    """The evaluation of a block with a ``fast_law``, as ``op(t, x, xl, sig,
    xd)``: in the ordered pass (`first`) or, for a block without direct
    feedthrough, its derivative after the ordered pass. With `memo`, a
    block with feedthrough and states keeps its last two results."""
    law, p, xs, ys = blk.law, blk.law_params, blk.xs, blk.ys
    get = _getter(blk.sel, blk.gain, floats=True)
    dynamic = xs.stop > xs.start
    if not first:
        def op(t, x, xl, sig, xd):
            xd[xs] = law(t, xl[xs], get(sig), p)[1]
    elif not blk.feedthrough:
        def op(t, x, xl, sig, xd):
            sig[ys] = law(t, xl[xs], None, p)[0]     # output from the state
    elif dynamic and memo:
        # The last two points and results: the solver's Jacobian columns
        # move one state at a time from a base point, so the blocks that do
        # not see that state are at the base point again. Equal floats are
        # equal bits, but for 0.0 == -0.0: a point with a zero is always
        # evaluated.
        cache = [[None] * 4, [None] * 4]      # [t, x, u, (y, dx)], newest first

        def op(t, x, xl, sig, xd):
            xb, ub = xl[xs], get(sig)
            new, old = cache
            if t == new[0] and xb == new[1] and ub == new[2]:
                result = new[3]
            elif t == old[0] and xb == old[1] and ub == old[2]:
                result = old[3]
                cache.reverse()
            else:
                result = law(t, xb, ub, p)
                if not (0.0 in xb or 0.0 in ub or t == 0.0):
                    cache[0], cache[1] = [t, xb, ub, result], new
            sig[ys], xd[xs] = result
    elif dynamic:
        def op(t, x, xl, sig, xd):
            sig[ys], xd[xs] = law(t, xl[xs], get(sig), p)
    else:
        def op(t, x, xl, sig, xd):
            sig[ys] = law(t, xl[xs], get(sig), p)[0]
    return op


def _source_op(blk):
    """The evaluation of a block without states or inputs (a reference):
    its output depends on the time only, so is computed once per time.

    The solver's Newton iterations and Jacobian columns repeat the time:
    over half the derivative calls of a stiff loop.
    """
    ys, p = blk.ys, blk.law_params
    if blk.law is not None:
        law = blk.law
        evaluate = lambda t: list(law(t, [], (), p)[0])   # noqa: E731
    else:
        out, po, x0, u0 = blk.out, blk.out_params, np.zeros(0), blk.zero_u
        evaluate = lambda t: list(_values(out(t, x0, u0, po)))  # noqa: E731
    last = [None, None]                   # time, output

    def op(t, x, xl, sig, xd):
        if t != last[0] or t == 0.0:      # (0.0 == -0.0: recompute at 0)
            last[1] = evaluate(t)
            last[0] = t
        sig[ys] = last[1]

    return op


def _generic_op(blk, first):
    """As `_law_op`, for a block evaluated by its own output and update
    functions, on ndarrays."""
    out, po, rhs, pr = blk.out, blk.out_params, blk.rhs, blk.rhs_params
    xs, ys, zero_u = blk.xs, blk.ys, blk.zero_u
    get = _getter(blk.sel, blk.gain, floats=False)
    dynamic = xs.stop > xs.start
    if not first:
        def op(t, x, xl, sig, xd):
            xd[xs] = _values(rhs(t, x[xs], get(sig), pr))
    elif not blk.feedthrough:
        def op(t, x, xl, sig, xd):
            sig[ys] = _values(out(t, x[xs], zero_u, po))
    elif dynamic:
        def op(t, x, xl, sig, xd):
            ub, xb = get(sig), x[xs]
            sig[ys] = _values(out(t, xb, ub, po))
            xd[xs] = _values(rhs(t, xb, ub, pr))
    else:
        def op(t, x, xl, sig, xd):
            sig[ys] = _values(out(t, x[xs], get(sig), po))
    return op


class _Plan:
    """Evaluation order and index arrays of one system, fixed before a solve.

    Signals live in one list of floats ``[block outputs | external inputs |
    0]``. Each block's input is gathered from it by index (through a small
    matrix when an input sums or scales signals). Blocks are evaluated in
    `order`, each after the blocks that feed it, except that a block
    without direct feedthrough needs nothing: its output is evaluated with a
    zero input, and it breaks every cycle through it.

    Each block is one precompiled step ``op(t, x, xl, sig, xd)``: a block
    with direct feedthrough gets its output and derivative in the ordered
    pass, one without feedthrough its output there and its derivative in a
    second pass. A block with a ``fast_law`` is called once per step on
    lists of floats; any other block through its output and update
    functions (with its parameters, not python-control's wrappers) on
    ndarrays.

    Parameters
    ----------
    sys : control.NonlinearIOSystem
        An `InterconnectedSystem`, or any other system as a one-block
        diagram. Its parameters must already be applied
        (``sys._update_params``): the blocks' current parameters are used.
    ninputs : int
        Number of external inputs (given, as ``sys.ninputs`` may be None).
    """

    def __init__(self, sys, ninputs):
        rng = np.random.default_rng(0)            # reproducible probing
        if isinstance(sys, ct.InterconnectedSystem):
            subsystems = list(sys.syslist)
            index = {i: name for name, i in sys.syslist_index.items()}
            names = [index.get(i, s.name) for i, s in enumerate(subsystems)]
            sizes = [(s.nstates, s.ninputs, s.noutputs) for s in subsystems]
            feedthrough = [_has_feedthrough(s, rng) for s in subsystems]
            connect, inmap = sys.connect_map, sys.input_map
            outmap = sys.output_map
        else:
            # One block: external inputs feed it, its outputs are the
            # system's; nothing to order, so no probing.
            subsystems, names = [sys], [sys.name]
            ni, no = ninputs, sys.noutputs
            sizes, feedthrough = [(sys.nstates, ni, no)], [True]
            connect, inmap = np.zeros((ni, no)), np.eye(ni)
            outmap = np.hstack([np.eye(no), np.zeros((no, ni))])
        n_out, n_ext = connect.shape[1], inmap.shape[1]
        self.n_in, self.n_out, self.n_ext = connect.shape[0], n_out, n_ext
        self.ext = slice(n_out, n_out + n_ext)
        # Signals [block outputs | external inputs | 0]: the last slot is a
        # constant 0 for unconnected inputs
        self.n_signals = n_out + n_ext + 1
        self.sig = [0.0] * self.n_signals         # the rhs's, reused
        self.output_map = outmap
        source = np.hstack([connect, inmap, np.zeros((self.n_in, 1))])

        blocks, producer = [], np.empty(n_out, dtype=int)
        ns = ni = no = 0
        for b, sub in enumerate(subsystems):
            (nx, nu, ny), blk = sizes[b], _Block()
            blk.sys, blk.name, blk.feedthrough = sub, names[b], feedthrough[b]
            blk.xs = slice(ns, ns + nx)
            blk.us = slice(ni, ni + nu)
            blk.ys = slice(no, no + ny)
            producer[blk.ys] = b
            ns, ni, no = ns + nx, ni + nu, no + ny
            blk.sel, blk.gain = _selection(source[blk.us],
                                           zero_slot=source.shape[1] - 1)
            blk.out, blk.out_params = _direct(sub, "_out", "outfcn", nx, nu,
                                              ny)
            blk.rhs, blk.rhs_params = _direct(sub, "_rhs", "updfcn", nx, nu,
                                              nx)
            blk.law, blk.law_params = _fast_law(sub), sub._current_params
            # Output functions that take columns of points at once
            blk.vectorized = blk.out_params is not None and (
                getattr(sub, "vectorized_output", False) is True
                or (isinstance(sub, ct.StateSpace)
                    and not isinstance(sub, ct.InterconnectedSystem)))
            blk.zero_u = np.zeros(nu)
            blocks.append(blk)
        self.nstates = ns
        self.blocks = blocks
        self.dynamic = [blk for blk in blocks if blk.xs.stop > blk.xs.start]
        self.xd = [0.0] * ns

        # Block b waits for the producers of its inputs if it has feedthrough
        deps = []
        for blk in blocks:
            cols = np.flatnonzero(np.any(source[blk.us, :n_out] != 0, axis=0))
            deps.append(set(producer[cols].tolist()) if blk.feedthrough
                        else set())
        order = _evaluation_order(deps, names)
        self.order = [blocks[b] for b in order]

        # States each block's output depends on (through the blocks with
        # feedthrough that feed it): a block that some state does not reach
        # is worth memoising (see _law_op)
        reach = {}
        for b in order:
            blk = blocks[b]
            reach[b] = set(range(blk.xs.start, blk.xs.stop)).union(
                *(reach[d] for d in deps[b]))
        ops = []
        for b in order:
            blk = blocks[b]
            if blk.xs.stop == blk.xs.start and blk.us.stop == blk.us.start:
                ops.append(_source_op(blk))
            elif blk.law is not None:
                ops.append(_law_op(blk, True, memo=len(reach[b]) < ns))
            else:
                ops.append(_generic_op(blk, True))
        after = [blk for blk in self.dynamic if not blk.feedthrough]
        ops += [(_law_op if blk.law else _generic_op)(blk, False)
                for blk in after]
        self.ops = ops
        self.op_blocks = self.order + after      # the block of each op

    def rhs(self, t, x, u):
        """State derivative of the whole system at ``(t, x, u)``.

        Parameters
        ----------
        t : float
        x : ndarray, shape (nstates,)
        u : ndarray, shape (ninputs,)
            External inputs.

        Returns
        -------
        ndarray, shape (nstates,)
        """
        sig, xd = self.sig, self.xd
        if self.n_ext:
            sig[self.ext] = u.tolist()
        xl = x.tolist()
        for op in self.ops:
            op(t, x, xl, sig, xd)
        if len(xd) != self.nstates or len(sig) != self.n_signals:
            raise ValueError(self._wrong_count(t, x, u))
        return np.array(xd)

    def _wrong_count(self, t, x, u):
        """Message naming the first block whose output or derivative has
        the wrong length (the lists it resized are made anew)."""
        nsig, culprit = self.n_signals, None
        sig, xd = [0.0] * nsig, [0.0] * self.nstates
        if self.n_ext:
            sig[self.ext] = u.tolist()
        xl = x.tolist()
        for op, blk in zip(self.ops, self.op_blocks):
            op(t, x, xl, sig, xd)
            if len(sig) != nsig or len(xd) != self.nstates:
                culprit = blk
                break
        self.sig, self.xd = [0.0] * nsig, [0.0] * self.nstates
        if culprit is None:
            return "a block returned the wrong number of outputs or derivatives"
        return (f"block {culprit.name!r} returned the wrong number of outputs"
                f" or derivatives (it has {culprit.ys.stop - culprit.ys.start}"
                f" output(s) and {culprit.xs.stop - culprit.xs.start} "
                f"state(s))")

    def outputs(self, T, X, U):
        """System outputs at many time points.

        Blocks whose output function takes columns of points are evaluated
        once for all points; the others point by point.

        Parameters
        ----------
        T : ndarray, shape (N,)
        X : ndarray, shape (nstates, N)
        U : ndarray, shape (ninputs, N)

        Returns
        -------
        ndarray, shape (noutputs, N)
        """
        N = len(T)
        buf = np.zeros((N, self.n_signals))
        buf[:, self.ext] = U.T
        Xt = np.ascontiguousarray(X.T)
        times = T.tolist()
        for blk in self.order:
            ub = (blk.gather(buf) if blk.feedthrough
                  else np.zeros((N, blk.zero_u.size)))
            xb = Xt[:, blk.xs]
            ny = blk.ys.stop - blk.ys.start
            if blk.vectorized:
                y = blk.out(T, xb.T, ub.T, blk.out_params)
                buf[:, blk.ys] = np.asarray(y).reshape(-1, N).T
                continue
            if blk.law is not None:
                law, p = blk.law, blk.law_params
                xl = xb.tolist()
                ul = ub.tolist() if blk.feedthrough else [None] * N
                rows = [law(times[k], xl[k], ul[k], p)[0] for k in range(N)]
            else:
                out, p = blk.out, blk.out_params
                # rows of the block's states and inputs (one empty array
                # for all points where it has none: a source)
                xr = xb if xb.shape[1] else [xb[0]] * N
                ur = ub if ub.shape[1] else [ub[0]] * N
                rows = [out(T[k], xr[k], ur[k], p) for k in range(N)]
            try:                # fast for rows of lists or 1-D arrays
                values = np.concatenate(rows)
            except ValueError:  # rows of scalars (0-d)
                values = np.array(rows, dtype=float)
            buf[:, blk.ys] = values.reshape(N, ny)
        # System outputs may also pick block inputs: gather them all
        inputs = np.zeros((N, self.n_in))
        for blk in self.blocks:
            inputs[:, blk.us] = blk.gather(buf)
        signals = np.hstack([buf[:, :self.n_out], inputs])
        return self.output_map @ signals.T

    def diagnose(self, t, x, u):
        """First block signal that is not finite at ``(t, x, u)``.

        Returns
        -------
        tuple of str or None
            ``(block name, description of the signal)``, or None when every
            state, output and derivative is finite there.
        """
        with warnings.catch_warnings(), np.errstate(all="ignore"):
            warnings.simplefilter("ignore")
            for blk in self.dynamic:
                bad = ~np.isfinite(x[blk.xs])
                if bad.any():
                    return blk.name, \
                        f"state {blk.sys.state_labels[np.argmax(bad)]!r}"
            buf, inputs = np.zeros(self.n_signals), {}
            buf[self.ext] = u
            for blk in self.order:
                ub = blk.gather(buf) if blk.feedthrough else blk.zero_u
                inputs[blk] = ub
                y = np.asarray(blk.sys._out(t, x[blk.xs], ub)).reshape(-1)
                buf[blk.ys] = y
                bad = ~np.isfinite(y)
                if bad.any():
                    return blk.name, \
                        f"output {blk.sys.output_labels[np.argmax(bad)]!r}"
            for blk in self.dynamic:
                ub = inputs[blk] if blk.feedthrough else blk.gather(buf)
                dx = np.asarray(blk.sys._rhs(t, x[blk.xs], ub)).reshape(-1)
                bad = ~np.isfinite(dx)
                if bad.any():
                    label = blk.sys.state_labels[np.argmax(bad)]
                    return blk.name, f"derivative of state {label!r}"
        return None


def _selection(rows, zero_slot):
    """Index array (and gain matrix, or None) that gathers a block input.

    Parameters
    ----------
    rows : ndarray, shape (n_block_inputs, n_signals)
        The block's rows of ``[connect_map | input_map | 0]``.
    zero_slot : int
        Index of the constant-zero signal, fed to unconnected inputs.
    """
    nonzero = rows != 0
    single = nonzero.sum(axis=1) <= 1
    if np.all(single) and np.all(rows[nonzero] == 1):
        # Plain wiring: each input copies one signal (or the zero slot)
        return np.where(nonzero.any(axis=1), np.argmax(nonzero, axis=1),
                        zero_slot), None
    cols = np.flatnonzero(nonzero.any(axis=0))
    return cols, rows[:, cols]


def _evaluation_order(deps, names):
    """Blocks ordered so that each follows the blocks in ``deps[b]``.

    Raises
    ------
    ValueError
        If the dependencies have a cycle (an algebraic loop).
    """
    done, order, pending = set(), [], list(range(len(deps)))
    while pending:
        ready = False
        for b in list(pending):
            if deps[b] <= done:
                order.append(b)
                done.add(b)
                pending.remove(b)
                ready = True
        if not ready:
            # Walk back from a waiting block through waiting producers
            path, seen, b = [], {}, pending[0]
            while b not in seen:
                seen[b] = len(path)
                path.append(b)
                b = min(deps[b] - done)
            cycle = path[seen[b]:][::-1]
            loop = " -> ".join(names[c] for c in cycle + cycle[:1])
            raise ValueError(
                f"algebraic loop through blocks {loop}: each block's output "
                "depends on its input; break the loop with a block whose "
                "output depends on its state only, or set "
                "direct_feedthrough = False on a block without feedthrough")
    return order


def _time_points(T):
    T = _checks.vector("T", T, broadcast=False)
    if T.size < 2:
        raise ValueError(f"T must hold at least 2 time points, got {T.size}")
    if np.any(np.diff(T) <= 0):
        raise ValueError("T must be strictly increasing")
    return T


def _n_inputs(sys, U, n_times):
    # Undeclared inputs are counted from U, as input_output_response does.
    if sys.ninputs is not None:
        return sys.ninputs
    shape = np.shape(U)
    if len(shape) == 2:
        return shape[0]
    return 1 if len(shape) == 0 or shape[0] == n_times else shape[0]


def _input_array(U, ninputs, T):
    n = T.size
    try:
        arr = np.asarray(U, dtype=float)
    except (TypeError, ValueError):
        raise TypeError("U must be a number or an array of numbers, "
                        f"got {U!r}") from None
    if arr.ndim == 0:
        arr = np.full((ninputs, n), float(arr))
    elif arr.ndim == 1 and arr.size == ninputs:
        arr = np.repeat(arr[:, None], n, axis=1)      # constant input
    elif arr.ndim == 1 and ninputs == 1 and arr.size == n:
        arr = arr[None, :]
    elif arr.shape != (ninputs, n):
        raise ValueError(
            f"U must be a scalar, a vector of length {ninputs} or an array "
            f"of shape ({ninputs}, {n}), got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError("U must be finite")
    return arr


def _interpolate(T, U, t):
    """U sampled at T, linearly at t (a time or an array of times).

    As `input_output_response` does, extrapolating linearly outside T.
    """
    idx = np.clip(np.searchsorted(T, t, side="left"), 1, len(T) - 1)
    dt = (t - T[idx - 1]) / (T[idx] - T[idx - 1])
    return U[:, idx - 1] * (1.0 - dt) + U[:, idx] * dt


def _input_function(T, U):
    """``u(t)`` for the solver; no interpolation for a constant input."""
    if U.shape[0] == 0 or np.all(U == U[:, :1]):
        u0 = U[:, 0].copy()
        return lambda t: u0
    return lambda t: _interpolate(T, U, t)


def _check_options(method, rtol, atol, max_step, bound, nstates):
    if isinstance(method, str):
        if method not in METHODS:
            raise ValueError(f"method must be one of {METHODS} or an "
                             f"OdeSolver class, got {method!r}")
    elif not (isinstance(method, type) and issubclass(method, OdeSolver)):
        raise TypeError(f"method must be a solver name or an OdeSolver "
                        f"class, got {method!r}")
    rtol = _checks.positive("rtol", rtol)
    if rtol < _RTOL_MIN:
        # (solve_ivp would raise rtol to it with a warning; LSODA stops)
        raise ValueError(f"rtol must be >= {_RTOL_MIN:.3g} (100 machine "
                         f"epsilons), got {rtol:g}")
    atol = (_checks.positive("atol", atol) if np.ndim(atol) == 0 else
            _checks.vector("atol", atol, length=nstates, positive=True))
    if not isinstance(max_step, numbers.Real) or isinstance(max_step, bool):
        raise TypeError(f"max_step must be a real number, got {max_step!r}")
    if not max_step > 0:
        raise ValueError(f"max_step must be > 0 (inf for no limit), "
                         f"got {max_step}")
    if bound is not None:
        bound = _checks.positive("bound", bound)
    return rtol, atol, float(max_step), bound


def _derivative(plan, ufun, last):
    """The solver's ``fun(t, x)``: the plan's derivative, checked finite.

    Records the time of each call in ``last[0]``; raises `_NonFinite`.
    """
    # all finite? In Python for a few states (a third of numpy's time)
    finite = ((lambda dx: all(map(math.isfinite, dx.tolist())))
              if plan.nstates <= 32 else (lambda dx: np.isfinite(dx).all()))

    def fun(t, x):
        last[0] = t
        dx = plan.rhs(t, x, ufun(t))
        if not finite(dx):
            raise _NonFinite(t, x.copy())
        return dx
    return fun


def _integrate_lsoda(plan, T, X0, ufun, rtol, atol, max_step):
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
    """
    last = [T[0]]
    fun = _derivative(plan, ufun, last)

    def start(x, t):
        solver = ode(fun)
        # nsteps: steps allowed between two time points (solve_ivp: no
        # limit)
        solver.set_integrator(
            "lsoda", rtol=rtol, atol=atol, nsteps=2**31 - 1,
            max_step=0.0 if max_step == np.inf else max_step)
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
    except _NonFinite as err:
        failure = (err.t, None, (err.t, err.x))
    return T[:k], X[:, :k], failure, restarts


def _integrate(plan, T, X0, ufun, labels, bound, **solver):
    """Solve from T[0] to T[-1]; return times, states and the failure.

    The failure is None or ``(time, reason, point)``, with `point` the
    ``(t, x)`` at which a derivative was not finite (else None); last, the
    times of solver restarts (see `_integrate_lsoda`). `solver` holds the
    keywords of `solve_ivp`.
    """
    if solver["method"] == "LSODA" and bound is None:
        return _integrate_lsoda(plan, T, X0, ufun, solver["rtol"],
                                solver["atol"], solver["max_step"])
    last = [T[0]]       # time of the last derivative call
    fun = _derivative(plan, ufun, last)
    events = None
    if bound is not None:
        def leave(t, x):
            return bound - np.max(np.abs(x))
        leave.terminal, leave.direction = True, -1
        events = [leave]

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
                                events=events, **solver)
            break
        except _NonFinite as err:
            # solve_ivp keeps nothing once stopped: solve again up to the
            # last time point before the failure, to report the response
            if failure is None:
                failure = (err.t, None, (err.t, err.x))
            t_end = T[np.searchsorted(T, err.t, side="left") - 1]
    if failure is None and sol.status == 1:
        te, xe = sol.t_events[0][0], sol.y_events[0][0]
        label = labels[int(np.argmax(np.abs(xe)))]
        failure = (te, f"state {label!r} reached the bound |x| = {bound:g}",
                   None)
    elif failure is None and sol.status != 0:
        failure = (last[0], f"the solver stopped: {sol.message}", None)
    return sol.t, sol.y, failure, []


def simulate(sys, T, X0=0.0, U=0.0, *, params=None, method="LSODA",
             rtol=1e-6, atol=1e-8, max_step=np.inf, bound=None,
             blas_threads=1, ignore_errors=False, transpose=False, return_states=False,
             squeeze=None):
    """Simulate a python-control system, each block once per derivative call.

    A faster `control.input_output_response` for continuous-time systems:
    the blocks of an interconnection are put in dependency order once, and
    each derivative call evaluates every block's output and right-hand side
    once, instead of iterating over the whole diagram. Blocks are taken to
    be functions of ``(t, x, u)`` and their parameters, as python-control's
    iteration also takes them: a source (no states, no inputs) is evaluated
    once per time, and a block with a ``fast_law`` that the solver's
    Jacobian column did not move reuses its result.

    A block has direct feedthrough when its output depends on its input:
    from ``D != 0`` for a `StateSpace` block, from its attribute
    ``direct_feedthrough`` (bool) if it has one, otherwise by probing its
    output at a few random points. Blocks without feedthrough (states only,
    like the plants) break the cycles of a feedback loop.

    Two optional block attributes make a block cheaper to evaluate; the
    step, filter and plant blocks of avscctl have both:

    * ``fast_law(t, x, u, params) -> (y, dx)``: the block's output and
      state derivative at one point, from lists of floats, equal to its
      output and update functions (``u`` None: the output only, asked of a
      block without feedthrough). Called once per block and derivative
      call instead of the two functions on ndarrays. Its results may be
      kept and reused (see above), so it must return new lists each call
      and must not change its arguments.
    * ``vectorized_output = True``: the output function takes columns of
      points (``t`` of shape (N,), ``x`` (nstates, N), ``u`` (ninputs, N))
      and returns (noutputs, N); the outputs at the N time points are then
      one call.

    Parameters
    ----------
    sys : control.NonlinearIOSystem
        An `InterconnectedSystem` (as from `avscctl.closed_loop`), or a
        single system (`NonlinearIOSystem`, `StateSpace`); continuous time.
    T : array_like, shape (N,)
        Strictly increasing time points, at least 2: the times of the
        response and of the samples of `U`.
    X0 : float or array_like, shape (nstates,)
        Initial state; a scalar is used for every state.
    U : float or array_like, shape (ninputs,) or (ninputs, N)
        External inputs: constant, or sampled at `T` and linearly
        interpolated between samples, as by `input_output_response`.
    params : dict, optional
        Parameter values, overriding those of the system and its blocks
        (python-control semantics), applied once before the solve.
    method : str or scipy.integrate.OdeSolver subclass
        `scipy.integrate.solve_ivp` method; the default LSODA switches to
        a stiff method when needed. LSODA is driven from one time point to
        the next through `scipy.integrate.ode` (the same ODEPACK solver and
        error control as ``solve_ivp(method="LSODA")``, without its Python
        work per step; the two agree to the tolerance, not bit for bit),
        and by `solve_ivp` when `bound` is given (for the crossing time);
        the other methods by `solve_ivp`. Where LSODA
        stops (for example on repeated convergence failures in a chattering
        loop) it starts afresh once from the last time point reached; a
        second stop before the next point is a `SimulationError`. No
        method evaluates the system beyond ``T[-1]``.
    rtol : float
        Relative tolerance, at least 100 machine epsilons (2.2e-14).
    atol : float or array_like, shape (nstates,)
        Absolute tolerance, > 0.
    max_step : float
        Largest solver step, > 0 (``inf``: no limit).
    bound : float, optional
        Stop when a state leaves ``|x| <= bound`` (a diverging loop).
    blas_threads : int or None
        Threads of the BLAS library (the implicit solvers' linear algebra)
        during the solve, >= 1; None leaves them as they are. One is the
        fastest for the loops here (up to a few hundred states) and keeps
        parallel sweeps from oversubscribing the cores.
    ignore_errors : bool
        Return the partial response with ``success=False`` instead of
        raising `SimulationError`.
    transpose, return_states, squeeze
        As in `input_output_response`.

    Returns
    -------
    control.TimeResponseData
        Time, outputs, states and inputs with the signal names of `sys`, as
        from `input_output_response`; ``.plot()`` and ``.to_pandas()`` work.
        Its ``solver_restarts`` holds the times from which LSODA started
        afresh after stopping (see `method`; usually empty).

    Raises
    ------
    SimulationError
        If the solver fails, a state or output becomes NaN or infinite, or
        a state leaves `bound`. The message gives the time and, when found,
        the block and signal; ``err.response`` holds the response up to the
        last finite point.
    ValueError
        If the blocks form an algebraic loop (naming them), or an argument
        is out of range: `T` not strictly increasing, `X0` of the wrong
        length or not finite, a tolerance not > 0.
    TypeError
        If `sys` is not a python-control I/O system, or an argument has the
        wrong type.

    Examples
    --------
    >>> import control as ct
    >>> lag = ct.nlsys(lambda t, x, u, p: -x + u, None, inputs=1, states=1,
    ...                name="lag")
    >>> resp = simulate(lag, np.linspace(0, 5, 11), X0=0.0, U=1.0)
    >>> round(float(resp.states[0, -1]), 4)      # 1 - exp(-5)
    0.9933
    >>> resp.success
    True
    """
    if isinstance(sys, ct.TransferFunction):
        raise TypeError("sys must be an I/O system; convert a transfer "
                        "function with control.ss")
    if not isinstance(sys, ct.NonlinearIOSystem):
        raise TypeError(f"sys must be a python-control I/O system, "
                        f"got {sys!r}")
    if sys.isdtime(strict=True):
        raise ValueError(f"sys must be continuous-time, got dt = {sys.dt}")
    if params is not None and not isinstance(params, Mapping):
        raise TypeError(f"params must be a dict, got {params!r}")
    T = _time_points(T)
    U = _input_array(U, _n_inputs(sys, U, T.size), T)
    input_labels = (sys.input_labels if sys.ninputs is not None
                    else [f"u[{i}]" for i in range(U.shape[0])])
    X0 = _checks.vector("X0", X0, length=sys.nstates)
    rtol, atol, max_step, bound = _check_options(method, rtol, atol,
                                                 max_step, bound, sys.nstates)
    if blas_threads is not None:
        blas_threads = _checks.count("blas_threads", blas_threads, minimum=1)
    if bound is not None and np.any(np.abs(X0) > bound):
        raise ValueError(f"X0 must lie within the bound |x| <= {bound:g}")

    sys._update_params(params)
    plan = _Plan(sys, U.shape[0])
    ufun = _input_function(T, U)
    if sys.nstates:
        with _blas_threads(blas_threads):
            t, X, failure, restarts = _integrate(
                plan, T, X0, ufun, sys.state_labels, bound, method=method,
                rtol=rtol, atol=atol, max_step=max_step)
    else:
        t, X, failure, restarts = T, np.zeros((0, T.size)), None, []
    Ut = _interpolate(T, U, t)

    # Outputs where the states are finite; then keep the points where the
    # outputs are finite too (and the initial point in any case)
    finite = np.all(np.isfinite(X), axis=0)
    n = t.size if finite.all() else max(int(np.argmin(finite)), 1)
    Y = plan.outputs(t[:n], X[:, :n], Ut[:, :n])
    finite[:n] &= np.all(np.isfinite(Y), axis=0)
    finite[n:] = False
    n_ok = t.size if finite.all() else int(np.argmin(finite))
    if n_ok < t.size and (failure is None or failure[0] > t[n_ok]):
        failure = (t[n_ok], None, (t[n_ok], X[:, n_ok]))
    n = max(n_ok, 1)

    if failure is None:
        message = None
    else:
        time, reason, point = failure
        if reason is None:
            found = plan.diagnose(*point, ufun(point[0]))
            reason = ("a state or output is not finite" if found is None
                      else f"block {found[0]!r}: {found[1]} is not finite")
        message = f"simulation of {sys.name!r} failed at t = {time:.6g}: " \
                  f"{reason}"
    response = ct.TimeResponseData(
        t[:n], Y[:, :n], X[:, :n] if sys.nstates else None, Ut[:, :n],
        params=params, issiso=sys.issiso(), output_labels=sys.output_labels,
        input_labels=input_labels, state_labels=sys.state_labels,
        sysname=sys.name, title="Input/output response for " + sys.name,
        transpose=transpose, return_x=return_states, squeeze=squeeze,
        success=failure is None, message=message)
    response.solver_restarts = tuple(float(r) for r in restarts)
    if failure is not None and not ignore_errors:
        raise SimulationError(message, response, failure[0])
    return response


# The package exports the function under this module's name, so the
# exception is also reachable as ``avscctl.simulate.SimulationError``.
simulate.SimulationError = SimulationError

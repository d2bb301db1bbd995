"""The Python plan of a simulation: each block evaluated once per call.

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

import operator
import warnings

import control as ct
import numpy as np

__all__ = ["Plan", "AlgebraicLoopError"]

class AlgebraicLoopError(RuntimeError, ValueError):
    """Blocks whose outputs depend on each other's at the same instant.

    A `RuntimeError` as python-control raises for an algebraic loop (and a
    `ValueError`, as avscctl raised before).
    """


def _has_feedthrough(blk):
    """Whether the output of `blk` depends on its input: True, False, or
    None when it cannot be known (then taken as True: never guessed).

    Known from the block's own data: a declared ``direct_feedthrough``
    (every avscctl block), no inputs, ``D != 0`` of a `StateSpace`, no
    output function (python-control's outputs are the states then); or
    read exactly from the output function traced on CasADi symbols (does
    the expression depend on u?).
    """
    flag = getattr(blk, "direct_feedthrough", None)
    if flag is not None:
        return bool(flag)
    if blk.ninputs == 0:
        return False
    if isinstance(blk, ct.StateSpace):
        return bool(np.any(blk.D != 0))
    if type(blk) is ct.NonlinearIOSystem and blk.outfcn is None:
        return False
    return _traced_feedthrough(blk)


def _traced_feedthrough(blk):
    # the output expression's dependence on u, or None if it does not trace
    if type(blk) is not ct.NonlinearIOSystem or None in (
            blk.nstates, blk.ninputs, blk.noutputs):
        return None
    try:
        import casadi as ca

        from ..namespaces import casadi_tracing
        from .compiled import _to_column
    except ImportError:
        return None
    t = ca.SX.sym("t")
    x, u = ca.SX.sym("x", blk.nstates), ca.SX.sym("u", blk.ninputs)
    try:
        with casadi_tracing(), warnings.catch_warnings(), \
                np.errstate(all="ignore"):
            warnings.simplefilter("ignore")
            y = _to_column(ca, blk.outfcn(t, x, u, blk._current_params),
                           blk.noutputs, "output")
        return bool(ca.depends_on(y, u))
    except Exception:            # a Python branch on a signal, numbers only
        return None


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


class Plan:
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
        if isinstance(sys, ct.InterconnectedSystem):
            subsystems = list(sys.syslist)
            index = {i: name for name, i in sys.syslist_index.items()}
            names = [index.get(i, s.name) for i, s in enumerate(subsystems)]
            sizes = [(s.nstates, s.ninputs, s.noutputs) for s in subsystems]
            known = [_has_feedthrough(s) for s in subsystems]
            # unknown: taken to have feedthrough (a loop is refused, never
            # solved with a stale input)
            feedthrough = [True if f is None else f for f in known]
            self.assumed = {names[b] for b, f in enumerate(known)
                            if f is None}
            connect, inmap = sys.connect_map, sys.input_map
            outmap = sys.output_map
        else:
            # One block: external inputs feed it, its outputs are the
            # system's; nothing to order.
            self.assumed = set()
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
        order = _evaluation_order(deps, names, self.assumed)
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


def _evaluation_order(deps, names, assumed=()):
    """Blocks ordered so that each follows the blocks in ``deps[b]``.

    Raises
    ------
    AlgebraicLoopError
        If the dependencies have a cycle (an algebraic loop); the message
        names the blocks, and those whose feedthrough was not known.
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
            unknown = [names[c] for c in cycle if names[c] in assumed]
            hint = (f"; {', '.join(map(repr, unknown))} cannot be read "
                    f"(its output function does not run on CasADi symbols)"
                    f" and is taken to have feedthrough: set "
                    f"direct_feedthrough = False on a block whose output "
                    f"depends on its state only" if unknown else
                    "; break the loop with a block whose output depends on "
                    "its state only, or set direct_feedthrough = False on "
                    "a block without feedthrough")
            raise AlgebraicLoopError(
                f"algebraic loop through blocks {loop}: each block's output "
                f"depends on its input{hint}")
    return order

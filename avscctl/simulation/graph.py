"""The schedule of a block diagram, built once, and the one walk over it.

A diagram (an `InterconnectedSystem`, one system alone, or a list of blocks
wired by signal names, as a design's controller) becomes a `Schedule`:

- signals in one list ``[block outputs | external inputs | 0]``, the last
  slot a constant 0 for unconnected inputs; each block's input gathered
  from it by index (through a small matrix where an input sums or scales
  signals);
- an order in which every block with direct feedthrough follows the blocks
  that feed it; a block without feedthrough needs nothing and breaks every
  cycle through it;
- the two passes, as `steps`: in order, each block's output (and its
  derivative where it has feedthrough), then the derivatives of the blocks
  without feedthrough, whose inputs are ready only then.

`walk` evaluates a schedule at one point on any math: the Python plan
(floats and numpy, `avscctl.simulation.plan`), the CasADi trace of the
compiled path (`avscctl.simulation.compiled`), the sampled controller and
the C export (`avscctl.controllers.sampled`) and a loop's initial state
(`avscctl.loop`) are walks with their own evaluation of one block. The
Python plan's derivative turns the same `steps` into a list of prepared
calls, once, for speed.
"""

import warnings

import control as ct
import numpy as np

__all__ = ["Schedule", "Slot", "walk", "wiring_by_name", "AlgebraicLoopError",
           "BOTH",
           "OUTPUT", "DERIVATIVE", "has_feedthrough", "to_column"]

#: Phases of a step: output and derivative (a block with feedthrough, or a
#: block without states), output alone (a block without feedthrough, in
#: the ordered pass), derivative alone (its second pass).
BOTH, OUTPUT, DERIVATIVE = "both", "output", "derivative"


class AlgebraicLoopError(RuntimeError, ValueError):
    """Blocks whose outputs depend on each other's at the same instant.

    A `RuntimeError` as python-control raises for an algebraic loop (and a
    `ValueError`, as avscctl raised before).
    """


def has_feedthrough(blk):
    """Whether the output of `blk` depends on its input: True, False, or
    None when it cannot be known (then taken as True: never guessed).

    Known from the block's own data: a declared ``direct_feedthrough``
    (every avscctl block), no inputs, ``D != 0`` of a `StateSpace`, no
    output function (python-control's outputs are the states then); or
    read exactly from the output function traced on CasADi symbols (does
    the expression depend on u?).

    Parameters
    ----------
    blk : control.InputOutputSystem

    Returns
    -------
    bool or None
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


def to_column(ca, value, size, what):
    """A block function's result as a CasADi ``SX`` column of `size`.

    Parameters
    ----------
    ca : module
        `casadi`.
    value : casadi.SX or sequence
        What the function returned.
    size : int
        The number of values it must have.
    what : str
        Its name in the message ("output", "derivative").

    Returns
    -------
    casadi.SX
        A column.

    Raises
    ------
    ValueError
        If it has another number of values.
    """
    if isinstance(value, ca.SX):
        col = ca.vec(value)
    else:
        items = np.ravel(np.asarray(value, dtype=object)).tolist()
        col = ca.vertcat(*[ca.SX(v) for v in items]) if items else ca.SX(0, 1)
    if col.numel() != size:
        raise ValueError(f"its {what} has {col.numel()} values, not {size}")
    return col


def call_on_symbols(fn, t, x, u, params):
    """A python-control block function ``fn(t, x, u, params)`` on CasADi
    symbols: on ``SX`` columns (numpy's functions, ``np.clip`` and
    ``np.where`` included, work on them), else on numpy arrays of scalar
    symbols, where numpy's array idioms work (``a, b = x``, row-major
    ``x.reshape(n, n)``, ``np.concatenate``) but comparisons of whole
    arrays do not. The first attempt's error is raised if both fail.

    Parameters
    ----------
    fn : callable
    t : casadi.SX
    x, u : casadi.SX
        Columns.
    params : dict

    Returns
    -------
    object
        What `fn` returned.
    """
    try:
        return fn(t, x, u, params)
    except Exception as first:           # noqa: BLE001 (any trace error)
        try:
            return fn(t, _scalars(x), _scalars(u), params)
        except Exception:                # noqa: BLE001
            raise first from None


def _scalars(col):
    # a column of symbols as a numpy array of scalar symbols (None: none)
    if col is None:
        return None
    out = np.empty(col.numel(), dtype=object)
    for i in range(col.numel()):
        out[i] = col[i]
    return out


def _traced_feedthrough(blk):
    # the output expression's dependence on u, or None if it does not trace
    if type(blk) is not ct.NonlinearIOSystem or None in (
            blk.nstates, blk.ninputs, blk.noutputs):
        return None
    try:
        import casadi as ca

        from ..namespaces import casadi_tracing
    except ImportError:
        return None
    from .. import _pycontrol
    t = ca.SX.sym("t")
    x, u = ca.SX.sym("x", blk.nstates), ca.SX.sym("u", blk.ninputs)
    try:
        with casadi_tracing(), warnings.catch_warnings(), \
                np.errstate(all="ignore"):
            warnings.simplefilter("ignore")
            y = to_column(ca, call_on_symbols(
                blk.outfcn, t, x, u, _pycontrol.params_of(blk)),
                blk.noutputs, "output")
        return bool(ca.depends_on(y, u))
    except Exception:            # a Python branch on a signal, numbers only
        return None


class Slot:
    """One block of a schedule: the system and where its signals live.

    Attributes
    ----------
    sys : control.InputOutputSystem
    name : str
    index : int
        Its place in `Schedule.blocks`.
    xs, us, ys : slice
        Its states in the diagram's state vector, its inputs among all
        block inputs, its outputs among the signals.
    sel : ndarray of int
        Signals its input is gathered from.
    gain : ndarray or None
        Matrix applied to them (None: each input copies one signal).
    feedthrough : bool
    """

    __slots__ = ("sys", "name", "index", "xs", "us", "ys", "sel", "gain",
                 "feedthrough")

    @property
    def nstates(self):
        return self.xs.stop - self.xs.start

    @property
    def noutputs(self):
        return self.ys.stop - self.ys.start

    def gather(self, signals):
        """The block's input from `signals` (last axis: signals), numpy."""
        u = signals[..., self.sel]
        return u if self.gain is None else u @ self.gain.T


class Schedule:
    """The evaluation order and index arrays of one diagram.

    Build with `from_system` or `from_blocks`.

    Attributes
    ----------
    blocks : list of Slot
        In the diagram's order (its state vector's).
    order : list of Slot
        Each block with feedthrough after the blocks that feed it.
    steps : list of (Slot, str)
        The two passes: ``(slot, BOTH or OUTPUT)`` in `order`, then
        ``(slot, DERIVATIVE)`` for each block without feedthrough that has
        states.
    dynamic : list of Slot
        The blocks with states.
    reach : dict
        Slot index -> the states its output depends on (through the blocks
        with feedthrough that feed it).
    nstates, n_out, n_ext, n_in, n_signals : int
        States; block outputs; external inputs; block inputs; signals.
    ext : slice
        The external inputs among the signals.
    output_matrix : ndarray
        System outputs from ``[block outputs | block inputs]``.
    inputs : list of str
        External input names (`from_blocks`; python-control's labels for a
        system).
    assumed : set of str
        Blocks whose feedthrough could not be read (taken as True).
    """

    def __init__(self, subsystems, names, feedthrough, source, output_matrix,
                 inputs, assumed=()):
        n_in = source.shape[0]
        n_out = sum(s.noutputs for s in subsystems)
        n_ext = source.shape[1] - n_out - 1
        self.n_in, self.n_out, self.n_ext = n_in, n_out, n_ext
        self.ext = slice(n_out, n_out + n_ext)
        self.n_signals = n_out + n_ext + 1
        self.output_matrix = output_matrix
        self.inputs = list(inputs)
        self.assumed = set(assumed)
        blocks, producer = [], np.empty(n_out, dtype=int)
        ns = ni = no = 0
        for b, sub in enumerate(subsystems):
            slot = Slot()
            nx, nu, ny = _sizes(sub, source, ni)
            slot.sys, slot.name, slot.index = sub, names[b], b
            slot.feedthrough = feedthrough[b]
            slot.xs, slot.us = slice(ns, ns + nx), slice(ni, ni + nu)
            slot.ys = slice(no, no + ny)
            producer[slot.ys] = b
            slot.sel, slot.gain = _selection(source[slot.us],
                                             zero_slot=source.shape[1] - 1)
            ns, ni, no = ns + nx, ni + nu, no + ny
            blocks.append(slot)
        self.nstates, self.blocks = ns, blocks
        self.dynamic = [s for s in blocks if s.nstates]
        deps = []
        for slot in blocks:
            cols = np.flatnonzero(np.any(source[slot.us, :n_out] != 0,
                                         axis=0))
            deps.append(set(producer[cols].tolist()) if slot.feedthrough
                        else set())
        order = _evaluation_order(deps, names, self.assumed)
        self.order = [blocks[b] for b in order]
        self.reach = {}
        for b in order:
            self.reach[b] = set(range(blocks[b].xs.start,
                                      blocks[b].xs.stop)).union(
                *(self.reach[d] for d in deps[b]))
        self.steps = ([(s, BOTH if s.feedthrough else OUTPUT)
                       for s in self.order]
                      + [(s, DERIVATIVE) for s in self.dynamic
                         if not s.feedthrough])

    @classmethod
    def from_system(cls, sys, ninputs):
        """The schedule of a python-control system.

        Parameters
        ----------
        sys : control.InputOutputSystem
            An `InterconnectedSystem` (its blocks and connection maps), or
            any other system as a diagram of one block.
        ninputs : int
            Number of external inputs (given: ``sys.ninputs`` may be None).
        """
        from .. import _pycontrol
        if isinstance(sys, ct.InterconnectedSystem):
            subsystems = list(sys.syslist)
            names = _pycontrol.block_names(sys)
            known = [has_feedthrough(s) for s in subsystems]
            # unknown: taken to have feedthrough (a loop is refused, never
            # solved with a stale input)
            feedthrough = [True if f is None else f for f in known]
            assumed = {names[b] for b, f in enumerate(known) if f is None}
            connect, inmap, outmap = _pycontrol.connection_maps(sys)
            inputs = list(sys.input_labels)
        else:
            subsystems, names, assumed = [sys], [sys.name], set()
            no = sys.noutputs
            feedthrough = [True]
            connect, inmap = np.zeros((ninputs, no)), np.eye(ninputs)
            outmap = np.hstack([np.eye(no), np.zeros((no, ninputs))])
            inputs = (list(sys.input_labels) if sys.ninputs == ninputs
                      else [f"u[{i}]" for i in range(ninputs)])
        source = np.hstack([connect, inmap,
                            np.zeros((connect.shape[0], 1))])
        return cls(subsystems, names, feedthrough, source, outmap, inputs,
                   assumed)

    @classmethod
    def from_blocks(cls, blocks):
        """The schedule of blocks wired by signal names.

        An input named as another block's output reads it; every other
        input is external (in the order first met). The system outputs are
        the block outputs.

        Parameters
        ----------
        blocks : sequence of control.InputOutputSystem
            Blocks with unique output names.

        Raises
        ------
        ValueError
            If two blocks give a signal of the same name.
        """
        seen = {}
        for blk in blocks:
            for sig in blk.output_labels:
                if sig in seen:
                    raise ValueError(f"signal {sig!r} is an output of two "
                                     f"blocks: {seen[sig]} and {blk.name}")
                seen[sig] = blk.name
        external = list(dict.fromkeys(
            sig for blk in blocks for sig in blk.input_labels
            if sig not in seen))
        outputs = [sig for blk in blocks for sig in blk.output_labels]
        connect, inmap, outmap = wiring_by_name(blocks, external, outputs)
        source = np.hstack([connect, inmap, np.zeros((connect.shape[0], 1))])
        known = [has_feedthrough(blk) for blk in blocks]
        feedthrough = [True if f is None else f for f in known]
        names = [blk.name for blk in blocks]
        return cls(list(blocks), names, feedthrough, source, outmap,
                   external, {names[b] for b, f in enumerate(known)
                              if f is None})


def wiring_by_name(blocks, inputs, outputs):
    """The connection maps of blocks wired by signal name.

    Each block input reads the first block output of its name, else the
    external input of its name; each output is the block output of its
    name, else the first block input of that name (the maps of
    `control.interconnect` on the same names: ``tests/test_pycontrol_
    boundary.py``).

    Parameters
    ----------
    blocks : sequence of control.InputOutputSystem
    inputs, outputs : list of str
        External input and output names.

    Returns
    -------
    connect, inmap, outmap : ndarray
        Block inputs from block outputs, block inputs from external
        inputs, outputs from ``[block outputs | block inputs]``.

    Raises
    ------
    ValueError
        If an output names no signal of the blocks.
    """
    in_labels = [s for blk in blocks for s in blk.input_labels]
    out_labels = [s for blk in blocks for s in blk.output_labels]
    produced = {}
    for j, sig in enumerate(out_labels):
        produced.setdefault(sig, j)
    external = {sig: k for k, sig in enumerate(inputs)}
    connect = np.zeros((len(in_labels), len(out_labels)))
    inmap = np.zeros((len(in_labels), len(inputs)))
    for i, sig in enumerate(in_labels):
        if sig in produced:
            connect[i, produced[sig]] = 1.0
        elif sig in external:
            inmap[i, external[sig]] = 1.0
    outmap = np.zeros((len(outputs), len(out_labels) + len(in_labels)))
    for r, sig in enumerate(outputs):
        if sig in produced:
            outmap[r, produced[sig]] = 1.0
        elif sig in in_labels:
            outmap[r, len(out_labels) + in_labels.index(sig)] = 1.0
        else:
            raise ValueError(f"no block has a signal named {sig!r} for the "
                             f"loop's outputs")
    return connect, inmap, outmap


def walk(schedule, t, states, signals, evaluate, gather, derivatives=True):
    """Evaluate a diagram at one point: its blocks in the schedule's steps.

    The one evaluation order of every evaluator of a diagram. Its math is
    the caller's: `evaluate` computes one block, `gather` reads one block's
    input, on floats, numpy columns or CasADi symbols.

    Parameters
    ----------
    schedule : Schedule
    t : scalar
        Time (a float, or a symbol).
    states : sequence
        Per block, in ``schedule.blocks`` order, its state.
    signals : list
        ``[block outputs | external inputs | 0]`` with the external inputs
        and the 0 set; the block outputs are written in place.
    evaluate : callable
        ``evaluate(slot, t, x, u) -> (y, dx)``, `y` a sequence of
        ``slot.noutputs`` values; ``u is None`` asks for the output of a
        block without feedthrough (``dx`` then unused).
    gather : callable
        ``gather(slot, signals) -> u``.
    derivatives : bool
        False: the ordered pass only (the outputs; derivatives of blocks
        without feedthrough are not computed).

    Returns
    -------
    inputs, derivs : list
        Per block, its input and its derivative (None where not computed).
    """
    inputs = [None] * len(schedule.blocks)
    derivs = [None] * len(schedule.blocks)
    for slot, phase in schedule.steps:
        i = slot.index
        if phase == OUTPUT:
            y, _ = evaluate(slot, t, states[i], None)
            signals[slot.ys] = y
        elif phase == BOTH:
            u = inputs[i] = gather(slot, signals)
            y, derivs[i] = evaluate(slot, t, states[i], u)
            signals[slot.ys] = y
        elif derivatives:
            u = inputs[i] = gather(slot, signals)
            derivs[i] = evaluate(slot, t, states[i], u)[1]
    return inputs, derivs


def _sizes(sub, source, ni):
    # states, inputs, outputs of a block (inputs as the source rows it has)
    nu = sub.ninputs if sub.ninputs is not None else source.shape[0] - ni
    return sub.nstates, nu, sub.noutputs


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

"""Closed loops: reference, controller blocks and plant wired by signal name."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import control as ct
import numpy as np
from numpy.typing import ArrayLike

from . import _checks
from .controllers.observed import ObservedDesign
from .controllers.protocol import LoopDesign, rename_inputs
from .coverage import network_boxes
from .simulation.envelope import Envelope, design_envelope
from .simulation.graph import wiring_by_name

__all__ = ["ClosedLoop", "closed_loop", "initial_state"]


class ClosedLoop(ct.InterconnectedSystem):
    """A closed loop: reference, controller blocks and plant wired by
    signal name (built by `closed_loop`).

    A python-control `InterconnectedSystem` (every python-control function
    takes it) that keeps what it was built from.

    Parameters
    ----------
    blocks : list of control.InputOutputSystem
        Reference, controller blocks, plant.
    inputs, outputs : list of str
        The loop's external inputs (block inputs no block produces) and its
        outputs (block outputs, or block inputs, by name).
    name : str
    design : LoopDesign
        The design, adapted to the plant (`LoopDesign.for_plant`).
    plant, reference : control.InputOutputSystem
    measured_names : dict, optional
        The loop signal of each controller-side ``x[i]`` (empty: the same
        names).
    sampled_plan : optional
        The sampled controller's composition (`closed_loop(..., dt=)`), or
        None.

    Attributes
    ----------
    design, plant, reference, measured_names, sampled_plan
    envelope : Envelope or None
        The compact set its runs are judged against (`simulate`'s
        ``bound``).
    """

    def __init__(self, blocks, *, inputs, outputs, name, design, plant,
                 reference, measured_names=None, sampled_plan=None):
        super().__init__(blocks, inputs=list(inputs), outputs=list(outputs),
                         name=name)
        connect, inmap, outmap = wiring_by_name(self.syslist, list(inputs),
                                         list(outputs))
        self.set_connect_map(connect)
        self.set_input_map(inmap)
        self.set_output_map(outmap)
        self.design, self.plant, self.reference = design, plant, reference
        self.measured_names = dict(measured_names or {})
        self.sampled_plan = sampled_plan
        self.envelope = None


def _check_wiring(blocks):
    produced, owners, params = {}, {}, {}
    for blk in blocks:
        if blk.name in owners:
            raise ValueError(f"two blocks are named {blk.name!r}")
        owners[blk.name] = blk
        for sig in blk.output_labels:
            produced.setdefault(sig, blk.name)
        for key in blk.params:
            if key in params:
                raise ValueError(
                    f"parameter {key!r} is defined by blocks {params[key]!r} "
                    f"and {blk.name!r}: prefix parameter names by block")
            params[key] = blk.name
    unconnected = []
    for blk in blocks:
        for sig in blk.input_labels:
            if sig not in produced:
                unconnected.append((blk.name, sig))
    return unconnected


def closed_loop(plant: ct.NonlinearIOSystem, design: LoopDesign,
                reference: ct.NonlinearIOSystem, *,
                measured: Sequence[str] | None = None,
                observer: ct.NonlinearIOSystem | None = None,
                dt: float | None = None,
                envelope: Envelope | Mapping | bool | None = None,
                name: str = "loop") -> ClosedLoop:
    """Wire reference, controller and plant into one python-control system.

    Parameters
    ----------
    plant : control.NonlinearIOSystem
        Input ``u``, outputs ``x[0]..x[n-1]`` (as from `avscctl.plants`).
    design : LoopDesign
        An `AVSCDesign`, `ShaftDesign` or baseline controller.
    reference : control.NonlinearIOSystem
        A source of ``yd[0]..yd[r]`` (`avscctl.reference`), with ``r`` at
        least the highest derivative the design uses.
    measured : sequence of str, optional
        The plant outputs the design controls as ``x_1..x_n`` (its order),
        for a plant with more states than the design: actuator or sensor
        dynamics, which the design does not model. Default the plant's
        ``measured`` attribute, else ``x[0]..x[n-1]``.
    dt : float, optional
        Sample the controller with this period: the design's blocks become
        one `avscctl.simulation.SampledBlock` named ``controller``, stepped
        at ``t0 + k dt`` (filters exact, adaptation by Euler:
        `avscctl.controllers.sampled`) with its outputs held; the plant
        stays continuous. Default: the controller in continuous time.
    envelope : Envelope, dict, False or None
        The compact set the design assumes: a run of the loop that leaves
        it fails (`avscctl.simulate`'s ``bound``). None (the default): each
        network input's grid widened ``DEFAULT_MARGIN`` (10) times its
        reach (`avscctl.simulation.envelope.design_envelope`; none for a
        design without networks). A dict of loop signals to ``b`` or
        ``(low, high)`` (an `Envelope`) adds bounds to it, on the plant's
        states or ``u`` for example; False: no bound.
    observer : control.NonlinearIOSystem, optional
        Output feedback: an observer of the measured output and its
        derivatives (`avscctl.observers.high_gain_observer`,
        `levant_differentiator`) whose first n outputs the design reads as
        its ``x[0] .. x[n-1]``; `measured` then names the one plant output
        it reads (default: the observer's input name). The design is for
        the chain ``y, y', .., y^(n-1)`` (`controllers.observed`); the
        observer's estimates and states are loop outputs, and it is part
        of the sampled controller and its C (``dt=``).
    name : str
        Name of the closed loop.

    Returns
    -------
    ClosedLoop
        A `control.InterconnectedSystem`. Inputs: the reference's inputs
        (``r`` of `reference.setpoint`) and plant inputs other than ``u``
        (disturbances); outputs: those of ``design.loop_outputs(plant)``.
        Attributes ``design``, ``plant`` and ``reference`` keep the parts,
        ``measured_names`` maps the design's ``x[i]`` to the plant outputs
        it reads (empty without `measured`),
        ``envelope`` is the compact set (an `Envelope` or None).

    Raises
    ------
    ValueError
        If the plant order differs from the design's (without `measured`),
        a measured output is missing, a block input has no source, or two
        blocks share a parameter name.

    See Also
    --------
    initial_state : the matching initial state, filters at ``alpha_i(0)``.
    """
    if not isinstance(design, LoopDesign):
        raise TypeError("design must be an AVSCDesign, ShaftDesign or "
                        f"baseline (a LoopDesign), got {design!r}")
    for what, sys in (("plant", plant), ("reference", reference)):
        if not isinstance(sys, ct.InputOutputSystem):
            raise TypeError(f"{what} must be a python-control system, "
                            f"got {sys!r}")
    if observer is not None:
        design = _observed(design, observer, measured)
        measured = None                  # the observer reads it
    else:
        measured = measured if measured is not None else getattr(
            plant, "measured", None)
        if measured is not None:
            measured = _measured(plant, measured, design)
    design.check_plant(plant, measured)
    design = design.for_plant(plant)
    sampled_plan = None
    if dt is None:
        controller = design.blocks()
    else:
        sampled_plan, block = _sampled_controller(design, dt)
        controller = [block]
    if measured is not None:
        rename_inputs(controller, {f"x[{i}]": sig
                                    for i, sig in enumerate(measured)})
    blocks = [reference, *controller, plant]
    unconnected = _check_wiring(blocks)
    # Plant inputs other than u (disturbances) and reference inputs (a
    # setpoint) become the loop's inputs; anything else is a wiring error.
    outer = (plant.name, reference.name)
    external = list(dict.fromkeys(sig for blk, sig in unconnected
                                  if blk in outer))
    missing = [(blk, sig) for blk, sig in unconnected if blk not in outer]
    if missing:
        hint = ""
        if any(sig.startswith("yd[") for _, sig in missing):
            hint = " (give the reference a higher order)"
        raise ValueError(
            "no block produces "
            + ", ".join(f"{sig} (needed by {blk})" for blk, sig in missing)
            + hint)
    renamed = {} if measured is None else {f"x[{i}]": sig for i, sig in
                                            enumerate(measured)}
    if isinstance(design, ObservedDesign):
        renamed = design.renames()
    # the plant's outputs, then the controller's signals under loop names
    names = design.loop_outputs(plant)
    own = list(plant.output_labels)
    rest = (names[len(own):] if names[:len(own)] == own
            else [s for s in names if s not in own])
    outputs = list(dict.fromkeys(own + [renamed.get(s, s) for s in rest]))
    loop = ClosedLoop(blocks, inputs=external, outputs=outputs, name=name,
                      design=design, plant=plant, reference=reference,
                      measured_names=renamed, sampled_plan=sampled_plan)
    loop.envelope = _loop_envelope(loop, envelope)
    if loop.envelope is not None:
        loop.envelope.resolve(loop)           # every name a loop signal
    return loop


def _loop_envelope(loop, given):
    """The design's envelope, with the bounds given added (or none)."""
    if given is False:
        return None
    if given is not None and not isinstance(given, (Envelope, Mapping)):
        raise TypeError(f"envelope must be an Envelope, a dict of signal "
                        f"bounds, False or None, got {given!r}")
    boxes = network_boxes(loop)
    if isinstance(loop.design, ObservedDesign):
        # the estimates are saturated and cannot leave: the measured output
        # they estimate is bounded as the first of them is
        first = loop.design.estimates[0]
        boxes += [(step, loop.design.measured, low, high)
                  for step, sig, low, high in list(boxes) if sig == first]
    own = design_envelope(boxes)
    if given is None:
        return own
    given = given if isinstance(given, Envelope) else Envelope(given)
    if own is None:
        return given
    return Envelope({**own.bounds, **given.bounds},
                    why={**own.why, **given.why})


def _observed(design, observer, measured):
    """The design on `observer`'s estimates (`ObservedDesign`)."""
    if measured is None:
        measured = list(observer.input_labels)
    if isinstance(measured, str) or len(list(measured)) != 1:
        raise ValueError(f"measured must name the one plant output the "
                         f"observer reads, e.g. ['y'], got {measured!r}")
    return ObservedDesign(design, observer, list(measured)[0])


def _measured(plant, measured, design):
    if isinstance(measured, str) or not all(
            isinstance(s, str) for s in measured):
        raise TypeError(f"measured must be a sequence of plant output names,"
                        f" got {measured!r}")
    measured = tuple(measured)
    if len(measured) != design.order:
        raise ValueError(f"measured names {len(measured)} output(s) "
                         f"{list(measured)} but the {design.kind} design is "
                         f"for order {design.order}: name one per step")
    missing = [s for s in measured if s not in plant.output_labels]
    if missing:
        raise ValueError(f"measured names {missing}, which plant "
                         f"{plant.name!r} does not output; its outputs are "
                         f"{plant.output_labels}")
    return measured


def _sampled_controller(design, dt):
    """The design's controller as one sampled block (ZOH on its outputs)."""
    from .controllers.sampled import controller_step
    from .simulation.sampled import SampledBlock
    plan = controller_step(design, dt)

    def law(t, x, u, p, m):
        outs, x_next, _ = plan.step(t, x, u, dt, p, m)
        return outs, x_next

    def start(t, x, u, p, m):
        # its blocks started at the first sample (a filter at its input),
        # and the held outputs that sample's
        n = len(plan.states)
        outs, _, started = plan.step(t, list(x[:n]), u, dt, p, m,
                                     settle_filters=True)
        return list(started) + list(outs)

    return plan, SampledBlock(dt=dt, inputs=plan.inputs,
                              outputs=plan.outputs, states=plan.states,
                              params=plan.params, name="controller", law=law,
                              start=start)


def initial_state(loop: ct.InterconnectedSystem, plant_x0: ArrayLike, *,
                  t0: float = 0.0) -> np.ndarray:
    """Initial state of a closed loop from the plant's initial state.

    Controller states from ``design.initial_values()`` (``psi_i(0)``; others
    such as integrators at zero), then every block that declares how it
    starts (`LawSystem.start`) started: an observer at the measured output
    (``xi_1(0) = y(0)``), each DSC filter at its input's initial value,
    ``omega_i(0) = alpha_i(0)`` of the started estimates and filters before
    it, walking the loop until no start changes a state.

    Parameters
    ----------
    loop : control.InterconnectedSystem
        From `closed_loop`.
    plant_x0 : array_like, shape (n,)
        Initial plant state.
    t0 : float
        Initial time.

    Returns
    -------
    ndarray, shape (loop.nstates,)
    """
    try:
        design, plant = loop.design, loop.plant
    except AttributeError:
        raise TypeError("loop must be a closed loop from "
                        "avscctl.closed_loop") from None
    if np.ndim(plant_x0) == 1 and np.size(plant_x0) != plant.nstates:
        raise ValueError(f"plant_x0 must have one value per plant state, "
                         f"{plant.nstates} ({', '.join(plant.state_labels)})"
                         f", got {np.size(plant_x0)}")
    x0 = _checks.vector("plant_x0", plant_x0, length=plant.nstates,
                        broadcast=False)
    index = loop.state_index
    X = np.zeros(loop.nstates)
    for j, label in enumerate(plant.state_labels):
        X[index[f"{plant.name}_{label}"]] = x0[j]
    # (a sampled loop's controller states are those of its one block)
    prefix = "controller_" if loop.sampled_plan is not None else ""
    for label, value in design.initial_values().items():
        X[index[prefix + label]] = value
    return _started(loop, X, t0)


def _started(loop, X, t0):
    """`X` with each block that declares how it starts (`LawSystem.start`:
    a DSC filter at its input, an observer at the measured output) set so
    at `t0`, in the loop's order, until no start changes a state (a filter
    reading an observer's estimate starts once the observer has)."""
    from .namespaces import FLOATS
    from .simulation.graph import Schedule, walk
    schedule = Schedule.from_system(loop, loop.ninputs)
    sig = np.zeros(schedule.n_signals)

    def evaluate(slot, t, xb, ub):
        # (a block without feedthrough gets its input in the second pass:
        # it starts there, after its output was read, so the blocks that
        # read it start on the next walk)
        sys = slot.sys
        start = getattr(sys, "start", None)
        if start is not None and ub is not None:
            xb = np.asarray(start(t, xb.tolist(), ub.tolist(), sys.params,
                                  FLOATS), dtype=float)
            X[slot.xs] = xb
        u = np.zeros(slot.us.stop - slot.us.start) if ub is None else ub
        return np.ravel(sys.output(t, xb, u)), None

    # each walk settles at least one more block of a chain of starts
    for _ in range(len(schedule.blocks) + 1):
        before = X.copy()
        walk(schedule, t0, [X[slot.xs] for slot in schedule.blocks], sig,
             evaluate, lambda slot, sig: slot.gather(sig))
        if np.array_equal(X, before, equal_nan=True):
            return X
    changed = [loop.state_labels[i] for i in np.flatnonzero(
        ~np.isclose(X, before, rtol=0, atol=0, equal_nan=True))]
    raise ValueError(f"the blocks' starts do not settle: after "
                     f"{len(schedule.blocks) + 1} walks of {loop.name!r} "
                     f"{', '.join(changed[:4])} still change (a start "
                     f"that depends on its own block's outputs)")

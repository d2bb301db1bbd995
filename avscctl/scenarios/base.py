"""Scenarios: a plant, a design and an experiment, as plain data.

A scenario is data in three parts, as a control engineer reads them: the
plant (factory name and parameters), the design (an `AVSCDesign`,
`ShaftDesign` or baseline) and the experiment (reference, initial state,
horizon). It builds the closed loop on demand, so any simulator can run it,
and `Scenario.run` runs it.
"""

from __future__ import annotations

import dataclasses
import functools
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import control as ct
import numpy as np

from .. import _checks, plants, reference
from ..coverage import check_coverage
from ..factory_refs import resolve
from ..controllers.protocol import LoopDesign
from ..loop import closed_loop, initial_state
from ..metrics import shaft_metrics, shaft_twists, signal, tracking_metrics
from ..plants.perturbations import Perturbation
from ..simulation import simulate

if TYPE_CHECKING:
    import pandas as pd             # on first use: a command starts sooner

__all__ = ["Scenario", "ScenarioResult", "PLANTS", "REFERENCES"]

#: Plant factories a scenario may name.
PLANTS: dict[str, Callable[..., ct.NonlinearIOSystem]] = {
    "cstr": plants.cstr, "third_order": plants.third_order,
    "shafting": plants.shafting}

#: Reference factories a scenario may name.
REFERENCES: dict[str, Callable[..., ct.NonlinearIOSystem]] = {
    "sinusoid": reference.sinusoid, "smooth_ramp": reference.smooth_ramp,
    "erlang_ramp": reference.erlang_ramp}


@dataclass(frozen=True)
class ScenarioResult:
    """The outcome of `Scenario.run`.

    Attributes
    ----------
    scenario : Scenario
    response : control.TimeResponseData
        All outputs of the closed loop (`avscctl.loop.loop_outputs`).
    metrics : dict
        `avscctl.metrics.tracking_metrics` plus ``n_networks``, ``n_nodes``,
        ``n_nn_inputs`` and ``cpu_seconds``.
    """

    scenario: Scenario
    response: ct.TimeResponseData
    metrics: dict

    def to_pandas(self) -> pd.DataFrame:
        """Trajectory as a `pandas.DataFrame` indexed by time."""
        import pandas as pd
        return pd.DataFrame(np.asarray(self.response.outputs).T,
                            index=pd.Index(self.response.time, name="time"),
                            columns=list(self.response.output_labels))


@dataclass(frozen=True)
class Scenario:
    """A plant, a design and an experiment.

    Parameters
    ----------
    name, description : str
    plant : str
        The plant factory: a key of `PLANTS`, or a user's factory as
        ``"package.module:function"`` or ``"path/file.py:function"``
        (`avscctl.factory_refs`).
    plant_params : dict
        Keyword arguments of the plant factory.
    design : AVSCDesign, ShaftDesign or a baseline
        Anything `avscctl.closed_loop` accepts.
    reference : str
        The reference factory: a key of `REFERENCES` or a user's factory,
        as for `plant`.
    reference_params : dict
        Keyword arguments of the reference factory.
    x0 : tuple of float
        Initial plant state.
    horizon : float
        Simulated time in seconds.
    transient : float
        Time after which tracking metrics are taken.
    n_points : int
        Number of reported time points.
    figures : str
        Thesis figure numbers this scenario reproduces.
    measured : tuple of str, optional
        The plant outputs the design reads as its ``x[0]..x[n-1]``
        (`avscctl.closed_loop`'s ``measured``): a design for a reduced
        model of a longer plant; with `observer`, the one output it reads.
    observer : dict, optional
        Output feedback: the observer the design reads its ``x[i]`` from
        (`avscctl.observers.observer_from`: ``{"type": "high_gain", "n":
        2, "epsilon": 0.02, ..}``); ``observer.<argument>`` keys override
        it.
    perturbations : tuple of Perturbation
        Wrappers of the plant (measurement noise, input saturation), applied
        in order; tracking errors are then those of the plant's true
        output, not of the measured one.
    rtol : float
        Relative tolerance of its runs (``atol = rtol / 100``): 1e-8 by
        default, where the control energy of the chattering CSTR loops is
        converged to 0.1 % (at 1e-6 CVODES is 14 % off on cstr-decoupled,
        LSODA 0.3 %).
    """

    name: str
    description: str
    plant: str
    design: LoopDesign
    reference: str
    x0: tuple
    horizon: float
    transient: float
    plant_params: dict = field(default_factory=dict)
    reference_params: dict = field(default_factory=dict)
    n_points: int = 2001
    figures: str = ""
    rtol: float = 1e-8
    perturbations: tuple = ()
    measured: tuple | None = None
    observer: dict | None = None

    def __post_init__(self):
        resolve(self.plant, PLANTS, "plant")
        resolve(self.reference, REFERENCES, "reference")
        if not isinstance(self.design, LoopDesign):
            raise TypeError(f"design must be an AVSCDesign, ShaftDesign or "
                            f"baseline, got {self.design!r}")
        horizon = _checks.positive("horizon", self.horizon)
        transient = _checks.positive("transient", self.transient,
                                     allow_zero=True)
        if transient >= horizon:
            raise ValueError(f"transient ({transient}) must be below the "
                             f"horizon ({horizon})")
        _checks.count("n_points", self.n_points, minimum=2)
        object.__setattr__(self, "rtol", _checks.positive("rtol", self.rtol))
        object.__setattr__(self, "horizon", horizon)
        object.__setattr__(self, "transient", transient)
        object.__setattr__(self, "x0", tuple(_checks.vector("x0", self.x0)))
        perturbations = tuple(self.perturbations)
        if not all(isinstance(p, Perturbation) for p in perturbations):
            raise TypeError(f"perturbations must be a sequence of "
                            f"avscctl.plants.Perturbation, got "
                            f"{self.perturbations!r}")
        object.__setattr__(self, "perturbations", perturbations)

    def replace(self, **changes: Any) -> Scenario:
        """A copy with some fields changed (`dataclasses.replace`)."""
        return dataclasses.replace(self, **changes)

    def with_horizon(self, horizon: float) -> Scenario:
        """A copy with another horizon, the transient capped at half of it.

        Parameters
        ----------
        horizon : float

        Returns
        -------
        Scenario
            ``transient = min(transient, horizon / 2)``: a shortened run
            keeps metrics over at least its second half.
        """
        horizon = _checks.positive("horizon", horizon)
        return self.replace(horizon=horizon,
                            transient=min(self.transient, horizon / 2))

    @property
    def plant_factory(self) -> Callable[..., ct.NonlinearIOSystem]:
        """The callable that builds the plant from `plant_params`."""
        return resolve(self.plant, PLANTS, "plant")

    @property
    def reference_factory(self) -> Callable[..., ct.NonlinearIOSystem]:
        """The callable that builds the reference."""
        return resolve(self.reference, REFERENCES, "reference")

    @property
    def is_shaft(self) -> bool:
        """True for a shafting plant (it has ``n_masses``): its metrics
        include the twists and it tracks the propeller speed."""
        return getattr(self.system.plant, "n_masses", None) is not None

    @functools.cached_property
    def system(self) -> ct.InterconnectedSystem:
        """The closed loop (`avscctl.closed_loop`)."""
        return self.closed_loop()

    def closed_loop(self, *, reference: ct.NonlinearIOSystem | None = None,
                    dt: float | None = None) -> ct.InterconnectedSystem:
        """A new closed loop of the scenario: its plant (perturbed), design
        and measured outputs, with its own or another reference.

        Parameters
        ----------
        reference : control.NonlinearIOSystem, optional
            Another reference block (a setpoint, to find an equilibrium).
        dt : float, optional
            Sample the controller at this period (`avscctl.closed_loop`).

        Returns
        -------
        control.InterconnectedSystem
        """
        plant = self.plant_factory(**self.plant_params)
        for perturbation in self.perturbations:
            plant = perturbation.apply(plant)
        if reference is None:
            reference = self.reference_factory(**self.reference_params)
        observer = None
        if self.observer is not None:
            from ..observers import observer_from
            observer = observer_from(self.observer)
        return closed_loop(plant, self.design, reference, name=self.name,
                           measured=self.measured, observer=observer, dt=dt)

    @property
    def timepts(self) -> np.ndarray:
        """Reported time points, ``linspace(0, horizon, n_points)``."""
        return np.linspace(0.0, self.horizon, self.n_points)

    @functools.cached_property
    def initial_state(self) -> np.ndarray:
        """Initial closed-loop state (filters at ``alpha_i(0)``)."""
        return initial_state(self.system, self.x0)

    def metric_names(self) -> list[str]:
        """Names of the metrics `run` reports for this scenario.

        Returns
        -------
        list of str
            Tracking and effort metrics, ``min_psi`` and ``final_psi[i]``
            where the design adapts bounds, ``peak_twist_2s`` and
            ``rms_twist_2s`` for a shaft, ``grid_coverage``, the network
            counts and the CPU time.
        """
        labels = self.system.output_labels
        psis = [s for s in labels if s.startswith("psi[")]
        names = ["max_abs_error", "rms_error", "max_abs_u", "control_energy"]
        names += (["min_psi"] + [f"final_{p}" for p in psis]) if psis else []
        if self.is_shaft:
            names += ["peak_twist_2s", "rms_twist_2s"]
        return names + ["grid_coverage", "n_networks", "n_nodes",
                        "n_nn_inputs", "cpu_seconds", "cpu_per_sim_second"]

    def twists(self, response):
        """The twist of every section of a shaft, from the plant's
        angles: ``theta_{j+1} - theta_j``.

        Parameters
        ----------
        response : control.TimeResponseData

        Returns
        -------
        ndarray, shape (N-1, len(response.time))
        """
        return shaft_twists(response, self.system)

    def true_error(self, response: ct.TimeResponseData,
                   loop: ct.InterconnectedSystem | None = None
                   ) -> np.ndarray:
        """The tracking error of the plant's true output.

        With measurement noise the loop's ``e`` is the measured error; this
        is the tracked plant state (``x[0]``; the propeller speed ``x[1]``
        of a shaft) minus the reference. A plant without a state ``x[0]``
        (a user's, with states of its own names) gives the loop's ``e``.

        Parameters
        ----------
        response : control.TimeResponseData
            A run of `loop` with its states.
        loop : control.InterconnectedSystem, optional
            The loop that ran, if not `system` (a sampled variant of it).

        Returns
        -------
        ndarray
        """
        k, ref = (1, "yd[1]") if self.is_shaft else (0, "yd[0]")
        loop = self.system if loop is None else loop
        label = f"{loop.plant.name}_x[{k}]"
        if label not in loop.state_index:
            # a user's plant with states of its own names: what it measures
            return signal(response, "e")
        x = np.asarray(response.states)[loop.state_index[label]]
        return x - signal(response, ref)

    def run(self, *, method: str | None = None, rtol: float | None = None,
            atol: float | None = None,
            **options: Any) -> ScenarioResult:
        """Simulate the scenario with `avscctl.simulate` and take metrics.

        Parameters
        ----------
        method : str, optional
            Integrator of `avscctl.simulate`: None for the default of the
            path taken (CVODES compiled, LSODA in Python); the loops are
            stiff.
        rtol, atol : float, optional
            Solver tolerances; default the scenario's `rtol` and
            ``rtol / 100``.
        **options
            Further keywords of `avscctl.simulate` (``backend``,
            ``max_step``, ``bound``).

        Returns
        -------
        ScenarioResult

        Raises
        ------
        SimulationError
            If the solver fails or the trajectory leaves the finite numbers;
            it carries the partial response.
        """
        rtol = self.rtol if rtol is None else rtol
        atol = rtol / 100 if atol is None else atol
        start = time.process_time()
        resp = simulate(self.system, self.timepts, X0=self.initial_state,
                        method=method, rtol=rtol, atol=atol, **options)
        cpu = time.process_time() - start
        metrics = tracking_metrics(resp, transient=self.transient,
                                   error=self.true_error(resp))
        if self.is_shaft:
            metrics.update(shaft_metrics(resp, twists=self.twists(resp)))
        coverage = check_coverage(resp, self.system)
        metrics["grid_coverage"] = (float(coverage["inside"].min())
                                    if len(coverage) else 1.0)
        metrics.update(n_networks=self.design.n_networks,
                       n_nodes=self.design.n_nodes,
                       n_nn_inputs=self.design.n_nn_inputs, cpu_seconds=cpu,
                       cpu_per_sim_second=cpu / self.horizon)
        return ScenarioResult(self, resp, metrics)



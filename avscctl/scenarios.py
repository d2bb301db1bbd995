"""Named setups of the thesis studies (methods.md sections 7 and 8).

A scenario is data in three parts, as a control engineer reads them: the
plant (factory name and parameters), the design (an `AVSCDesign`) and the
experiment (reference, initial state, horizon). It builds the closed loop
on demand, so any simulator can run it, and `Scenario.run` runs it.
"""

import dataclasses
import functools
import time
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from . import _checks, plants, reference
from .controllers import AVSCDesign, coupled, decoupled, dsc
from .loop import closed_loop, initial_state
from .metrics import tracking_metrics
from .rbf import RBFNetwork

__all__ = ["Scenario", "ScenarioResult", "scenario", "scenario_names",
           "SCENARIOS", "PLANTS", "REFERENCES"]

#: Plant factories a scenario may name.
PLANTS = {"cstr": plants.cstr, "third_order": plants.third_order,
          "shafting": plants.shafting}

#: Reference factories a scenario may name.
REFERENCES = {"sinusoid": reference.sinusoid,
              "smooth_ramp": reference.smooth_ramp}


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

    scenario: object
    response: object
    metrics: dict

    def to_pandas(self):
        """Trajectory as a `pandas.DataFrame` indexed by time."""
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
        Key of `PLANTS`.
    plant_params : dict
        Keyword arguments of the plant factory.
    design : AVSCDesign
    reference : str
        Key of `REFERENCES`.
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
    """

    name: str
    description: str
    plant: str
    design: AVSCDesign
    reference: str
    x0: tuple
    horizon: float
    transient: float
    plant_params: dict = field(default_factory=dict)
    reference_params: dict = field(default_factory=dict)
    n_points: int = 2001
    figures: str = ""

    def __post_init__(self):
        if self.plant not in PLANTS:
            raise ValueError(f"plant must be one of {sorted(PLANTS)}, "
                             f"got {self.plant!r}")
        if self.reference not in REFERENCES:
            raise ValueError(f"reference must be one of {sorted(REFERENCES)},"
                             f" got {self.reference!r}")
        if not isinstance(self.design, AVSCDesign):
            raise TypeError(f"design must be an AVSCDesign, got "
                            f"{self.design!r}")
        horizon = _checks.positive("horizon", self.horizon)
        transient = _checks.positive("transient", self.transient,
                                     allow_zero=True)
        if transient >= horizon:
            raise ValueError(f"transient ({transient}) must be below the "
                             f"horizon ({horizon})")
        _checks.count("n_points", self.n_points, minimum=2)
        object.__setattr__(self, "x0", tuple(_checks.vector("x0", self.x0)))

    def replace(self, **changes):
        """A copy with some fields changed (`dataclasses.replace`)."""
        return dataclasses.replace(self, **changes)

    @functools.cached_property
    def system(self):
        """The closed loop (`avscctl.closed_loop`)."""
        plant = PLANTS[self.plant](**self.plant_params)
        ref = REFERENCES[self.reference](**self.reference_params)
        return closed_loop(plant, self.design, ref, name=self.name)

    @property
    def timepts(self):
        """Reported time points, ``linspace(0, horizon, n_points)``."""
        return np.linspace(0.0, self.horizon, self.n_points)

    @functools.cached_property
    def initial_state(self):
        """Initial closed-loop state (filters at ``alpha_i(0)``)."""
        return initial_state(self.system, self.x0)

    def run(self, *, method="LSODA", rtol=1e-6, atol=1e-8):
        """Simulate the scenario and compute its metrics.

        Parameters
        ----------
        method : str
            `scipy.integrate.solve_ivp` method; the loops are stiff.
        rtol, atol : float
            Solver tolerances.

        Returns
        -------
        ScenarioResult

        Raises
        ------
        RuntimeError
            If the solver fails or the trajectory is not finite.
        """
        import control as ct
        start = time.process_time()
        resp = ct.input_output_response(
            self.system, self.timepts, 0.0, self.initial_state,
            solve_ivp_method=method,
            solve_ivp_kwargs=dict(rtol=rtol, atol=atol))
        cpu = time.process_time() - start
        if not resp.success or not np.all(np.isfinite(resp.outputs)):
            raise RuntimeError(f"scenario {self.name!r} failed: "
                               f"{resp.message}")
        metrics = tracking_metrics(resp, transient=self.transient)
        metrics.update(n_networks=self.design.n_networks,
                       n_nodes=self.design.n_nodes,
                       n_nn_inputs=self.design.n_nn_inputs, cpu_seconds=cpu)
        return ScenarioResult(self, resp, metrics)


# --- chapter 2-4 defaults (methods.md section 7) ---------------------------

_CSTR_GAINS = dict(k=2.0, gamma=0.5, sigma=0.05, delta=0.05)
_CSTR_LARGE_GAINS = dict(k=5.0, gamma=2.0, sigma=0.01, delta=0.01)


def _cstr_design(kind, gains=_CSTR_GAINS, integral=False):
    if integral:
        # Z_1 = [x1, y_d', e]: one centre at e = 0 keeps beta's scale
        z1 = RBFNetwork.grid([0, 0, 0], [1, 1, 0], [5, 5, 1], 0.5)
    else:
        z1 = RBFNetwork.grid([0, 0], [1, 1], 5, 0.5)
    kI = 1.0 if integral else None
    if kind == "dsc":
        z2 = RBFNetwork.grid([0, 0], [5, 5], 5, 1.5)
        return dsc([z1, z2], tau=0.02, integral_gain=kI, **gains)
    z2 = RBFNetwork.grid([-1] * 4, [3] * 4, 3, 1.5)     # [x1, x2, psi_1, y_d]
    factory = decoupled if kind == "decoupled" else coupled
    return factory([z1, z2], integral_gain=kI, **gains)


def _third_order_design(kind):
    gains = dict(k=3.0, gamma=0.5, sigma=0.05, delta=0.05)
    z1 = RBFNetwork.grid([-1.5] * 2, [1.5] * 2, 5, 1.0)
    if kind == "dsc":
        nets = [z1, RBFNetwork.grid([-2] * 2, [2] * 2, 5, 1.5),
                RBFNetwork.grid([-3] * 3, [3] * 3, 4, 2.0)]
        # tau_2 = 0.01 cannot follow alpha_2: u chatters (methods.md 7)
        return dsc(nets, tau=(0.01, 0.001), **gains)
    nets = [z1, RBFNetwork.grid([-2] * 4, [2] * 4, 3, 1.5),
            RBFNetwork.grid([-3] * 6, [3] * 6, 2, 2.0)]   # 3^6 costs 8x
    return (decoupled if kind == "decoupled" else coupled)(nets, **gains)


def _cstr(name, description, design, figures):
    return Scenario(
        name=name, description=description, plant="cstr", design=design,
        reference="sinusoid",
        reference_params=dict(amplitude=0.1, frequency=0.5, offset=0.4472,
                              order=1),
        x0=(0.3, 1.5), horizon=50.0, transient=20.0, figures=figures)


def _third_order(name, description, design, figures):
    return Scenario(
        name=name, description=description, plant="third_order",
        design=design, reference="sinusoid",
        reference_params=dict(amplitude=0.5, frequency=1.0, order=1),
        x0=(0.2, 0.0, 0.0), horizon=30.0, transient=10.0, figures=figures)


def _registry():
    return {s.name: s for s in [
        _third_order("third-order-decoupled",
                     "third-order plant, decoupled backstepping (ch. 2)",
                     _third_order_design("decoupled"), "2.2-2.4"),
        _cstr("cstr-decoupled", "CSTR, decoupled backstepping (ch. 2)",
              _cstr_design("decoupled"), "2.5-2.9"),
        _third_order("third-order-coupled",
                     "third-order plant, coupled backstepping (ch. 3)",
                     _third_order_design("coupled"), "3.1-3.4"),
        _cstr("cstr-coupled", "CSTR, coupled backstepping (ch. 3)",
              _cstr_design("coupled"), "3.5-3.9"),
        _cstr("cstr-coupled-large-gains",
              "CSTR, coupled backstepping with large gains (ch. 3)",
              _cstr_design("coupled", _CSTR_LARGE_GAINS), "3.10-3.15"),
        _cstr("cstr-coupled-integral",
              "CSTR, coupled backstepping with integral action (ch. 3)",
              _cstr_design("coupled", integral=True), "3.16-3.20"),
        _third_order("third-order-dsc",
                     "third-order plant, dynamic surface control (ch. 4)",
                     _third_order_design("dsc"), "4.1-4.5"),
        _cstr("cstr-dsc", "CSTR, dynamic surface control (ch. 4)",
              _cstr_design("dsc"), "4.6-4.11"),
        _cstr("cstr-dsc-integral",
              "CSTR, dynamic surface control with integral action (ch. 4)",
              _cstr_design("dsc", integral=True), "4.12-4.16"),
    ]}


#: Every named scenario, by name.
SCENARIOS = _registry()


def scenario_names():
    """Names of the built-in scenarios, in thesis order.

    Returns
    -------
    list of str
    """
    return list(SCENARIOS)


def scenario(name):
    """The built-in scenario called `name`.

    Parameters
    ----------
    name : str
        One of `scenario_names`.

    Returns
    -------
    Scenario
        A fresh copy (its closed loop is built on first use).

    Raises
    ------
    ValueError
        If `name` is unknown; the message lists the known names.

    Examples
    --------
    >>> sc = scenario("cstr-dsc")
    >>> sc.design.kind, sc.horizon
    ('dsc', 50.0)
    """
    if name not in SCENARIOS:
        raise ValueError(f"unknown scenario {name!r}; known scenarios: "
                         f"{', '.join(SCENARIOS)}")
    return SCENARIOS[name].replace()

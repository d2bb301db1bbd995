"""Linearisation of a scenario's closed loop about its operating point.

Two kinds of point, by what the reference does in the long run:

* a **setpoint** reference (the sinusoids of chapters 2-4, held at their
  offset): the loop is rebuilt with `avscctl.reference.setpoint`, simulated
  to rest and polished to a true equilibrium (`avscctl.analysis.settle`);
* a **steady rotation** (the shafting speed ramps of chapter 5): the angles
  grow for ever, so there is no equilibrium; the scenario is run to its
  horizon, where the ramp has levelled off, and the loop is linearised
  there at frozen time. Speeds, twists, adapted bounds and filter states are
  then constant, and the Jacobian is the same all along the rotation.
"""

from dataclasses import dataclass

import numpy as np

from .. import analysis, reference
from ..loop import initial_state
from ..simulation.evaluation import derivative

__all__ = ["ScenarioLinearization", "linearize_scenario", "modes"]


@dataclass(frozen=True)
class ScenarioLinearization:
    """The result of `linearize_scenario`.

    Attributes
    ----------
    scenario : Scenario
    kind : {"equilibrium", "steady rotation"}
    system : control.InterconnectedSystem
        The loop that was linearised.
    time : float
        Time of the point (0 for an equilibrium).
    states, inputs : ndarray
        The operating point.
    residual : float
        Largest ``|dx/dt|`` at the point, over the states that should rest
        (all but the angles in a steady rotation).
    linear : control.StateSpace
        The linearisation (exact where the loop traces, see
        `avscctl.linearize`; its ``method`` says which).
    distance : float
        Largest ``|x_run(T) - x_point|`` between the end of the settling run
        and the polished equilibrium: near 0 if the loop came to rest there,
        larger if it stays on a limit cycle around an unstable point (0 for
        a steady rotation, which is the end of the run itself).
    """

    scenario: object
    kind: str
    system: object
    time: float
    states: np.ndarray
    inputs: np.ndarray
    residual: float
    linear: object
    distance: float

    def point(self):
        """The operating point as a `pandas.Series` by state label.

        Returns
        -------
        pandas.Series
        """
        import pandas as pd
        return pd.Series(self.states, index=self.system.state_labels,
                         name="value")

    def modes(self):
        """Eigenvalues with damping ratios and natural frequencies.

        Returns
        -------
        pandas.DataFrame
            See `modes`.
        """
        return modes(np.linalg.eigvals(self.linear.A))


def modes(eigenvalues):
    """Table of eigenvalues, damping ratios and natural frequencies.

    As `control.damp`: ``omega_n = |lambda|`` and ``zeta = -Re(lambda) /
    |lambda|`` (NaN for ``lambda = 0``), sorted by decreasing real part
    (least stable first).

    Parameters
    ----------
    eigenvalues : array_like of complex

    Returns
    -------
    pandas.DataFrame
        Columns ``real``, ``imag``, ``damping_ratio``,
        ``natural_frequency_rad_s``, ``stable``.

    Examples
    --------
    >>> modes([-1 + 1j, -1 - 1j, -2]).round(4)["damping_ratio"].tolist()
    [0.7071, 0.7071, 1.0]
    """
    eigs = np.asarray(eigenvalues, dtype=complex).ravel()
    eigs = eigs[np.lexsort((-eigs.imag, -eigs.real))]
    wn = np.abs(eigs)
    with np.errstate(invalid="ignore", divide="ignore"):
        zeta = np.where(wn > 0, -eigs.real / np.where(wn > 0, wn, 1), np.nan)
    import pandas as pd
    return pd.DataFrame({"real": eigs.real, "imag": eigs.imag,
                         "damping_ratio": zeta,
                         "natural_frequency_rad_s": wn,
                         "stable": eigs.real < 0})


def linearize_scenario(sc, *, settle_time=None, steady_tol=1e-2):
    """Operating point and linearisation of a scenario's closed loop.

    Parameters
    ----------
    sc : Scenario
    settle_time : float, optional
        Simulated time before polishing an equilibrium; default the larger
        of 100 and the scenario's horizon.
    steady_tol : float
        Largest ``|omega_j'|`` (rad/s^2) at the end of a shaft run for it to
        count as a steady rotation.

    Returns
    -------
    ScenarioLinearization

    Raises
    ------
    OperatingPointError
        If the loop does not come to rest near an equilibrium, or a shaft
        is still accelerating at the end of its run.
    SimulationError
        If a run to the point fails.

    Examples
    --------
    >>> from avscctl.scenarios import scenario
    >>> lin = linearize_scenario(scenario("cstr-coupled"))
    >>> lin.kind, bool(lin.modes()["stable"].all())
    ('equilibrium', True)
    """
    if sc.is_shaft:
        return _steady_rotation(sc, steady_tol)
    return _equilibrium(sc, settle_time)


def _equilibrium(sc, settle_time):
    params = sc.reference_params
    order = params.get("order", 1)
    loop = sc.closed_loop(reference=reference.setpoint(order=order))
    hold = [float(params.get("offset", 0.0))]
    T = settle_time if settle_time is not None else max(100.0, sc.horizon)
    op, end = analysis.settle(loop, initial_state(loop, sc.x0), hold, T=T,
                              return_end=True)
    x, u = np.asarray(op.states, float), np.asarray(op.inputs, float)
    residual = float(np.max(np.abs(derivative(loop, 0.0, x, u))))
    return ScenarioLinearization(sc, "equilibrium", loop, 0.0, x, u,
                                 residual, analysis.linearize(loop, (x, u)),
                                 float(np.max(np.abs(end - x))))


def _steady_rotation(sc, steady_tol):
    resp = sc.run().response
    loop, t = sc.system, float(resp.time[-1])
    x, u = resp.states[:, -1].copy(), np.zeros(loop.ninputs)
    N = loop.plant.n_masses          # the plant's, not a reduced design's
    angles = [loop.state_index[f"plant_x[{i}]"] for i in range(0, 2 * N, 2)]
    speeds = [loop.state_index[f"plant_x[{i}]"] for i in range(1, 2 * N, 2)]
    dx = derivative(loop, t, x, u)
    accel = float(np.max(np.abs(dx[speeds])))
    if not accel <= steady_tol:
        raise analysis.OperatingPointError(
            f"{sc.name!r} is not in steady rotation at t = {t:g} s: the "
            f"shaft still accelerates (max |omega'| = {accel:.3g} rad/s^2 > "
            f"{steady_tol:g}); run it longer (horizon)")
    rest = np.delete(dx, angles)
    return ScenarioLinearization(sc, "steady rotation", loop, t, x, u,
                                 float(np.max(np.abs(rest))),
                                 analysis.linearize(loop, (x, u), t=t), 0.0)

"""CSTR operating points and linearisation, and the shafting natural
frequencies: the foundation the thesis studies start from.

Finds the three open-loop steady states of the Uppal-Ray-Poore CSTR at
u = 0 from three initial guesses, linearises about each (central
differences), classifies them, steps the input about the stable
low-conversion state, and lists the torsional natural frequencies of the
default shafting chains. Nothing here is simulated for long, so the horizon
of `avscctl.studies.reproduce` does not apply.
"""

import numpy as np
import pandas as pd

from .. import analysis
from ..plants import cstr, shafting
from .figures import new_figure, save_figure
from .outputs import Figure, Section, quiet, study_doc
from .tables import save_table

__all__ = ["GUESSES", "classify", "steady_states", "phase_portrait",
           "step_low", "natural_frequency_table", "run"]

#: Initial guesses of the three CSTR steady states at u = 0.
GUESSES = {"low": [0.1, 0.8], "middle": [0.45, 2.7], "high": [0.77, 5.0]}


def classify(eigs):
    """Name an equilibrium by the real parts of its eigenvalues.

    Parameters
    ----------
    eigs : ndarray
        Eigenvalues of the linearisation.

    Returns
    -------
    str
        ``"stable node"``, ``"stable focus"``, ``"saddle"`` or
        ``"unstable"``.

    Examples
    --------
    >>> classify(np.array([-1.0, 0.5]))
    'saddle'
    """
    n_unstable = int(np.sum(eigs.real > 0))
    if n_unstable == 0:
        return "stable focus" if np.any(eigs.imag != 0) else "stable node"
    return "saddle" if n_unstable < eigs.size else "unstable"


def steady_states(plant):
    """Table of the CSTR steady states at u = 0 and their eigenvalues.

    Parameters
    ----------
    plant : control.NonlinearIOSystem
        The CSTR (`avscctl.plants.cstr`).

    Returns
    -------
    pandas.DataFrame
        One row per `GUESSES` entry: ``x1``, ``x2``, the eigenvalues
        (largest real part first) and the `classify` type.
    """
    rows = []
    for label, guess in GUESSES.items():
        op = analysis.operating_point(plant, guess, [0.0])
        eigs = np.linalg.eigvals(analysis.linearize(plant, op).A)
        eigs = eigs[np.argsort(-eigs.real)]
        rows.append({"state": label, "x1": op.states[0], "x2": op.states[1],
                     "eig_1": eigs[0], "eig_2": eigs[1],
                     "type": classify(eigs)})
    return pd.DataFrame(rows)


def phase_portrait(plant, table, path):
    """Save the vector field of the open loop with the steady states.

    Parameters
    ----------
    plant : control.NonlinearIOSystem
        The CSTR.
    table : pandas.DataFrame
        `steady_states` of `plant`.
    path : pathlib.Path
        PNG file.

    Returns
    -------
    pathlib.Path
        `path`.
    """
    x1, x2 = np.meshgrid(np.linspace(0, 1, 25), np.linspace(-1, 7, 25))
    dx = np.array([plant.dynamics(0, [a, b], [0.0])
                   for a, b in zip(x1.ravel(), x2.ravel())])
    fig = new_figure(figsize=(6, 4.5))
    ax = fig.subplots()
    ax.streamplot(x1, x2, dx[:, 0].reshape(x1.shape),
                  dx[:, 1].reshape(x1.shape), density=1.2, color="0.6",
                  linewidth=0.7)
    for _, row in table.iterrows():
        ax.plot(row.x1, row.x2, "o", ms=8, label=f"{row.state}: {row['type']}")
    ax.set(xlabel="conversion x1", ylabel="temperature x2",
           title="CSTR open loop at u = 0")
    ax.legend(loc="upper left")
    return save_figure(fig, path, dpi=120)


def step_low(plant, path):
    """Step ``du = 0.1`` about the low steady state, beside the linear gain.

    Parameters
    ----------
    plant : control.NonlinearIOSystem
        The CSTR.
    path : pathlib.Path
        PNG file of the step response.

    Returns
    -------
    pandas.DataFrame
        One row: the step metrics of `avscctl.step_about` and
        ``linear_dc_gain`` of the linearisation.
    """
    low = analysis.operating_point(plant, GUESSES["low"], [0.0])
    step = analysis.step_about(plant, low, du=0.1, T=20.0)
    lin = analysis.linearize(plant, low)
    dc_gain = float(np.asarray(lin.dcgain())[0, 0])
    fig = new_figure(figsize=(6, 3.5))
    ax = fig.subplots()
    ax.plot(step.response.time, step.response.outputs[0])
    ax.set(xlabel="t", ylabel="x1",
           title="CSTR: step du = 0.1 about the low steady state")
    save_figure(fig, path, dpi=120)
    return step.to_pandas().assign(linear_dc_gain=dc_gain)


def natural_frequency_table(n_masses=(2, 4)):
    """Torsional natural frequencies of the default shafting chains.

    Parameters
    ----------
    n_masses : iterable of int
        Chain lengths.

    Returns
    -------
    pandas.DataFrame
        Columns ``n_masses``, ``mode``, ``omega_rad_s``.
    """
    return pd.DataFrame([
        {"n_masses": n, "mode": r + 1, "omega_rad_s": w}
        for n in n_masses
        for r, w in enumerate(analysis.natural_frequencies(shafting(n)))])


def run(out, *, horizon=None, progress=None, earlier=None):
    sec = Section("operating-points", "Operating points and linearisation",
                  out, progress or quiet,
                  intro="Open-loop steady states of the Uppal-Ray-Poore CSTR "
                  "at u = 0 and their linearisations, a step about the "
                  "stable low-conversion state, and the torsional natural "
                  "frequencies of the default shafting chains.")
    plant = cstr()
    table = sec.attempt("CSTR steady states", steady_states, plant)
    if table is not None:
        save_table(sec, table, "cstr_steady_states.csv",
                   "CSTR steady states at u = 0 (Uppal-Ray-Poore parameters)")
        path = sec.attempt("CSTR phase portrait", phase_portrait, plant, table,
                           out / "cstr_phase_portrait.png")
        sec.add(Figure(path, "CSTR open loop at u = 0: vector field and the "
                       "three steady states", error=None if path else
                       "drawing failed"))
    path = out / "cstr_step_low.png"
    step = sec.attempt("CSTR step about the low steady state", step_low,
                       plant, path)
    if step is not None:
        save_table(sec, step, "cstr_step_low.csv",
                   "Step du = 0.1 about the low steady state (output x1)",
                   ["RiseTime", "SettlingTime", "Overshoot", "gain",
                    "linear_dc_gain"])
    sec.add(Figure(path if step is not None else None,
                   "CSTR: conversion x1 after a step du = 0.1 about the low "
                   "steady state", error=None if step is not None else
                   "step failed"))
    modes = sec.attempt("shafting natural frequencies",
                        natural_frequency_table)
    if modes is not None:
        save_table(sec, modes, "shafting_natural_frequencies.csv",
                   "Torsional natural frequencies of the default shafting "
                   "chains")
    return sec


run.__doc__ = study_doc(
    "The operating-point study: tables and figures written to `out`.",
    "``cstr_steady_states.csv``, ``cstr_step_low.csv``, "
    "``shafting_natural_frequencies.csv``, ``cstr_phase_portrait.png`` and "
    "``cstr_step_low.png``",
    horizon="Ignored (nothing here runs for a horizon); accepted like every "
    "study's.")

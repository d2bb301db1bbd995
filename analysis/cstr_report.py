"""CSTR operating points and linearisation report (the foundation's main job).

Finds the three open-loop steady states of the Uppal-Ray-Poore CSTR at u = 0
from three initial guesses, linearises about each (central differences),
classifies them, steps the input about the stable low-conversion state, and
lists the torsional natural frequencies of the default shafting chains.
Writes CSV tables and PNG figures to ``--out`` (default ``results/``).

Run: ``python analysis/cstr_report.py [--out DIR]``
"""

import argparse
import pathlib

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

import avscctl  # noqa: E402
from avscctl.plants import cstr, shafting  # noqa: E402

GUESSES = {"low": [0.1, 0.8], "middle": [0.45, 2.7], "high": [0.77, 5.0]}


def classify(eigs):
    """Name an equilibrium by the real parts of its eigenvalues."""
    n_unstable = int(np.sum(eigs.real > 0))
    if n_unstable == 0:
        return "stable focus" if np.any(eigs.imag != 0) else "stable node"
    return "saddle" if n_unstable < eigs.size else "unstable"


def steady_states(plant):
    """Table of the CSTR steady states at u = 0 and their eigenvalues."""
    rows = []
    for label, guess in GUESSES.items():
        op = avscctl.operating_point(plant, guess, [0.0])
        eigs = np.linalg.eigvals(avscctl.linearize(plant, op).A)
        eigs = eigs[np.argsort(-eigs.real)]
        rows.append({"state": label, "x1": op.states[0], "x2": op.states[1],
                     "eig_1": eigs[0], "eig_2": eigs[1],
                     "type": classify(eigs)})
    return pd.DataFrame(rows)


def phase_portrait(plant, table, path):
    """Vector field of the open loop with the three steady states."""
    x1, x2 = np.meshgrid(np.linspace(0, 1, 25), np.linspace(-1, 7, 25))
    dx = np.array([plant.dynamics(0, [a, b], [0.0])
                   for a, b in zip(x1.ravel(), x2.ravel())])
    fig, ax = plt.subplots(figsize=(6, 4.5))
    ax.streamplot(x1, x2, dx[:, 0].reshape(x1.shape),
                  dx[:, 1].reshape(x1.shape), density=1.2, color="0.6",
                  linewidth=0.7)
    for _, row in table.iterrows():
        ax.plot(row.x1, row.x2, "o", ms=8, label=f"{row.state}: {row['type']}")
    ax.set(xlabel="conversion x1", ylabel="temperature x2",
           title="CSTR open loop at u = 0")
    ax.legend(loc="upper left")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="results", type=pathlib.Path,
                        help="output directory (default: results)")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    plant = cstr()

    table = steady_states(plant)
    table.to_csv(args.out / "cstr_steady_states.csv", index=False)
    phase_portrait(plant, table, args.out / "cstr_phase_portrait.png")

    low = avscctl.operating_point(plant, GUESSES["low"], [0.0])
    step = avscctl.step_about(plant, low, du=0.1, T=20.0)
    lin = avscctl.linearize(plant, low)
    dc_gain = float(np.asarray(lin.dcgain())[0, 0])
    step_table = step.to_pandas().assign(linear_dc_gain=dc_gain)
    step_table.to_csv(args.out / "cstr_step_low.csv", index=False)
    fig, ax = plt.subplots(figsize=(6, 3.5))
    ax.plot(step.response.time, step.response.outputs[0])
    ax.set(xlabel="t", ylabel="x1",
           title="CSTR: step du = 0.1 about the low steady state")
    fig.tight_layout()
    fig.savefig(args.out / "cstr_step_low.png", dpi=120)
    plt.close(fig)

    modes = pd.DataFrame([
        {"n_masses": n, "mode": r + 1, "omega_rad_s": w}
        for n in (2, 4)
        for r, w in enumerate(avscctl.natural_frequencies(shafting(n)))])
    modes.to_csv(args.out / "shafting_natural_frequencies.csv", index=False)

    with pd.option_context("display.precision", 4, "display.width", 120):
        print("CSTR steady states at u = 0 (Uppal-Ray-Poore parameters)")
        print(table.to_string(index=False))
        print("\nStep du = 0.1 about the low steady state (output x1)")
        print(step_table[["RiseTime", "SettlingTime", "Overshoot", "gain",
                          "linear_dc_gain"]].to_string(index=False))
        print("\nTorsional natural frequencies of the default shafting chains")
        print(modes.to_string(index=False))
    print(f"\nwrote tables and figures to {args.out}/")


if __name__ == "__main__":
    main()

"""Thesis chapter 5: adaptive NN control of the marine shafting system
(figs. 5.1-5.12), baselines, robustness, scaling to N = 4, modal analysis.

Run: ``python analysis/chapter5.py [--out DIR] [--horizon T]``
"""

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

import avscctl
import studies
from avscctl.metrics import signal
from avscctl.plants import LoadDrop, shafting
from avscctl.scenarios import scenario
from avscctl.scenarios.shafting import decoupled_design_n4

N2 = ["shaft-open-loop", "shaft-pi", "shaft-decoupled", "shaft-decoupled-avsc",
      "shaft-dsc", "shaft-dsc-avsc"]
N4 = ["shaft4-open-loop", "shaft4-pi", "shaft4-dsc"]
COLUMNS = ["n_masses", "max_abs_error", "peak_twist_2s", "rms_twist_2s",
           "max_abs_u", "n_networks", "n_nodes", "n_nn_inputs",
           "cpu_per_sim_second"]


def _save(fig, out, number):
    fig.tight_layout()
    fig.savefig(out / f"fig_{number.replace('.', '_')}.png", dpi=110)
    plt.close(fig)


def _figure(result, kind, number, out, index=0):
    resp, sc = result.response, result.scenario
    t = resp.time
    fig, ax = plt.subplots(figsize=(6.4, 3.4))
    if kind == "speed":
        ax.plot(t, signal(resp, "y"), label="omega_1 (propeller)")
        ax.plot(t, signal(resp, "yd[1]"), "--", label="omega_d")
        ax.set_ylabel("rad/s")
    elif kind == "error":
        ax.plot(t, signal(resp, "e"), label="omega_1 - omega_d")
    elif kind == "twist":
        early = t <= 2.0
        for j in range(sc.design.n_masses - 1):
            ax.plot(t[early], signal(resp, f"phi[{j}]")[early],
                    label=f"twist phi_{j + 1}")
        ax.set_ylabel("rad")
    elif kind == "control":
        ax.plot(t, signal(resp, "u"), label="engine torque u")
    elif kind == "filter":
        ax.plot(t, signal(resp, f"y_filt[{index}]"),
                label=f"y_{index + 1} = q_{index + 1} - alpha_{index + 1}")
    ax.set_xlabel("t [s]")
    ax.set_title(f"Fig. {number}: {sc.description} - {kind}", fontsize=9)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    _save(fig, out, number)


def draw_thesis_figures(results, out):
    """Figures 5.1-5.12 under their numbers."""
    for number, kind in zip(["5.1", "5.2", "5.3", "5.4"],
                            ["speed", "error", "twist", "control"]):
        _figure(results["shaft-decoupled"], kind, number, out)
    # 5.5: the open loop with u = 30, speed and twist on one figure
    resp = results["shaft-open-loop"].response
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(6.4, 5), sharex=True)
    a1.plot(resp.time, signal(resp, "y"), label="omega_1")
    a1.plot(resp.time, signal(resp, "yd[1]"), "--", label="omega_d")
    a2.plot(resp.time, signal(resp, "phi[0]"), label="twist phi_1")
    for ax in (a1, a2):
        ax.legend(fontsize=8)
        ax.grid(alpha=0.3)
    a1.set_title("Fig. 5.5: open loop, u = 30 N m", fontsize=9)
    a2.set_xlabel("t [s]")
    _save(fig, out, "5.5")
    kinds = ["speed", "error", "twist", "control"]
    for number, kind in zip(["5.6", "5.7", "5.8", "5.9"], kinds):
        _figure(results["shaft-dsc"], kind, number, out)
    for i, number in enumerate(["5.10", "5.11", "5.12"]):
        _figure(results["shaft-dsc"], "filter", number, out, index=i)


def modal_analysis(open_loop, out):
    """Natural frequencies and mode shapes beside the open-loop twist
    spectrum; returns the table."""
    rows = []
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 3.6))
    for n, result in open_loop.items():
        sc = result.scenario
        plant = shafting(**sc.plant_params) if sc.plant_params else shafting()
        freqs, shapes = avscctl.natural_frequencies(plant, modes=True)
        for r, w in enumerate(freqs):
            rows.append({"n_masses": n, "mode": r + 1, "omega_rad_s": w,
                         "shape": np.round(shapes[:, r], 3).tolist()})
        resp = result.response
        t = resp.time
        # the twist rate drops the slow quasi-static twist of the start-up
        rate = np.gradient(signal(resp, "phi[0]"), t)
        spectrum = np.abs(np.fft.rfft(rate * np.hanning(rate.size)))
        w_axis = 2 * np.pi * np.fft.rfftfreq(rate.size, t[1] - t[0])
        keep = w_axis < 40
        a1.plot(w_axis[keep], spectrum[keep] / spectrum[keep].max(),
                label=f"N = {n}: spectrum of the twist rate phi_1'")
        for w in freqs:
            a1.axvline(w, ls=":", color=a1.lines[-1].get_color())
        if n == max(open_loop):
            for r in range(shapes.shape[1]):
                a2.plot(range(1, n + 1), shapes[:, r], "o-",
                        label=f"mode {r + 1}: {freqs[r]:.1f} rad/s")
    a1.set(xlabel="frequency [rad/s]", ylabel="normalised |FFT|",
           title="open-loop start-up (u = 30): twist-rate spectrum;\n"
           "dotted: natural frequencies")
    a2.set(xlabel="mass (1 = propeller)", ylabel="mode shape",
           title="torsional modes")
    for ax in (a1, a2):
        ax.legend(fontsize=7)
        ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(out / "shafting_modes.png", dpi=110)
    plt.close(fig)
    table = pd.DataFrame(rows)
    table.to_csv(out / "shafting_modes.csv", index=False)
    return table


def robustness(horizon, out):
    """Propeller load drop of 30 % at t = 4 s and 20 % stiffness loss; the
    error over the last 20 % of the run shows whether tracking recovers."""
    cases = {"load drop 30 % at t = 4 s": dict(load_factor=LoadDrop(4.0, 0.7)),
             "stiffness -20 %": dict(stiffness=40.0)}
    rows = []
    for name in ("shaft-pi", "shaft-decoupled", "shaft-dsc"):
        for case, params in cases.items():
            sc = scenario(name)
            sc = sc.replace(plant_params={**sc.plant_params, **params},
                            name=f"{name}: {case}")
            if horizon is not None:
                sc = sc.replace(horizon=horizon, transient=horizon / 2)
            print(f"  running {sc.name} ...", flush=True)
            r = sc.run()
            t, e = r.response.time, signal(r.response, "e")
            last = t >= 0.8 * t[-1]
            rows.append({"design": name, "case": case,
                         "max_abs_error": r.metrics["max_abs_error"],
                         "error_last_20pc": float(np.max(np.abs(e[last]))),
                         "max_abs_u": r.metrics["max_abs_u"],
                         "peak_twist_2s": r.metrics["peak_twist_2s"]})
    table = pd.DataFrame(rows)
    table.to_csv(out / "chapter5_robustness.csv", index=False)
    with pd.option_context("display.width", 160, "display.precision", 4):
        print(table.to_string(index=False))
    return table


def design_sizes(out):
    """How each design scales from N = 2 to N = 4: networks, nodes, network
    inputs and controller states (the N = 4 decoupled design is counted, not
    simulated: its 29,516 weight states are out of a stiff solver's reach)."""
    designs = {name: scenario(name).design for name in
               ("shaft-decoupled", "shaft-dsc", "shaft4-dsc")}
    designs["shaft4-decoupled (not run)"] = decoupled_design_n4()
    rows = [{"design": name, "n_masses": d.n_masses,
             "n_networks": d.n_networks, "n_nodes": d.n_nodes,
             "n_nn_inputs": d.n_nn_inputs,
             "max_inputs_per_network": max(s.network.n_inputs
                                           for s in d.steps if s.network),
             "n_filters": len(d.tau)} for name, d in designs.items()]
    table = pd.DataFrame(rows)
    table.to_csv(out / "chapter5_design_sizes.csv", index=False)
    print(table.to_string(index=False))
    return table


def main(argv=None):
    args = studies.parse_args(__doc__.splitlines()[0], argv)
    results = {name: studies.run(name, args.horizon) for name in N2 + N4}
    draw_thesis_figures(results, args.out)
    table = studies.metrics_table(results.values())
    table.insert(1, "n_masses", [r.scenario.design.n_masses
                                 for r in results.values()])
    print("\nShafting comparison (error after 5 s, twist in the first 2 s)")
    studies.report(table, args.out / "chapter5_metrics.csv", COLUMNS)
    print("\nDesign sizes")
    design_sizes(args.out)
    print("\nModal analysis")
    modes = modal_analysis({2: results["shaft-open-loop"],
                            4: results["shaft4-open-loop"]}, args.out)
    print(modes.to_string(index=False))
    print("\nRobustness")
    robustness(args.horizon, args.out)
    return list(results.values())


if __name__ == "__main__":
    main()

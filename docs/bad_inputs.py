"""Try every bad input the tests cover and write the table of errors.

Run: ``python docs/bad_inputs.py`` -> ``docs/bad_inputs.md``. Each row is a
call that must fail, the exception type, and its message; a second table
gives bad command lines and files, the exit status and the one line on
stderr.
"""

import contextlib
import io
import os
import pathlib
import random
import shutil
import sqlite3
import tempfile
import warnings

import control as ct
import numpy as np

import avscctl
from avscctl.cli import main as avscctl_main
from avscctl.config import apply_overrides, load_experiment, parse_assignment
from avscctl.controllers import PIGovernor, decoupled, dsc, shaft_dsc
from avscctl.controllers.reduced import reduced_shaft_dsc
from avscctl.plants import (Friction, LoadDrop, Perturbation, cstr,
                            marine_line, pure_feedback, shafting)
from avscctl.observers import high_gain_observer
from avscctl.rbf import RBFNetwork
from avscctl.reference import sinusoid, smooth_ramp
from avscctl.scenarios import scenario
from avscctl.scenarios.shafting import decoupled_size
from avscctl.sweep import Distribution, load_sweep, run_sweep

Z1 = RBFNetwork.grid([0, 0], [1, 1], 5, 0.5)
Z2 = RBFNetwork.grid([0, 0], [5, 5], 5, 1.5)
GAINS = dict(k=2.0, gamma=0.5, sigma=0.05, delta=0.05)
LOOP = avscctl.closed_loop(cstr(), dsc([Z1, Z2], tau=0.02, **GAINS),
                           sinusoid(order=1))

def _ramp_gain(t):
    return 2.0


# a lightly damped oscillator (a user's nlsys)
_OSC = ct.nlsys(lambda t, x, u, p: [x[1], -x[0] - 0.1 * x[1]], None,
                inputs=0, states=2, name="osc")

CASES = [
    ("RBFNetwork.grid(0, 1, 3, width=0.0)",
     lambda: RBFNetwork.grid(0, 1, 3, 0.0)),
    ("RBFNetwork.grid(0, 1, nodes=0, width=1)",
     lambda: RBFNetwork.grid(0, 1, 0, 1.0)),
    ("RBFNetwork.grid([0, 0], [1, 1, 1], 3, 1)",
     lambda: RBFNetwork.grid([0, 0], [1, 1, 1], 3, 1.0)),
    ("RBFNetwork.grid(1, 0, 3, 1)", lambda: RBFNetwork.grid(1, 0, 3, 1.0)),
    ("RBFNetwork.grid(0, nan, 3, 1)",
     lambda: RBFNetwork.grid(0, np.nan, 3, 1.0)),
    ("net.basis(Z of the wrong length)", lambda: Z1.basis([0.1, 0.2, 0.3])),
    ("net.beta(Z, epsilon=0)", lambda: Z1.beta([0.1, 0.2], 0.0)),
    ("cstr(Da=0)", lambda: cstr(Da=0.0)),
    ("cstr(B=nan)", lambda: cstr(B=np.nan)),
    ("cstr(gama0=20)", lambda: cstr(gama0=20)),
    ("shafting(n_masses=1)", lambda: shafting(1)),
    ("shafting(inertias=[0.5, 0])", lambda: shafting(inertias=[0.5, 0.0])),
    ("shafting(inertias=[inf, 1])",
     lambda: shafting(inertias=[np.inf, 1.0])),
    ("shafting(stiffness=[50, 50])", lambda: shafting(stiffness=[50, 50])),
    ("shafting(3, friction=[Friction()])",
     lambda: shafting(3, friction=[Friction()])),
    ("shafting(friction=0)", lambda: shafting(friction=0)),
    ("marine_line(4, bearing=0.5)", lambda: marine_line(4, bearing=0.5)),
    ("marine_line(4, line_stiffness=0)",
     lambda: marine_line(4, line_stiffness=0.0)),
    ("reduced_shaft_dsc(shafting(8), speed=-1)",
     lambda: reduced_shaft_dsc(shafting(8), speed=-1.0)),
    ("decoupled_size(2, form='bogus')",
     lambda: decoupled_size(2, form="bogus")),
    ("shafting(damping=-0.1)", lambda: shafting(damping=-0.1)),
    ("shafting(load_factor=1.5)", lambda: shafting(load_factor=1.5)),
    ("shafting(mass=3)", lambda: shafting(mass=3)),
    ("LoadDrop(start=1, factor=2)", lambda: LoadDrop(1.0, 2.0)),
    ("pure_feedback(f) (not a list)", lambda: pure_feedback(lambda xb, u: u)),
    ("pure_feedback([lambda u: u])", lambda: pure_feedback([lambda u: u])),
    ("pure_feedback(..., params={'a': nan})",
     lambda: pure_feedback([lambda xb, u, p: u], params={"a": np.nan})),
    ("sinusoid(frequency=0)", lambda: sinusoid(1.0, 0.0)),
    ("smooth_ramp(order=1.5)", lambda: smooth_ramp(order=1.5)),
    ("dsc(..., k=0)", lambda: dsc([Z1, Z2], tau=0.02, **{**GAINS, "k": 0})),
    ("dsc(..., tau=-0.01)",
     lambda: dsc([Z1, Z2], tau=-0.01, **GAINS)),
    ("dsc(..., sigma=[0.05, 0.05, 0.05])",
     lambda: dsc([Z1, Z2], tau=0.02, **{**GAINS, "sigma": [0.05] * 3})),
    ("dsc(..., nn_inputs names 1 signal for a 2-input network)",
     lambda: dsc([Z1, Z2], tau=0.02, nn_inputs=[("x[0]",), ("x[0]", "x[1]")],
                 **GAINS)),
    ("dsc(..., nn_inputs=[('x[0]', 'z[0]'), ...]) (a later signal)",
     lambda: dsc([Z1, Z2], tau=0.02,
                 nn_inputs=[("x[0]", "z[0]"), ("x[0]", "x[1]")], **GAINS)),
    ("decoupled(3 networks) on the 2-state CSTR",
     lambda: avscctl.closed_loop(cstr(), decoupled(
         [Z1, RBFNetwork.grid([-1] * 4, [3] * 4, 3, 1.5),
          RBFNetwork.grid([-1] * 6, [1] * 6, 2, 1.0)], **GAINS),
         sinusoid(order=1))),
    ("closed_loop with a reference of too low an order",
     lambda: avscctl.closed_loop(cstr(), decoupled(
         [Z1, RBFNetwork.grid([-1] * 4, [3] * 4, 3, 1.5)], **GAINS),
         sinusoid(order=0))),
    ("initial_state(loop, [0.3, nan])",
     lambda: avscctl.initial_state(LOOP, [0.3, np.nan])),
    ("shaft_dsc(..., networks=[one])",
     lambda: shaft_dsc(2, c=(2, 0.2, 40, 200), tau=(0.01, 0.003, 0.001),
                       networks=[Z1], gain=1, sigma=0.01)),
    ("PIGovernor(kp=0, ki=1)", lambda: PIGovernor(0.0, 1.0)),
    ("operating_point(cstr(), [0.1], [0])",
     lambda: avscctl.operating_point(cstr(), [0.1], [0.0])),
    ("operating_point(x' = x^2 + 1 + u)",
     lambda: avscctl.operating_point(
         pure_feedback([lambda xb, u: xb[0] ** 2 + 1 + u]), [0.0], [0.0])),
    ("linearize(..., method='spline')",
     lambda: avscctl.linearize(cstr(), ([0.1, 0.8], [0.0]),
                               method="spline")),
    ("step_about(..., du=0)",
     lambda: avscctl.step_about(cstr(), ([0.144, 0.886], [0.0]), 0.0, 1.0)),
    ("simulate(loop, T decreasing)",
     lambda: avscctl.simulate(LOOP, [1.0, 0.0], X0=np.zeros(LOOP.nstates))),
    ("simulate(loop, T, X0 too long)",
     lambda: avscctl.simulate(LOOP, [0.0, 1.0], X0=np.zeros(9))),
    ("simulate(loop, T, X0) (avscctl's old order: X0 where U goes)",
     lambda: avscctl.simulate(LOOP, [0.0, 1.0], np.zeros(LOOP.nstates))),
    ("simulate(loop, T, X0=.., solve_ivp_kwargs={'first_step': 0.1})",
     lambda: avscctl.simulate(LOOP, [0.0, 1.0], X0=np.zeros(LOOP.nstates),
                              solve_ivp_kwargs={"first_step": 0.1})),
    ("simulate(loop, T, X0, rtol=1e-18)",
     lambda: avscctl.simulate(LOOP, [0.0, 1.0], X0=np.zeros(LOOP.nstates),
                              rtol=1e-18)),
    ("simulate(loop, T, X0, blas_threads=0)",
     lambda: avscctl.simulate(LOOP, [0.0, 1.0], X0=np.zeros(LOOP.nstates),
                              blas_threads=0)),
    ("simulate(loop, T, X0, backend='jax')",
     lambda: avscctl.simulate(LOOP, [0.0, 1.0], X0=np.zeros(LOOP.nstates),
                              backend="jax")),
    ("simulate(loop, T, X0, backend='casadi', bound=0)",
     lambda: avscctl.simulate(LOOP, [0.0, 1.0], X0=np.zeros(LOOP.nstates),
                              backend="casadi", bound=0.0)),
    ("simulate(loop, T, X0, rtol=10)",
     lambda: avscctl.simulate(LOOP, [0.0, 1.0], X0=np.zeros(LOOP.nstates),
                              rtol=10.0)),
    ("simulate(loop, T, U='1', X0=...)",
     lambda: avscctl.simulate(LOOP, [0.0, 1.0], "1",
                              np.zeros(LOOP.nstates))),
    ("simulate(loop, T, X0, params={'plant_Da': True})",
     lambda: avscctl.simulate(LOOP, [0.0, 1.0], X0=np.zeros(LOOP.nstates),
                              params={"plant_Da": True})),
    ("simulate(loop, T, X0, bound={'speed': 3})",
     lambda: avscctl.simulate(LOOP, [0.0, 1.0], X0=np.zeros(LOOP.nstates),
                              bound={"speed": 3.0})),
    ("simulate(loop, T, X0 outside the loop's envelope)",
     lambda: avscctl.simulate(LOOP, [0.0, 1.0], X0=avscctl.initial_state(
         LOOP, [0.3, 80.0]))),
    ("Envelope({'y': (2, 1)})",
     lambda: avscctl.simulation.Envelope({"y": (2.0, 1.0)})),
    ("closed_loop(..., envelope=3.0)",
     lambda: avscctl.closed_loop(cstr(), dsc([Z1, Z2], tau=0.02, **GAINS),
                                 sinusoid(order=1), envelope=3.0)),
    ("suggest_design(cstr(), ref, kind='pid')",
     lambda: avscctl.suggest_design(cstr(), sinusoid(order=1), "pid")),
    ("simulate(plant branching in Python on a state, backend='casadi')",
     lambda: avscctl.simulate(pure_feedback(
         [lambda xb, u: u if xb[0] > 0 else -u]), [0.0, 1.0], X0=[1.0],
         backend="casadi")),
    ("linearize(that plant, method='exact')",
     lambda: avscctl.linearize(pure_feedback(
         [lambda xb, u: u if xb[0] > 0 else -u]), ([1.0], [0.0]),
         method="exact")),
    ("simulate of x' = x^2 from 1 (blows up at t = 1)",
     lambda: avscctl.simulate(pure_feedback([lambda xb, u: xb[0] ** 2]),
                              np.linspace(0, 2, 21), X0=[1.0])),
    ("Scenario.replace(horizon=-1)",
     lambda: scenario("cstr-dsc").replace(horizon=-1.0)),
    ("scenario('cstr-pid')", lambda: scenario("cstr-pid")),
    ("apply_overrides(sc, {'design.k': [1, 2, 3]})",
     lambda: apply_overrides(scenario("cstr-dsc"), {"design.k": [1, 2, 3]})),
    ("apply_overrides(sc, {'design.kind': 'coupled'})",
     lambda: apply_overrides(scenario("cstr-dsc"),
                             {"design.kind": "coupled"})),
    ("apply_overrides(sc, {'design.networks.0.nodes': [2, 2, 2]})",
     lambda: apply_overrides(scenario("cstr-dsc"),
                             {"design.networks.0.nodes": [2, 2, 2]})),
    ("apply_overrides(sc, {'x0': [1]})",
     lambda: apply_overrides(scenario("cstr-dsc"), {"x0": [1]})),
    ("apply_overrides(sc, {'design.k[2]': 1})",
     lambda: apply_overrides(scenario("cstr-dsc"), {"design.k[2]": 1.0})),
    ("apply_overrides(sc, {'design.epsilon[0]': 1})",
     lambda: apply_overrides(scenario("cstr-dsc"),
                             {"design.epsilon[0]": 1.0})),
    ("parse_assignment('design.k')", lambda: parse_assignment("design.k")),
    ("load_experiment('missing.toml')",
     lambda: load_experiment("missing.toml")),
    ("Distribution.from_table(.., {'distribution': 'uniform', "
     "'relative': 1.5})",
     lambda: Distribution.from_table(
         "plant.Da", {"distribution": "uniform", "relative": 1.5})),
    ("pure_feedback([lambda xb, x2: np.array([x2, x2]), ..]).dynamics(..)",
     lambda: pure_feedback([lambda xb, x2: np.array([x2, x2]),
                            lambda xb, u: u]).dynamics(0, [0.1, 0.2], [1])),
    ("pure_feedback([lambda xb, x2: np.array([x2]), ..]).dynamics(..)",
     lambda: pure_feedback([lambda xb, x2: np.array([x2]),
                            lambda xb, u: u]).dynamics(0, [0.1, 0.2], [1])),
    ("pure_feedback([lambda xb, x2: xb[:1] + x2, ..]).dynamics(..) (xbar "
     "as a vector)",
     lambda: pure_feedback([lambda xb, x2: xb[:1] + x2,
                            lambda xb, u: u]).dynamics(0, [0.1, 0.2], [1])),
    ("pure_feedback([lambda xb, x2: [x2], ..]).evaluate(.., "
     "backend='casadi')",
     lambda: pure_feedback([lambda xb, x2: [x2], lambda xb, u: u]).evaluate(
         0, [0.1, 0.2], [1], backend="casadi")),
    ("pure_feedback([.., lambda xb, u, p: -p['MgL'] * np.sin(xb[0]) + u], "
     "params={'g': 9.8, 'b': 0.5}).dynamics(..)",
     lambda: pure_feedback(
         [lambda xb, x2: x2,
          lambda xb, u, p: -p["MgL"] * np.sin(xb[0]) + u],
         params={"g": 9.8, "b": 0.5}).dynamics(0, [0.1, 0.2], [1])),
    ("dsc([Z1, Z2, Z2], ..) (three networks for a second-order plant)",
     lambda: dsc([Z1, Z2, Z2], tau=0.02, **GAINS)),
    ("dsc([Z1, Z2], .., signs=(1, 0))",
     lambda: dsc([Z1, Z2], tau=0.02, signs=(1, 0), **GAINS)),
    ("closed_loop(pure_feedback(.., signs=(1, -1)), dsc(.., signs=(1, 1)), "
     "..)",
     lambda: avscctl.closed_loop(
         pure_feedback([lambda xb, x2: x2, lambda xb, u: -u],
                       signs=(1, -1)),
         dsc([Z1, Z2], tau=0.02, signs=(1, 1), **GAINS), sinusoid(order=1))),
    ("closed_loop(plant, design, ref, measured=['x[0]', 'speed'])",
     lambda: avscctl.closed_loop(cstr(), dsc([Z1, Z2], tau=0.02, **GAINS),
                                 sinusoid(order=1),
                                 measured=["x[0]", "speed"])),
    ("simulate(loop, T, X0, params={'step1_kk': 3})",
     lambda: avscctl.simulate(LOOP, [0, 1], X0=avscctl.initial_state(
         LOOP, [0.3, 1.5]), params={"step1_kk": 3.0})),
    ("simulate(loop, T, X0, params={'step1_k': -1})",
     lambda: avscctl.simulate(LOOP, [0, 1], X0=avscctl.initial_state(
         LOOP, [0.3, 1.5]), params={"step1_k": -1.0})),
    ("simulate(loop, T, X0, params={'step1_k': [1.0, 2.0]})",
     lambda: avscctl.simulate(LOOP, [0, 1], X0=avscctl.initial_state(
         LOOP, [0.3, 1.5]), params={"step1_k": [1.0, 2.0]})),
    ("simulate(loop, T, X0, params={'step1_k': lambda t: 2.0})",
     lambda: avscctl.simulate(LOOP, [0, 1], X0=avscctl.initial_state(
         LOOP, [0.3, 1.5]), params={"step1_k": _ramp_gain})),
    ("simulate(osc, linspace(0, 10, 101), X0, "
     "solve_ivp_kwargs={'max_step': 1e-7})",
     lambda: avscctl.simulate(_OSC, np.linspace(0, 10, 101), X0=[1.0, 0.0],
                              solve_ivp_kwargs={"max_step": 1e-7})),
    ("Perturbation('measurement_noise', {'sd': 0.01})",
     lambda: Perturbation("measurement_noise", {"sd": 0.01})),
    ("apply_overrides(cstr-dsc, {'perturbations.noise.std': [..]}) "
     "(no kind)",
     lambda: apply_overrides(scenario("cstr-dsc"), {
         "perturbations.noise.std": [0.1, 0.1, 0.1]})),
    ("high_gain_observer(3, 0.01, [1.0, 1.0, 5.0]) (not Hurwitz)",
     lambda: high_gain_observer(3, 0.01, [1.0, 1.0, 5.0])),
    ("high_gain_observer(2, 0.0)",
     lambda: high_gain_observer(2, 0.0)),
    ("closed_loop(cstr(), dsc design, ref, observer=high_gain_observer(2, "
     "0.1), measured=['speed'])",
     lambda: avscctl.closed_loop(cstr(), scenario("cstr-dsc").design,
                                 sinusoid(order=1),
                                 observer=high_gain_observer(2, 0.1),
                                 measured=["speed"])),
    ("Scenario(.., plant='mymodule:pendulum', ..)",
     lambda: scenario("cstr-dsc").replace(plant="mymodule:pendulum")),
    ("avscctl.plot(resp, ['speed'])",
     lambda: avscctl.plot(avscctl.simulate(LOOP, [0, 0.1], X0=avscctl.initial_state(
         LOOP, [0.3, 1.5])), ["speed"])),
    ("suggest_networks(resp, loop, margin=-1)",
     lambda: avscctl.suggest_networks(avscctl.simulate(
         LOOP, [0, 0.1], X0=avscctl.initial_state(LOOP, [0.3, 1.5])), LOOP,
         margin=-1.0)),
]

# Files the command-line cases read (written to a temporary directory).
FILES = {
    "bad.toml": 'scenario = "cstr-dsc"\nhorizon = \n',
    "unknown.toml": 'scenario = "cstr-dsc"\n[design]\nkk = 3\n',
    "type.toml": 'scenario = "cstr-dsc"\n[design]\nk = "big"\n',
    "noscenario.toml": "horizon = 1.0\n",
    "nosweep.toml": 'scenario = "cstr-dsc"\n',
    "emptygrid.toml": ('scenario = "cstr-dsc"\n[sweep.grid]\n'
                       '"design.k" = []\n'),
    "metric.toml": ('scenario = "cstr-dsc"\n[sweep]\nmetrics = ["speed"]\n'
                    '[sweep.grid]\n"design.k" = [1.0]\n'),
    "dist.toml": ('scenario = "shaft-dsc"\n[sweep.monte_carlo]\nruns = 4\n'
                  'seed = 1\nvary."plant.inertias" = {distribution = '
                  '"cauchy", relative = 0.3}\n'),
    "element.toml": ('scenario = "cstr-dsc"\n[sweep.grid]\n"design.k[2]" = '
                     '[1.0]\n'),
    "bothvary.toml": ('scenario = "cstr-dsc"\n[sweep.grid]\n"design.k" = '
                      '[1.0]\n"design.k[0]" = [2.0]\n'),
    # a user's system: no scenario to check a misspelt key against
    "horizn.toml": ('x0 = [0.2, 0.0]\nhorizn = 2.0\n[plant]\nfactory = '
                    '"cstr"\n'),
    "shortx0.toml": 'scenario = "third-order-dsc"\nx0 = [0.1]\n',
    # a design kind where a user's system needs a function
    "pendulum-kind.toml": ('x0 = [0.2, 0.0]\nhorizon = 1.0\n[plant]\n'
                           'factory = "cstr"\n[reference]\nfactory = '
                           '"sinusoid"\norder = 1\n[design]\nfactory = '
                           '"dsc"\n'),
}
# [tune] tables: a good one, and one mistake each
_TUNE = ('scenario = "cstr-dsc"\n[tune]\nobjectives = ["max_abs_error", '
         '"control_energy"]\n[tune.settings]\n"design.k" = {low = 0.5, '
         'high = 8.0, log = true}\n[tune.constraints]\nmax_abs_u = {max = '
         '200.0}\n')
FILES.update({
    "notune.toml": 'scenario = "cstr-dsc"\n',
    "tunesetting.toml": _TUNE.replace('"design.k"', '"design.kk"'),
    "tunerange.toml": _TUNE.replace("low = 0.5", "low = 8.0"),
    "tunelog.toml": _TUNE.replace("low = 0.5", "low = 0.0"),
    "tuneobjective.toml": _TUNE.replace('"control_energy"', '"energy"'),
    "tuneconstraint.toml": _TUNE.replace("max_abs_u", "peak_twist_2s"),
    "tuneperturbation.toml": _TUNE.replace('"control_energy"',
                                           '"control_energy@noise"'),
    "cstr-dsc.toml": 'scenario = "cstr-dsc"\n',
    "unsafe.toml": ('name = "unsafe"\nx0 = [0.0, 0.0]\nhorizon = 1.0\n'
                    '[plant]\nfactory = "os:system"\ncommand = "true"\n'
                    '[reference]\nfactory = "sinusoid"\n[design]\n'
                    'factory = "avscctl.plants:cstr"\n'),
})



def _sqlite(damage):
    """The bytes of a small SQLite database, damaged."""
    con = sqlite3.connect(":memory:")
    con.execute("CREATE TABLE t (x TEXT)")
    con.executemany("INSERT INTO t VALUES (?)", [("x" * 500,)] * 40)
    con.commit()
    data = con.serialize()
    if damage == "garbage page":
        return data[:3 * 4096] + random.Random(0).randbytes(4096) + \
            data[4 * 4096:]
    return bytes(100) + data[100:]                    # zeroed header


# stores: a tuning study's database, a sweep's table (name/NAME.db and
# name/NAME.csv under the --out directory)
_SWEEP = ('scenario = "cstr-dsc"\nhorizon = 0.5\nn_points = 51\n[sweep]\n'
          'metrics = ["max_abs_error", "max_abs_u"]\n[sweep.grid]\n'
          '"design.k" = [1.0, 2.0, 4.0]\n')
FILES.update({
    "store.toml": _TUNE,
    "textdb/store.db": "trial,value\n0,0.5\n",
    "zeroed/store.db": _sqlite("zeroed header"),
    "garbage/store.db": _sqlite("garbage page"),
    "table.toml": _SWEEP,
    "binary/table.csv": random.Random(1).randbytes(600),
    "othercsv/table.csv": "time,speed\n0.0,1.0\n",
    "twice.toml": _SWEEP.replace("[1.0, 2.0, 4.0]", "[1.0, 2.0, 1.0]"),
})

COMMANDS = [
    "run cstr-pid",
    "run cstr-dsc --set design.k=-1",
    "run cstr-dsc --set k=3",
    "run cstr-dsc --set design.k",
    "run cstr-dsc --set design.tau=[0.1,0.2]",
    "run cstr-dsc --horizon abc",
    "run bad.toml",
    "run unknown.toml",
    "run type.toml",
    "run noscenario.toml",
    "run horizn.toml",
    "run shortx0.toml",
    "run cstr-dsc --set x0=[0.1]",
    "run cstr-dsc --set design.k[2]=1",
    "run cstr-dsc --set perturbations.noise.sd=0.1",
    "run pendulum-kind.toml",
    "linearize cstr-pid",
    "sweep missing.toml",
    "sweep nosweep.toml",
    "sweep emptygrid.toml",
    "sweep metric.toml",
    "sweep dist.toml",
    "sweep element.toml",
    "sweep bothvary.toml",
    "tune notune.toml",
    "tune tunesetting.toml",
    "tune tunerange.toml",
    "tune tunelog.toml",
    "tune tuneobjective.toml",
    "tune tuneconstraint.toml",
    "tune tuneperturbation.toml",
    "tune store.toml --out textdb",
    "tune store.toml --out zeroed",
    "tune store.toml --out garbage",
    "tune store.toml --storage store.db",
    "sweep table.toml --out binary",
    "sweep table.toml --out othercsv",
    "sweep twice.toml",
    "design cstr-dsc.toml",
    "run unsafe.toml",
    "frob",
]


def command_rows():
    """Run each bad command line in a scratch directory; table rows."""
    rows = ["| command | exit | stderr |", "|---|---|---|"]
    with tempfile.TemporaryDirectory() as tmp, contextlib.chdir(tmp):
        for name, text in FILES.items():
            path = pathlib.Path(name)
            path.parent.mkdir(parents=True, exist_ok=True)
            if isinstance(text, bytes):
                path.write_bytes(text)
            else:
                path.write_text(text)
        for command in COMMANDS:
            err = io.StringIO()
            with contextlib.redirect_stderr(err), \
                    contextlib.redirect_stdout(io.StringIO()):
                try:
                    status = avscctl_main(command.split())
                except SystemExit as exit_:
                    status = exit_.code
            if status == 0:
                raise SystemExit(f"avscctl {command} did not fail")
            # the tuning study's database is named by its absolute path
            msg = err.getvalue().strip().replace(
                str(pathlib.Path(tmp).resolve()) + os.sep, "")
            msg = msg.replace("|", "\\|")
            rows.append(f"| `avscctl {command}` | {status} | {msg} |")
    return rows


# Damaged rows of a sweep table: cut short, glued, zeroed. What each line
# of the table becomes (lines[0] is the header).
DAMAGE = [
    ("a metric cell cut to its first 4 characters, every other cell intact",
     lambda lines: lines[:2] + [",".join(
         c[:4] if i == 2 else c for i, c in enumerate(lines[2].split(",")))]
     + lines[3:]),
    ("a row cut by a kill, the next row glued to it",
     lambda lines: lines[:2] + [lines[2][:12] + lines[3]]),
    ("a row cut by a kill, then a newline",
     lambda lines: lines[:2] + [lines[2][:12]] + lines[3:]),
    ("a row zeroed (a block lost in a crash)",
     lambda lines: lines[:2] + ["\0" * len(lines[2])] + lines[3:]),
]


def damage_rows():
    """Resume a finished sweep after each damage; table rows."""
    rows = ["| the table's damage | exit | warning |", "|---|---|---|"]
    with tempfile.TemporaryDirectory() as tmp, contextlib.chdir(tmp):
        pathlib.Path("table.toml").write_text(_SWEEP)
        spec = load_sweep("table.toml")
        run_sweep(spec, "whole/table.csv", workers=1, progress=False)
        lines = pathlib.Path("whole/table.csv").read_text().splitlines()
        for what, damage in DAMAGE:
            shutil.rmtree("out", ignore_errors=True)
            shutil.copytree("whole", "out")
            pathlib.Path("out/table.csv").write_text(
                "\n".join(damage(lines)) + "\n")
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always")
                run_sweep(spec, "out/table.csv", workers=1, progress=False)
            msg = "; ".join(str(w.message) for w in caught)
            rows.append(f"| {what} (`avscctl sweep table.toml --out out`) "
                        f"| 0 | {msg.replace('|', chr(92) + '|')} |")
    return rows


def _trust():
    # docs/trust.md, as this page's last section
    text = pathlib.Path(__file__).with_name("trust.md").read_text()
    return "#" + text.replace("\n## ", "\n### ")


def main(path=None):
    path = path or pathlib.Path(__file__).with_name("bad_inputs.md")
    np.seterr(all="ignore")          # the blow-up case overflows on purpose
    rows = ["| call | error | message |", "|---|---|---|"]
    for call, fn in CASES:
        try:
            fn()
        except Exception as err:  # noqa: BLE001 -- recording, not handling
            msg = str(err).replace("|", "\\|").replace("\n", " ")
            rows.append(f"| `{call}` | `{type(err).__name__}` | {msg} |")
        else:
            raise SystemExit(f"{call} did not fail")
    commands = command_rows()
    damaged = damage_rows()
    path.write_text("# Bad inputs and the errors they give\n\n"
                    "Generated by `python docs/bad_inputs.py`.\n\n"
                    "## Python calls\n\n" + "\n".join(rows) + "\n\n"
                    "## Command lines and files\n\n" + "\n".join(commands)
                    + "\n\n## Damaged rows of a sweep table\n\n"
                    "A damaged row is no error: it is dropped with a "
                    "warning, kept in `TABLE.damaged`, and its run is made "
                    "again, so the resumed sweep ends with the table of an "
                    "uninterrupted one (`avscctl.sweep.table`).\n\n"
                    + "\n".join(damaged) + "\n\n" + _trust())
    print(f"wrote {path} ({len(CASES)} calls, {len(COMMANDS)} commands)")


if __name__ == "__main__":
    main()

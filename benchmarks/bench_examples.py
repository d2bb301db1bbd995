"""Benchmark of `avscctl.simulate` on python-control's own example systems,
driven by inputs given as arrays (issue 24).

`bench_inputs.py` measures home-made loops; this script takes three loops
from python-control's ``examples/`` folder, built as the example builds
them (``ct.nlsys`` / ``NonlinearIOSystem`` blocks with the example's
functions, signal names and parameters, joined by ``ct.interconnect``),
and drives each with a time-varying input array:

* ``steering`` (``steering-gainsched.py``, its first, interconnected
  system): ``trajgen``, the gain-scheduled ``controller`` and the
  ``vehicle`` bicycle (steering saturation ``np.clip``); 3 states, 1001
  points over 10 s. The lateral reference is a lane change, a smooth step
  of 3.5 m between t = 3 and 7 s (``10 s^3 - 15 s^4 + 6 s^5``), the speed
  reference constant at 10 m/s. The example labels its two inputs
  ``inputs=['yref', 'vref']`` but routes them to ``trajgen.vref`` and
  ``trajgen.yref`` in that order, and simulates with ``[vref, yref]``: the
  labels and the routing are kept as they are, so the first row of U is
  the speed (labelled ``yref``) and the second the lateral position.
* ``pvtol-estimator`` (``pvtol-outputfbk.ipynb`` with ``pvtol.py``): the
  noisy PVTOL plant ``pvtol_noisy``, the extended-Kalman-filter-like
  ``estimator`` (6 state estimates and the 36 entries of the covariance P,
  with the Jacobian ``pvtol.A(x, u)``) and the LQR state feedback of
  ``ct.create_statefbk_iosystem(pvtol, K, estimator=estimator)`` (K from
  ``ct.lqr`` at the equilibrium ``ct.find_eqpt`` gives), interconnected as
  in the notebook: 48 states, 13 inputs, 14 outputs. T = ``linspace(0, 10,
  1000)`` as in the notebook; inputs xd, ud constant (the equilibrium), the
  disturbance V and sensor noise W from ``ct.white_noise(T, Qv)`` and
  ``ct.white_noise(T, Qw)`` after ``np.random.seed(117)`` (the notebook's
  seed); X0 the notebook's (plant at x0, estimate 0, P0 = I).
* ``cruise`` (``cruise-control.py``, its PI loop ``cruise_pi``): the
  ``vehicle`` (engine torque curve, gear ratios, rolling friction, drag,
  road slope) under the anti-windup PI ``control``; 2 states, 1001 points
  over the example's 30 s (the example uses 101). The road slope theta is
  the example's hill array (0 up to t = 5 s, then a ramp to 4 degrees over
  one second), vref 20 m/s and gear 4 as arrays, X0 the example's
  ``ct.find_operating_point``.

Adaptations of the examples, each the least that makes the block trace on
CasADi symbols (the compiled path calls the example's own functions on a
CasADi ``SX`` column; what the package says for the original construct is
quoted). None changes a value the example computes.

* Tuple unpacking of a signal vector, ``vref, yref = u`` (trajgen),
  ``ex, ey, etheta, vd, phid = u`` (controller), ``x, y, theta, ... = x``
  and ``F1, F2 = u`` (pvtol), ``F1, F2, dx, Dy, Nx, Ny, Nth = u``
  (pvtol_noisy output): written with indices, ``u[0], u[1]`` ("Did you
  expect numpy behaviour (looping over rows)? Use ca.array()"). Since
  session 9 a block that fails on CasADi columns is traced again on numpy
  arrays of scalar symbols, where unpacking and row-major ``.reshape``
  work (`avscctl.simulation.graph.call_on_symbols`): these two
  adaptations are kept so the timings stay comparable, not needed.
* steering controller, ``if vd != 0: phi = phid + ... / vd ... else: phi
  = phid``: the same two branches with ``np.where``, the divisor kept
  nonzero (``np.where(vd != 0, vd, 1.0)``) so that the branch not taken
  stays finite ("it branches in Python on a signal"). The vd = 0 branch
  cannot simply be dropped: python-control's own evaluation of the diagram
  (``InterconnectedSystem._compute_static_io``) starts from zero block
  inputs, so the controller sees vd = 0 at its first pass; a NaN there
  spreads through ``connect_map @ ylist`` to every signal and
  `input_output_response` stops with "algebraic loop detected".
* steering controller parameters ``latpole1``, ``latpole2`` (complex
  poles, ``-1/2 +- sqrt(-7)/2``): not declared in the block's ``params``
  (nor the interconnection's), so the law reads them with the example's
  own ``params.get('latpole1', -1/2 + sqrt(-7)/2)`` defaults: same values.
  Declared, they are complex parameters, which a symbol cannot hold: the
  block then takes the Python path, saying so ("parameter 'latpole1' is
  complex"; before session 9 ``simulate`` raised a TypeError there).
* pvtol.py's ``from math import sin, cos`` (and ``math.sin`` in
  cruise-control.py): ``np.sin``, ``np.cos`` (``math.sin`` of a symbol
  raises while the package traces: "float() of a signal on CasADi
  symbols"; the block takes the Python path).
* pvtol estimator, ``P = x[6:].reshape(6, 6)`` and ``np.hstack([xhatdot,
  Pdot.reshape(-1)])``: ``np.reshape(x[6:], (6, 6))`` and
  ``np.concatenate([xhatdot, np.reshape(Pdot, -1)])``, numpy's own
  (row-major) reshape, which CasADi's numpy dispatch honours ("SX.reshape()
  takes 2 positional arguments but 3 were given"; ``SX.reshape((6, 6))``
  is column-major, a transposed P, which the check against the Python plan
  rejects; ``np.hstack`` of CasADi columns fails with "Sparsity::horzcat:
  Mismatching number of rows").
* pvtol.py's ``pvtol`` is a ``control.flatsys.FlatSystem``; the notebook
  uses it for ``find_eqpt``, ``linearize``, its sizes and labels,
  ``pvtol.updfcn`` and ``pvtol.A`` only, so it is a plain ``ct.nlsys``
  with the same update, output, labels and parameters (the flat-output
  maps are left out).
* cruise vehicle: ``sign = lambda x: copysign(1, x)`` is ``np.sign`` (the
  same for v != 0; v stays near 20 m/s; copysign of a symbol gives a
  wrong constant, which the check against the Python plan finds); the gear
  lookup ``alpha[int(gear)-1]`` (gear is an input signal, "to_int not
  defined for SymbolicSX") is ``sum(a * (gear == n + 1) for n, a in
  enumerate(alpha))``, the same for integer gears.
* cruise PI, ``u_aw = kaw/ki * (...) if ki != 0 else 0`` (ki is a declared
  parameter, a symbol in the trace): ``np.where`` as for the steering
  controller.

Variants (as `bench_inputs.py`), the median wall time of `RUNS` runs each,
the variants interleaved (one run of each in turn, `RUNS` rounds, so that
load from other work on the machine falls on all of them):

* ``compiled_warm``: ``simulate(..., backend="casadi")``, rtol 1e-6, atol
  1e-8 (simulate's defaults), the trace and the integrator reused; every
  run takes a new input array (steering: another lane width; estimator:
  another noise seed; cruise: another hill height and start), one trace
  and one integrator serving them all;
* ``compiled_cold``: the same on a system built afresh (the example's
  blocks and interconnection, outside the timing) with the trace cache
  (`avscctl.simulation.compiled._cache`) emptied: plan, trace, its check
  against the Python plan, integrator build, solve, outputs;
* ``python``: ``simulate(..., backend="python")``, LSODA at the same rtol
  and atol;
* ``iop_matched``: ``control.input_output_response(...,
  solve_ivp_method="LSODA", solve_ivp_kwargs=dict(rtol=1e-6, atol=1e-8))``;
* ``iop_default``: `control.input_output_response` at python-control's
  defaults (RK45, rtol 1e-3, atol 1e-6);
* ``compiled_adams``: as ``compiled_warm`` with ``method="adams"``
  (CVODES' Adams-Moulton, fixed-point iteration: LSODA's non-stiff method,
  which LSODA itself runs on these loops), rtol 1e-6, atol 1e-8;
* ``compiled_adams_1e-7``: the same at rtol 1e-7, atol 1e-9, the accuracy
  LSODA reaches at 1e-6 on the estimator (CVODES' error control is
  looser there at equal tolerances).

Where the time goes (measured in session 9): on ``steering`` a warm call
is about 4 ms, 1.7 ms of it the CVODES solve (1.3 steps per input knot),
the rest the Python plan (each block's feedthrough found by tracing its
output function, on every call: the safe path), the kept trace's check
against it and the outputs. On ``pvtol-estimator`` the solve is the whole
cost and the noise input sets the step count: BDF takes 18 steps per knot
with Jacobians and sparse LU factorisations (0.42-0.43 s), LSODA 17671
steps (4.4-4.6 s, 260 us of Python per step); Adams without Jacobians
about 9600 steps in 0.06-0.1 s (the table: ``benchmarks/examples.csv``).

Every compiled run is checked to be compiled: warnings of
`CompiledPathWarning` are errors during it and ``response.backend`` must be
``"casadi"`` (the ``backend`` column).

Each variant's outputs, on the example's own input (the first array), are
compared with a reference, the Python path at rtol 1e-11, atol 1e-13:
``error`` is the largest difference over the range (ptp) of all outputs
(`bench_inputs.py`'s measure); ``error_each`` the largest over outputs of
each output's largest difference over its own range (stricter where one
output has a large range: the steering's x grows to 100 m). The script
also prints the compiled path at the reference tolerances against the
reference (two independent solvers). ``speedup`` is the variant's time
over ``compiled_warm``'s (above 1: the compiled path is faster).
`TARGETS` are the issue's "Must show": a compiled variant at least 20
times faster than ``iop_matched`` on ``steering`` (``compiled_warm``) and
``pvtol-estimator`` (``compiled_adams_1e-7``: the method LSODA runs there,
at the tolerance that gives LSODA's accuracy), its outputs the
reference's to 1e-6 of the range; each is printed as met or missed.

Run: ``python benchmarks/bench_examples.py [--runs N] [--csv PATH]
[--loops steering pvtol-estimator cruise]``; writes
``benchmarks/examples.csv`` by default.
"""

import argparse
import csv
import pathlib
import statistics
import time
import warnings
from cmath import sqrt
from math import pi

import control as ct
import numpy as np

from avscctl.simulation import compiled, simulate
from avscctl.simulation.backends import CompiledPathWarning
from avscctl.simulation.inputs import PiecewiseLinear

# The examples' code as python-control writes it (`l` for the wheelbase,
# unpacked signals left unused, mutable default params, np.random.seed):
# ruff: noqa: E741, F841, B006, NPY002

RUNS = 5
SOLVER = dict(rtol=1e-6, atol=1e-8)
REFERENCE = dict(rtol=1e-11, atol=1e-13)
HERE = pathlib.Path(__file__).resolve().parent
CSV = HERE / "examples.csv"

ADAMS = dict(method="adams", **SOLVER)
ADAMS_TIGHT = dict(method="adams", rtol=1e-7, atol=1e-9)

#: the issue's "Must show": (loop, variant, against, its speedup, error)
TARGETS = (("steering", "compiled_warm", "iop_matched", 20.0, 1e-6),
           ("pvtol-estimator", "compiled_adams_1e-7", "iop_matched", 20.0,
            1e-6))


def _where(cond, a, b):
    # a Python branch on a signal, as np.where (floats and CasADi symbols)
    return np.where(cond, a, b)


# --------------------------------------------------------------------------
# steering-gainsched.py
# --------------------------------------------------------------------------

def steering():
    """steering-gainsched.py's interconnected system (trajgen, controller,
    vehicle) and a lane change: ``(build, T, inputs, X0)``."""

    def build():
        def vehicle_update(t, x, u, params):
            # Get the parameters for the model
            l = params.get('wheelbase', 3.)         # vehicle wheelbase
            phimax = params.get('maxsteer', 0.5)    # max steering angle (rad)

            # Saturate the steering input
            phi = np.clip(u[1], -phimax, phimax)

            # Return the derivative of the state
            return np.array([
                np.cos(x[2]) * u[0],            # xdot = cos(theta) v
                np.sin(x[2]) * u[0],            # ydot = sin(theta) v
                (u[0] / l) * np.tan(phi)        # thdot = v/l tan(phi)
            ])

        def vehicle_output(t, x, u, params):
            return x                            # return x, y, theta

        vehicle = ct.nlsys(
            vehicle_update, vehicle_output, states=3, name='vehicle',
            inputs=('v', 'phi'), outputs=('x', 'y', 'theta'),
            params={'wheelbase': 3, 'maxsteer': 0.5})

        def control_output(t, x, u, params):
            # Get the controller parameters
            longpole = params.get('longpole', -2.)
            latpole1 = params.get('latpole1', -1/2 + sqrt(-7)/2)
            latpole2 = params.get('latpole2', -1/2 - sqrt(-7)/2)
            l = params.get('wheelbase', 3)

            # Extract the system inputs (adapted: indices, not unpacking)
            ex, ey, etheta, vd, phid = u[0], u[1], u[2], u[3], u[4]

            # Determine the controller gains
            alpha1 = -np.real(latpole1 + latpole2)
            alpha2 = np.real(latpole1 * latpole2)

            # Compute and return the control law
            v = -longpole * ex          # Note: no feedfwd
            # (adapted) the example's `if vd != 0: ... else: phi = phid`
            moving = vd != 0
            vd_ = _where(moving, vd, 1.0)
            phi = _where(moving, phid + (alpha1 * l) / vd_ * ey
                         + (alpha2 * l) / vd_ * etheta, phid)

            return np.array([v, phi])

        controller = ct.nlsys(
            None, control_output, name='controller',        # static system
            inputs=('ex', 'ey', 'etheta', 'vd', 'phid'),    # system inputs
            outputs=('v', 'phi'),                           # system outputs
            # (adapted: the complex latpole1, latpole2 left to the law's
            # defaults, the same values)
            params={'longpole': -2, 'wheelbase': 3})

        def trajgen_output(t, x, u, params):
            vref, yref = u[0], u[1]     # (adapted: indices)
            return np.array([vref * t, yref, 0, vref, 0])

        trajgen = ct.nlsys(
            None, trajgen_output, name='trajgen',
            inputs=('vref', 'yref'),
            outputs=('xd', 'yd', 'thetad', 'vd', 'phid'))

        return ct.interconnect(
            (trajgen, controller, vehicle), name='steering',
            connections=(
                ['controller.ex', 'trajgen.xd', '-vehicle.x'],
                ['controller.ey', 'trajgen.yd', '-vehicle.y'],
                ['controller.etheta', 'trajgen.thetad', '-vehicle.theta'],
                ['controller.vd', 'trajgen.vd'],
                ['controller.phid', 'trajgen.phid'],
                ['vehicle.v', 'controller.v'],
                ['vehicle.phi', 'controller.phi']
            ),
            inplist=['trajgen.vref', 'trajgen.yref'],
            inputs=['yref', 'vref'],            # (sic: see the docstring)
            outlist=['vehicle.x', 'vehicle.y', 'vehicle.theta',
                     'controller.v', 'controller.phi'],
            outputs=['x', 'y', 'theta', 'v', 'phi'],
            params=trajgen.params | vehicle.params | controller.params,
        )

    T = np.linspace(0, 10, 1001)
    vref = 10.0

    def inputs(k):
        # a lane change of 3.5 m between 3 and 7 s (k = 0), else of another
        # width; rows in the example's order: [vref, yref]
        width = 3.5 if k == 0 else 3.0 + np.random.default_rng(k).uniform()
        s = np.clip((T - 3.0) / 4.0, 0, 1)
        yref = width * (10 * s ** 3 - 15 * s ** 4 + 6 * s ** 5)
        return np.vstack([vref * np.ones(T.size), yref])
    return build, T, inputs, np.zeros(3)


# --------------------------------------------------------------------------
# pvtol.py and pvtol-outputfbk.ipynb
# --------------------------------------------------------------------------

def _pvtol_update(t, x, u, params):
    # Get the parameter values
    m = params.get('m', 4.)             # mass of aircraft
    J = params.get('J', 0.0475)         # inertia around pitch axis
    r = params.get('r', 0.25)           # distance to center of force
    g = params.get('g', 9.8)            # gravitational constant
    c = params.get('c', 0.05)           # damping factor (estimated)

    # Get the inputs and states (adapted: indices)
    x, y, theta, xdot, ydot, thetadot = x[0], x[1], x[2], x[3], x[4], x[5]
    F1, F2 = u[0], u[1]

    # Constrain the inputs
    F2 = np.clip(F2, 0, 1.5 * m * g)
    F1 = np.clip(F1, -0.1 * F2, 0.1 * F2)

    # Dynamics (adapted: np.cos, np.sin for math's)
    xddot = (F1 * np.cos(theta) - F2 * np.sin(theta) - c * xdot) / m
    yddot = (F1 * np.sin(theta) + F2 * np.cos(theta) - m * g - c * ydot) / m
    thddot = (r * F1) / J

    return np.array([xdot, ydot, thetadot, xddot, yddot, thddot])


def _pvtol_output(t, x, u, params):
    return x


def _noisy_update(t, x, u, params):
    # Get the inputs (adapted: indices)
    F1, F2, Dx, Dy = u[0], u[1], u[2], u[3]

    # Get the system response from the original dynamics
    xdot, ydot, thetadot, xddot, yddot, thddot = \
        _pvtol_update(t, x, u[0:2], params)

    # Get the parameter values we need
    m = params.get('m', 4.)             # mass of aircraft

    # Now add the disturbances
    xddot += Dx / m
    yddot += Dy / m

    return np.array([xdot, ydot, thetadot, xddot, yddot, thddot])


def _noisy_output(t, x, u, params):
    F1, F2, dx, Dy, Nx, Ny, Nth = (u[0], u[1], u[2], u[3], u[4], u[5],
                                   u[6])   # (adapted: indices)
    return x + np.array([Nx, Ny, Nth, 0, 0, 0])


def pvtol_noisy_A(x, u, params={}):
    # Get the parameter values we need
    m = params.get('m', 4.)             # mass of aircraft
    c = params.get('c', 0.05)           # damping factor (estimated)

    # Get the angle and compute sine and cosine (adapted: numpy's)
    theta = x[2]
    cth, sth = np.cos(theta), np.sin(theta)

    # Return the linearized dynamics matrix
    return np.array([
        [0, 0, 0, 1, 0, 0],
        [0, 0, 0, 0, 1, 0],
        [0, 0, 0, 0, 0, 1],
        [0, 0, (-u[0] * sth - u[1] * cth)/m, -c/m, 0, 0],
        [0, 0, (u[0] * cth - u[1] * sth)/m, 0, -c/m, 0],
        [0, 0, 0, 0, 0, 0]
    ])


def _pvtol_systems():
    """pvtol.py's ``pvtol`` (an nlsys here: see the docstring) and
    ``pvtol_noisy``."""
    pvtol = ct.nlsys(
        _pvtol_update, _pvtol_output, name='pvtol',
        states=[f'x{i}' for i in range(6)],
        inputs=['F1', 'F2'],
        outputs=[f'x{i}' for i in range(6)],
        params={'m': 4., 'J': 0.0475, 'r': 0.25, 'g': 9.8, 'c': 0.05})
    pvtol.A = pvtol_noisy_A
    pvtol_noisy = ct.NonlinearIOSystem(
        _noisy_update, _noisy_output, name="pvtol_noisy",
        states=[f'x{i}' for i in range(6)],
        inputs=['F1', 'F2'] + ['Dx', 'Dy'] + ['Nx', 'Ny', 'Nth'],
        outputs=pvtol.state_labels)
    return pvtol, pvtol_noisy


def pvtol_estimator():
    """pvtol-outputfbk.ipynb's closed loop (pvtol_noisy, estimator, LQR
    state feedback) with its noise arrays: ``(build, T, inputs, X0)``."""
    pvtol, _ = _pvtol_systems()
    # The notebook's design: equilibria, linearization, LQR gain
    xe, ue = ct.find_eqpt(
        pvtol, np.zeros(pvtol.nstates),
        np.zeros(pvtol.ninputs), [0, 0, 0, 0, 0, 0],
        iu=range(2, pvtol.ninputs), iy=[0, 1])
    x0, u0 = ct.find_eqpt(
        pvtol, np.zeros(pvtol.nstates),
        np.zeros(pvtol.ninputs), np.array([2, 1, 0, 0, 0, 0]),
        iu=range(2, pvtol.ninputs), iy=[0, 1])
    pvtol_lin = pvtol.linearize(xe, ue)
    A, B = pvtol_lin.A, pvtol_lin.B
    Qv = np.diag([1e-2, 1e-2])
    Qw = np.array([[2e-4, 0, 1e-5], [0, 2e-4, 1e-5], [1e-5, 1e-5, 1e-4]])
    Qwinv = np.linalg.inv(Qw)
    P0 = np.eye(pvtol.nstates)
    Qx = np.diag([100, 10, (180/np.pi) / 5, 0, 0, 0])
    Qu = np.diag([10, 1])
    K, _, _ = ct.lqr(A, B, Qx, Qu)
    F = np.array([[0, 0], [0, 0], [0, 0], [1, 0], [0, 1], [0, 0]])
    C = np.eye(3, 6)

    def build():
        pvtol, pvtol_noisy = _pvtol_systems()

        def estimator_update(t, x, u, params):
            # Extract the states of the estimator (adapted: np.reshape)
            xhat = x[0:pvtol.nstates]
            P = np.reshape(x[pvtol.nstates:], (pvtol.nstates, pvtol.nstates))

            # Extract the inputs to the estimator
            y = u[0:3]                  # just grab the first three outputs
            u = u[3:5]                  # get the inputs that were applied

            # Compute the linearization at the current state
            A = pvtol.A(xhat, u)        # A matrix depends on current state

            # Compute the optimal again
            L = P @ C.T @ Qwinv

            # Update the state estimate
            xhatdot = pvtol.updfcn(t, xhat, u, params) - L @ (C @ xhat - y)

            # Update the covariance
            Pdot = A @ P + P @ A.T - P @ C.T @ Qwinv @ C @ P + F @ Qv @ F.T

            # Return the derivative (adapted: np.concatenate, np.reshape)
            return np.concatenate([xhatdot, np.reshape(Pdot, -1)])

        estimator = ct.NonlinearIOSystem(
            estimator_update, lambda t, x, u, params: x[0:pvtol.nstates],
            states=pvtol.nstates + pvtol.nstates**2,
            inputs=pvtol_noisy.state_labels[0:3]
            + pvtol_noisy.input_labels[0:pvtol.ninputs],
            outputs=[f'xh{i}' for i in range(pvtol.nstates)],
        )
        statefbk, _ = ct.create_statefbk_iosystem(pvtol, K,
                                                  estimator=estimator)
        return ct.interconnect(
            [pvtol_noisy, statefbk, estimator],
            inplist=statefbk.input_labels[0:pvtol.ninputs + pvtol.nstates]
            + pvtol_noisy.input_labels[pvtol.ninputs:],
            inputs=statefbk.input_labels[0:pvtol.ninputs + pvtol.nstates]
            + pvtol_noisy.input_labels[pvtol.ninputs:],
            outlist=pvtol.output_labels + statefbk.output_labels
            + estimator.output_labels,
            outputs=pvtol.output_labels + statefbk.output_labels
            + estimator.output_labels)

    Tf = 10
    T = np.linspace(0, Tf, 1000)

    def inputs(k):
        # the notebook's noise (seed 117) for k = 0, another seed else
        np.random.seed(117 + k)
        V = ct.white_noise(T, Qv)
        W = ct.white_noise(T, Qw)
        return np.vstack([
            np.outer(xe, np.ones_like(T)),      # xd
            np.outer(ue, np.ones_like(T)),      # ud
            V, W                                # disturbances and noise
        ])
    X0 = np.hstack([x0, np.zeros(pvtol.nstates), P0.reshape(-1)])
    return build, T, inputs, X0


# --------------------------------------------------------------------------
# cruise-control.py
# --------------------------------------------------------------------------

def _vehicle_update(t, x, u, params={}):
    """Vehicle dynamics for cruise control system (cruise-control.py)."""
    sign = np.sign          # (adapted: np.sign for math.copysign(1, x))

    # Set up the system parameters
    m = params.get('m', 1600.)
    g = params.get('g', 9.8)
    Cr = params.get('Cr', 0.01)
    Cd = params.get('Cd', 0.32)
    rho = params.get('rho', 1.3)
    A = params.get('A', 2.4)
    alpha = params.get(
        'alpha', [40, 25, 16, 12, 10])      # gear ratio / wheel radius

    # Define variables for vehicle state and inputs
    v = x[0]                           # vehicle velocity
    throttle = np.clip(u[0], 0, 1)     # vehicle throttle
    gear = u[1]                        # vehicle gear
    theta = u[2]                       # road slope

    # Force generated by the engine (adapted: alpha[int(gear)-1] as a sum
    # over the gears, gear an input signal)
    alpha_n = sum(a * (gear == n + 1) for n, a in enumerate(alpha))
    omega = alpha_n * v                 # engine angular speed
    F = alpha_n * _motor_torque(omega, params) * throttle

    # Disturbance forces (adapted: np.sin for math.sin)
    Fg = m * g * np.sin(theta)
    Fr = m * g * Cr * sign(v)
    Fa = 1/2 * rho * Cd * A * abs(v) * v

    # Final acceleration on the car
    Fd = Fg + Fr + Fa
    dv = (F - Fd) / m

    return dv


def _motor_torque(omega, params={}):
    # Set up the system parameters
    Tm = params.get('Tm', 190.)             # engine torque constant
    omega_m = params.get('omega_m', 420.)   # peak engine angular speed
    beta = params.get('beta', 0.4)          # peak engine rolloff

    return np.clip(Tm * (1 - beta * (omega/omega_m - 1)**2), 0, None)


def _pi_update(t, x, u, params={}):
    # Get the controller parameters that we need
    ki = params.get('ki', 0.1)
    kaw = params.get('kaw', 2)  # anti-windup gain

    # Assign variables for inputs and states (for readability)
    v = u[0]                    # current velocity
    vref = u[1]                 # reference velocity

    # Compute the nominal controller output (needed for anti-windup)
    u_a = _pi_output(t, x, u, params)

    # Compute anti-windup compensation (scale by ki to account for
    # structure); adapted: the example's `... if ki != 0 else 0`
    nonzero = ki != 0
    ki_ = _where(nonzero, ki, 1.0)
    u_aw = _where(nonzero, kaw/ki_ * (np.clip(u_a, 0, 1) - u_a), 0)

    # State is the integrated error, minus anti-windup compensation
    return (vref - v) + u_aw


def _pi_output(t, x, u, params={}):
    # Get the controller parameters that we need
    kp = params.get('kp', 0.5)
    ki = params.get('ki', 0.1)

    # Assign variables for inputs and states (for readability)
    v = u[0]                    # current velocity
    vref = u[1]                 # reference velocity
    z = x[0]                    # integrated error

    # PI controller
    return kp * (vref - v) + ki * z


def _hill(T, height_deg=4.0, start=5.0):
    # the example's theta_hill (a list comprehension over T)
    return np.array([
        0 if t <= start else
        height_deg/180. * pi * (t-start) if t <= start + 1 else
        height_deg/180. * pi for t in T])


def cruise():
    """cruise-control.py's PI cruise control (``cruise_pi``) over the
    example's hill: ``(build, T, inputs, X0)``."""

    def build():
        vehicle = ct.NonlinearIOSystem(
            _vehicle_update, None, name='vehicle',
            inputs=('u', 'gear', 'theta'), outputs=('v'), states=('v'))
        control_pi = ct.NonlinearIOSystem(
            _pi_update, _pi_output, name='control',
            inputs=['v', 'vref'], outputs=['u'], states=['z'],
            params={'kp': 0.5, 'ki': 0.1})
        return ct.InterconnectedSystem(
            (vehicle, control_pi), name='cruise',
            connections=[
                ['vehicle.u', 'control.u'],
                ['control.v', 'vehicle.v']],
            inplist=['control.vref', 'vehicle.gear', 'vehicle.theta'],
            outlist=['control.u', 'vehicle.v'], outputs=['u', 'v'])

    T = np.linspace(0, 30, 1001)
    vref = 20 * np.ones(T.shape)
    gear = 4 * np.ones(T.shape)
    theta0 = np.zeros(T.shape)
    X0, U0, Y0 = ct.find_operating_point(
        build(), [vref[0], 0], [vref[0], gear[0], theta0[0]],
        y0=[0, vref[0]], iu=[1, 2], iy=[1], return_outputs=True)

    def inputs(k):
        # the example's 4-degree hill at 5 s (k = 0), else 3 to 5 degrees
        # starting between 4 and 6 s
        if k == 0:
            hill = _hill(T)
        else:
            rng = np.random.default_rng(k)
            hill = _hill(T, 3.0 + 2.0 * rng.uniform(),
                         4.0 + 2.0 * rng.uniform())
        return np.vstack([vref, gear, hill])
    return build, T, inputs, np.asarray(X0, dtype=float)


LOOPS = {"steering": steering, "pvtol-estimator": pvtol_estimator,
         "cruise": cruise}


# --------------------------------------------------------------------------
# measurement
# --------------------------------------------------------------------------

def compiled_run(sys, T, U, X0, **options):
    """``simulate(..., backend="casadi")``, checked to be compiled: a
    CompiledPathWarning is an error, and the response must say
    ``backend == "casadi"``."""
    with warnings.catch_warnings():
        warnings.simplefilter("error", CompiledPathWarning)
        resp = simulate(sys, T, U, X0, backend="casadi", **options)
    if resp.backend != "casadi":
        raise AssertionError(f"{sys.name}: the compiled run took the "
                             f"{resp.backend!r} backend")
    return resp


def errors(outputs, ref):
    """``(error, error_each)``: the largest difference over the range of
    all outputs, and the largest over outputs of each one's over its own
    range."""
    diff = np.abs(np.asarray(outputs) - ref)
    each = diff.max(axis=1) / np.maximum(np.ptp(ref, axis=1),
                                         np.finfo(float).tiny)
    return float(diff.max() / np.ptp(ref)), float(each.max())


def measure(name, runs):
    """The variants' times and errors on one loop, and notes."""
    build, T, inputs, X0 = LOOPS[name]()
    sys = build()
    arrays = [inputs(k) for k in range(runs + 1)]
    U = arrays[0]
    start = time.perf_counter()
    ref = simulate(sys, T, U, X0, backend="python", **REFERENCE).outputs
    ref_seconds = time.perf_counter() - start
    tight = compiled_run(sys, T, U, X0, **REFERENCE).outputs
    notes = [f"{name}: reference (Python path, rtol 1e-11, atol 1e-13) "
             f"{ref_seconds:.2f} s; the compiled path at the same "
             f"tolerances differs from it by {errors(tight, ref)[0]:.1e} of "
             f"the range"]
    for warm_up in (SOLVER, ADAMS, ADAMS_TIGHT):
        compiled_run(sys, T, arrays[-1], X0, **warm_up)
    fresh = {}

    def cold_setup(k):
        compiled._cache.clear()
        fresh[k] = build()

    variants = {
        "compiled_warm": (None, lambda k: compiled_run(
            sys, T, arrays[k], X0, **SOLVER)),
        "compiled_cold": (cold_setup, lambda k: compiled_run(
            fresh.pop(k), T, U, X0, **SOLVER)),
        "python": (None, lambda k: simulate(sys, T, U, X0, backend="python",
                                            **SOLVER)),
        "iop_matched": (None, lambda k: ct.input_output_response(
            sys, T, U, X0, solve_ivp_method="LSODA",
            solve_ivp_kwargs=dict(SOLVER))),
        "iop_default": (None, lambda k: ct.input_output_response(
            sys, T, U, X0)),
        "compiled_adams": (None, lambda k: compiled_run(
            sys, T, arrays[k], X0, **ADAMS)),
        "compiled_adams_1e-7": (None, lambda k: compiled_run(
            sys, T, arrays[k], X0, **ADAMS_TIGHT)),
    }
    times = {v: [] for v in variants}
    first = {}
    for k in range(runs):                   # interleaved rounds
        for variant, (setup, run) in variants.items():
            if setup is not None:
                setup(k)
            begin = time.perf_counter()
            resp = run(k)
            times[variant].append(time.perf_counter() - begin)
            if k == 0:                      # (every k = 0 run is on U)
                first[variant] = resp
    knots = PiecewiseLinear(T, U).stops.size
    rows = []
    for variant in variants:
        resp = first[variant]
        error, each = errors(resp.outputs, ref)
        rows.append(dict(loop=name, states=sys.nstates, points=T.size,
                         knots=knots, variant=variant,
                         backend=getattr(resp, "backend", "python-control"),
                         runs=runs, seconds=statistics.median(times[variant]),
                         error=error, error_each=each))
    warm = rows[0]["seconds"]
    for row in rows:
        row["speedup"] = row["seconds"] / warm
    return rows, notes


def check_targets(rows):
    """Lines saying whether each of `TARGETS` is met."""
    lines = []
    for loop, variant, against, factor, tol in TARGETS:
        by = {r["variant"]: r for r in rows if r["loop"] == loop}
        if not by:
            continue
        speedup = by[against]["seconds"] / by[variant]["seconds"]
        error = by[variant]["error"]
        ok = speedup >= factor and error <= tol
        lines.append(f"target {loop}: {variant} {speedup:.1f}x faster "
                     f"than {against} (>= {factor:g}x: "
                     f"{'met' if speedup >= factor else 'MISSED'}), error "
                     f"{error:.1e} of the range (<= {tol:g}: "
                     f"{'met' if error <= tol else 'MISSED'}) -> "
                     f"{'MET' if ok else 'MISSED'}")
    return lines


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=RUNS)
    parser.add_argument("--csv", default=str(CSV),
                        help="write the table to this file")
    parser.add_argument("--loops", nargs="*", default=list(LOOPS),
                        choices=list(LOOPS))
    args = parser.parse_args()
    rows, notes = [], []
    print(f"{'loop':16s} {'variant':20s} {'backend':>14s} {'seconds':>9s} "
          f"{'speedup':>8s} {'error':>9s} {'error_each':>10s}")
    with warnings.catch_warnings():
        # (the examples' float laws warn on the first pass of
        # python-control's diagram evaluation; compiled runs turn
        # CompiledPathWarning into an error themselves)
        warnings.simplefilter("ignore")
        with np.errstate(all="ignore"):
            for name in args.loops:
                found, said = measure(name, args.runs)
                notes += said
                for row in found:
                    rows.append(row)
                    print(f"{row['loop']:16s} {row['variant']:20s} "
                          f"{row['backend']:>14s} {row['seconds']:9.4f} "
                          f"{row['speedup']:8.1f} {row['error']:9.1e} "
                          f"{row['error_each']:10.1e}", flush=True)
            for line in notes + check_targets(rows):
                print(line)
            with open(args.csv, "w", newline="") as f:
                writer = csv.DictWriter(f, fieldnames=list(rows[0]))
                writer.writeheader()
                writer.writerows(rows)
            print(f"wrote {args.csv}")


if __name__ == "__main__":
    main()

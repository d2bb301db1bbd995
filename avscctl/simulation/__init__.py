"""Simulation of python-control systems (`simulate`).

`simulate` is python-control's `input_output_response` front end: its
arguments read and checked, the run handed to a backend (`backends`: the
compiled path, `casadi_backend`, the whole loop traced into one CasADi
function and integrated by CVODES with its exact sparse Jacobian; the
Python path, `python_backend`, each block evaluated once per derivative
call by the loop's `plan`, driven by LSODA or `solve_ivp`), and the
response built and judged: finite, inside the loop's envelope.
"""

import contextlib
from collections.abc import Mapping

import control as ct
import numpy as np

from .. import _checks, _pycontrol
from .arguments import (METHODS, check_input_elements, check_options,
                        check_output_size, check_params, default_tolerances,
                        evaluation_grid, given_tolerances,
                        initial_state_vector, read_aliases, sized,
                        solver_options, t_eval_option, u_shape_message)
from .backends import (FALLBACK_BUDGET, REFUSED, CompiledPathWarning, Request,
                       TraceMismatchWarning, backend_names, run)
from .envelope import Envelope
from .inputs import (PiecewiseLinear, _input_array, _input_function,
                     _interpolate, _n_inputs, _stack_inputs, _time_points)
from .plan import AlgebraicLoopError, Plan
from .sampled import SampledBlock, sampled

__all__ = ["simulate", "SimulationError", "CompiledPathWarning",
           "TraceMismatchWarning", "BACKENDS", "drop_in",
           "AlgebraicLoopError", "sampled", "SampledBlock", "Envelope"]

# how many drop_in blocks are open (their failures say python-control's
# words first)
_DROP_IN = [0]

#: The built-in backends of `simulate` (`backends.backend_names` lists
#: those registered since).
BACKENDS = ("auto", "linear", "casadi", "python")


class SimulationError(RuntimeError):
    """A simulation stopped before the last time point.

    Raised by `simulate` when the solver fails, a state or output becomes
    NaN or infinite, or a signal leaves its bound (the loop's envelope: a
    divergence).

    Parameters
    ----------
    message : str
        What stopped the run, and when.
    response : control.TimeResponseData
        The response up to the last time point where every state and
        output was finite, with ``success=False``.
    time : float
        Time at which the run stopped.

    Attributes
    ----------
    response : control.TimeResponseData
    time : float
    """

    def __init__(self, message, response, time):
        super().__init__(message)
        self.response = response
        self.time = time


def _max_step_hint(max_step, T, reason=""):
    """What a failure owes to `max_step` ('' when nothing): a limit that
    alone asks for more steps than any budget allows ('' too where the
    `reason` is already the refusal of it, `backends.budget_refusal`)."""
    steps = (T[-1] - T[0]) / max_step
    if not steps > FALLBACK_BUDGET or reason.startswith(REFUSED):
        return ""
    return (f"; max_step = {max_step:g} alone asks for {steps:.3g} steps "
            f"over [{T[0]:g}, {T[-1]:g}]: raise max_step, or leave it at "
            f"inf and set rtol, atol instead")


def _envelope(sys, bound, plan, T, X0, U):
    """The resolved envelope of the run (None: no bound), checked at the
    initial point."""
    if bound is None:
        bound = getattr(sys, "envelope", None)
    if bound is None or bound is False:
        return None
    if isinstance(bound, Mapping):
        bound = Envelope(bound)
    elif not isinstance(bound, Envelope):
        bound = Envelope.on_states(sys, _checks.positive("bound", bound))
    envelope = bound.resolve(sys)
    if not envelope:
        return None
    Y0 = plan.outputs(T[:1], X0[:, None], U[:, :1])
    hit = envelope.first_violation(X0[:, None], Y0)
    if hit is not None:
        value = envelope.values(X0[:, None], Y0)[hit[1], 0]
        raise ValueError(f"X0 must lie within the bound: at t = {T[0]:g} "
                         f"{envelope.names[hit[1]]} = {value:.4g} is outside "
                         f"{envelope.describe(hit[1])}")
    return envelope


def simulate(sys, timepts=None, inputs=0.0, initial_state=0.0, params=None,
             ignore_errors=False, transpose=False, return_states=False,
             squeeze=None, solve_ivp_kwargs=None, evaluation_times="T", *,
             backend="auto", method=None, rtol=None, atol=None,
             max_step=None, bound=None, jit=False, blas_threads=1,
             **kwargs):
    """Simulate a python-control system: compiled, or each block once per
    derivative call.

    A faster `control.input_output_response` for continuous-time systems,
    on one of two paths:

    * **compiled** (``backend="casadi"``): the whole interconnection is
      traced once into one CasADi function (`avscctl.law.LawSystem` blocks
      from their laws, `StateSpace` blocks from their matrices, other
      blocks from their own functions where they run on symbols, CasADi
      columns or else numpy arrays of scalar symbols; the trace is
      checked against the Python path at two points) and
      integrated in C by CVODES (or IDAS) with the exact sparse Jacobian.
      Parameters are symbols of the trace, so it is made once per loop
      structure and reused for new parameter values.
    * **Python** (``backend="python"``): the blocks of an interconnection
      are put in dependency order once, and each derivative call evaluates
      every block's output and right-hand side once, instead of iterating
      over the whole diagram; LSODA by default.

    ``backend="auto"`` (the default) solves a continuous-time `StateSpace`
    system (an interconnection of linear blocks included) exactly
    (``backend="linear"``: the matrix exponential over each interval of
    `timepts`, the input linear between them, so the answer is the same
    on any grid and a smooth function of the inputs, as optimisers that
    difference the simulation need); it takes the compiled path when
    CasADi is installed, every block traces and `method` is None or a
    CasADi method (`U` given as arrays included: linear between the time
    points, as python-control's, integrated exactly piece by piece; with
    sampled blocks the time points must be sample instants); otherwise
    the Python path, saying once (a
    `CompiledPathWarning`) which block did not trace or why the path was
    not taken. The paths agree to the solver tolerance.

    On the Python path blocks are taken to
    be functions of ``(t, x, u)`` and their parameters, as python-control's
    iteration also takes them: a source (no states, no inputs) is evaluated
    once per time, and a block with a ``fast_law`` that the solver's
    Jacobian column did not move reuses its result.

    A block has direct feedthrough when its output depends on its input.
    That is never guessed: it is read from the block's attribute
    ``direct_feedthrough`` (declared by every avscctl block; set it on
    your own), from ``D != 0`` of a `StateSpace`, from a missing output
    function (the outputs are the states), or exactly from the output
    function traced on CasADi symbols (does the expression depend on
    u?). A block that none of these settles is taken to have feedthrough.
    Blocks without feedthrough (states only, like the plants) break the
    cycles of a feedback loop; a cycle without one is an algebraic loop,
    refused by name (`AlgebraicLoopError`, a `RuntimeError` as in
    python-control).

    Two optional block attributes make a block cheaper to evaluate; the
    step, filter and plant blocks of avscctl have both:

    * ``fast_law(t, x, u, params) -> (y, dx)``: the block's output and
      state derivative at one point, from lists of floats, equal to its
      output and update functions (``u`` None: the output only, asked of a
      block without feedthrough). Called once per block and derivative
      call instead of the two functions on ndarrays. Its results may be
      kept and reused (see above), so it must return new lists each call
      and must not change its arguments.
    * ``vectorized_output = True``: the output function takes columns of
      points (``t`` of shape (N,), ``x`` (nstates, N), ``u`` (ninputs, N))
      and returns (noutputs, N); the outputs at the N time points are then
      one call.

    Parameters
    ----------
    sys : control.NonlinearIOSystem
        An `InterconnectedSystem` (as from `avscctl.closed_loop`), or a
        single system (`NonlinearIOSystem`, `StateSpace`); continuous time.
        Sizes python-control leaves undeclared (an ``nlsys`` built without
        ``states=`` or ``outputs=``) are taken from `initial_state`,
        `inputs` and the output function, as `input_output_response` does.
    timepts (or T) : array_like, shape (N,)
        Strictly increasing time points, at least 2: the times of the
        response and of the samples of `inputs`.
    inputs (or U) : float or array_like
        External inputs, as `input_output_response` takes them: a scalar
        for every input; a vector of one value per input (constant); an
        array of shape (ninputs, N) sampled at `timepts` and linearly
        interpolated between samples; or a list mixing scalars, vectors and
        rows, stacked.
    initial_state (or X0) : float or array_like
        Initial state: a scalar for every state, a vector (a column too),
        or a list of pieces concatenated; a short vector is padded with
        zeros, with python-control's warning.
    params : dict, optional
        Parameter values, overriding those of the system and its blocks
        (python-control semantics), applied once before the solve.
    backend : {"auto", "linear", "casadi", "python"} or a registered name
        The exact linear solution, the compiled or the Python path (see
        above), or a backend `backends.register_backend` added.
    method : str, scipy.integrate.OdeSolver subclass or None
        The integrator. None: CVODES on the compiled path, LSODA on the
        Python path. ``"cvodes"`` or ``"idas"``: CasADi's (compiled path;
        CVODES' BDF with Newton iteration, for stiff loops). ``"adams"``:
        CVODES' Adams-Moulton with fixed-point iteration, no Jacobian nor
        linear solve (compiled path): for loops that are not stiff, as
        LSODA's non-stiff mode, many times faster where the steps are set
        by the input (python-control's 48-state estimator example under a
        noise array: 0.08 s against 0.42 s); on a stiff loop it is as
        accurate but slow (a 1e5 rad/s mode: 3.9 s against 0.012 s).
        Otherwise a `scipy.integrate.solve_ivp` method (Python path); LSODA
        switches to
        a stiff method when needed. LSODA is driven from one time point to
        the next through `scipy.integrate.ode` (the same ODEPACK solver and
        error control as ``solve_ivp(method="LSODA")``, without its Python
        work per step; the two agree to the tolerance, not bit for bit),
        and by `solve_ivp` when `bound` is given (for the crossing time);
        the other methods by `solve_ivp`. Where LSODA
        stops (for example on repeated convergence failures in a chattering
        loop) it starts afresh once from the last time point reached; a
        second stop before the next point is a `SimulationError`. No
        method evaluates the system beyond ``T[-1]``. Where CVODES stops
        inside the bound with ``backend="auto"``, the Python path tries
        once more, within a budget of derivative evaluations (a loop that
        defeats both fails in seconds).
    rtol : float
        Relative tolerance, at least 100 machine epsilons (2.2e-14), < 1
        with CVODES (a solve_ivp method takes rtol >= 1 as solve_ivp does);
        default 1e-6 (python-control's solve_ivp default, 1e-3, is too
        loose for these stiff loops), and 1e-10 for a system of at most 4
        states (`arguments.SMALL_STATES`) where neither tolerance is given:
        cheap there, and equivalent loops on different paths (a nonlinear
        block on the Python path, a `StateSpace` solved exactly) then agree
        to about 1e-8, as python-control's single path gives them equal.
    atol : float or array_like, shape (nstates,)
        Absolute tolerance, > 0; default 1e-8 (1e-12 with rtol's 1e-10).
    max_step : float
        Largest solver step, > 0 (default ``inf``: no limit).
    bound : float, dict, Envelope or False, optional
        The set the run must stay in; a run that leaves it fails (a
        diverging loop, however finite its numbers) at the crossing, with
        the signal named. A number: ``|x| <= bound`` for every state; a
        dict of signal names (outputs, else states) to ``b`` (``|s| <=
        b``) or ``(low, high)``; an `Envelope`. None (the default): the
        system's own ``envelope`` if it has one (`avscctl.closed_loop`
        gives each loop the envelope of its design's networks), else no
        bound. False: no bound. The compiled path stops at the crossing
        (the derivative is NaN beyond it) and finds its time on a fine
        grid from the last time point reached; the Python path checks
        every few derivative calls and at every time point.
    jit : bool
        Compile the traced loop with the system C compiler before
        integrating (compiled path; faster for large loops, seconds to
        build). Where no compiler works the loop is integrated without.
    blas_threads : int or None
        Threads of the BLAS library (the implicit solvers' linear algebra)
        during the solve, >= 1; None leaves them as they are. One is the
        fastest for the loops here (up to a few hundred states) and keeps
        parallel sweeps from oversubscribing the cores.
    ignore_errors : bool
        Return the partial response with ``success=False`` instead of
        raising `SimulationError`.
    transpose, return_states (or return_x), squeeze
        As in `input_output_response`.
    solve_ivp_kwargs : dict, optional
        ``method`` (or the keyword ``solve_ivp_method``), ``rtol``,
        ``atol`` and ``max_step``, as `input_output_response` takes them
        for `scipy.integrate.solve_ivp`; the keywords of the same names
        here say the same once.
    evaluation_times (or t_eval) : "T" or array_like
        Times of the response: `timepts` (``"T"``, the default) or points
        within them (the solver also stops at every point of `timepts`,
        where `inputs` is sampled). None, which lets `solve_ivp` choose in
        python-control, gives `timepts`.

    Returns
    -------
    control.TimeResponseData
        Time, outputs, states and inputs with the signal names of `sys`, as
        from `input_output_response`; ``.plot()`` and ``.to_pandas()`` work.
        Its ``solver_restarts`` holds the times from which LSODA started
        afresh after stopping (see `method`; usually empty), ``backend`` the
        path taken (``"casadi"`` or ``"python"``).

    Raises
    ------
    SimulationError
        If the solver fails, a state or output becomes NaN or infinite, or
        a signal leaves `bound`. The message gives the time and, when
        found, the block and signal; ``err.response`` holds the response up
        to the last finite point (up to the crossing of the bound; where
        the Python path finds it at a time point, that point is kept).
    AlgebraicLoopError
        If the blocks form an algebraic loop (naming them).
    ValueError
        If an argument is out of range: `T` not strictly increasing, `X0` of the wrong
        length or not finite, a tolerance not > 0.
    TypeError
        If `sys` is not a python-control I/O system, or an argument has the
        wrong type.

    Examples
    --------
    >>> import control as ct
    >>> lag = ct.nlsys(lambda t, x, u, p: -x + u, None, inputs=1, states=1,
    ...                name="lag")
    >>> resp = simulate(lag, np.linspace(0, 5, 11), 1.0, 0.0)   # T, U, X0
    >>> round(float(resp.states[0, -1]), 4)      # 1 - exp(-5)
    0.9933
    >>> resp.success
    True
    """
    if isinstance(sys, (list, tuple)):
        # python-control: one response per system, as a TimeResponseList
        return ct.TimeResponseList([simulate(
            s, timepts, inputs, initial_state, params, ignore_errors,
            transpose, return_states, squeeze, solve_ivp_kwargs,
            evaluation_times, backend=backend, method=method, rtol=rtol,
            atol=atol, max_step=max_step, bound=bound, jit=jit,
            blas_threads=blas_threads, **kwargs) for s in sys])
    T, U, X0, return_states, t_eval = read_aliases(
        kwargs, timepts, inputs, initial_state, return_states,
        evaluation_times)
    solve_ivp_kwargs, t_eval = t_eval_option(solve_ivp_kwargs, t_eval)
    tolerances = given_tolerances(solve_ivp_kwargs, rtol, atol)
    method, rtol, atol, max_step = solver_options(
        kwargs, solve_ivp_kwargs, method, rtol, atol, max_step)
    if kwargs:
        raise TypeError(f"simulate() got unrecognized keyword(s) "
                        f"{sorted(kwargs)}")
    if isinstance(sys, ct.TransferFunction):
        raise TypeError("sys must be an I/O system; convert a transfer "
                        "function with control.ss")
    if not isinstance(sys, ct.NonlinearIOSystem):
        raise TypeError(f"sys must be a python-control I/O system, "
                        f"got {sys!r}")
    if params is not None and not isinstance(params, Mapping):
        raise TypeError(f"params must be a dict, got {params!r}")
    if params:
        check_params(sys, params)
    if T is None:
        raise TypeError("simulate() needs the time points timepts (or T)")
    T = _time_points(T)
    if isinstance(U, (str, bytes)) or (isinstance(U, (list, tuple)) and any(
            isinstance(v, (str, bytes)) for v in U)):
        raise TypeError(f"Parameter `U`: Wrong element data type: "
                        f"{np.asarray(U).dtype.str!r}. Array elements must "
                        f"be numbers (U, the inputs: a scalar, a vector or "
                        f"rows of samples, got {U!r})")
    check_input_elements(U, T.size)
    U = _stack_inputs(U, T.size)
    ninputs = _n_inputs(sys, U, T.size)
    try:
        U = _input_array(U, ninputs, T, sys)
    except ValueError as err:
        # python-control's words first: its users match them
        raise ValueError(u_shape_message(U, ninputs, T.size)
                         + f" ({err})") from None
    X0 = initial_state_vector(X0, sys)
    sys = sized(sys, U.shape[0], X0.size, T[0])
    input_labels = sys.input_labels
    _pycontrol.apply_params(sys, params)
    check_output_size(sys, T[0], X0, U[:, 0])
    if sys.isdtime(strict=True):
        return _discrete_response(sys, T, U, X0, params, t_eval, transpose,
                                  return_states, squeeze)
    steps = t_eval is None                    # the solver's own, below
    T, U, keep = evaluation_grid(T, U, "T" if steps else t_eval)
    rtol, atol = default_tolerances(rtol, atol, sys.nstates)
    rtol, atol, max_step = check_options(method, rtol, atol, max_step,
                                          sys.nstates)
    if blas_threads is not None:
        blas_threads = _checks.count("blas_threads", blas_threads, minimum=1)

    _checks.choice("backend", backend, backend_names())
    jit = bool(jit)

    _pycontrol.apply_params(sys, params)
    plan = Plan(sys, U.shape[0])
    envelope = _envelope(sys, bound, plan, T, X0, U)
    if steps and sys.nstates:
        # t_eval=None: the times solve_ivp steps to (python-control's
        # response times), then the run on them
        times = _solver_steps(plan, T, X0, _input_function(
            PiecewiseLinear(T, U)), method, *tolerances, max_step)
        T, U, keep = evaluation_grid(T, U, times)
    request = Request(T, X0, U, None, method, rtol, atol, max_step, jit,
                      envelope, None, blas_threads)
    request.ufun = _input_function(request.piecewise)
    runner, solution = run(sys, plan, request, backend)
    t, X, failure = solution.t, solution.X, solution.failure
    restarts = solution.restarts
    Ut = _interpolate(T, U, t)

    # Outputs where the states are finite; then keep the points where the
    # outputs are finite too (and the initial point in any case)
    finite = np.all(np.isfinite(X), axis=0)
    n = t.size if finite.all() else max(int(np.argmin(finite)), 1)
    Y = runner.outputs(t[:n], X[:, :n], Ut[:, :n])
    finite[:n] &= np.all(np.isfinite(Y), axis=0)
    finite[n:] = False
    n_ok = t.size if finite.all() else int(np.argmin(finite))
    if n_ok < t.size and (failure is None or failure[0] > t[n_ok]):
        failure = (t[n_ok], None, (t[n_ok], X[:, n_ok]))
    hit = (None if envelope is None else
           envelope.first_violation(X[:, :n_ok], Y[:, :n_ok]))
    if hit is not None and (failure is None or failure[0] >= t[hit[0]]):
        # the first point outside the bound is kept: it shows the crossing
        failure = (t[hit[0]], envelope.reason(hit[1]), None)
        n_ok = hit[0] + 1
    n = max(n_ok, 1)

    if failure is None:
        message = None
    else:
        time, reason, point = failure
        if reason is None:
            found = plan.diagnose(*point, request.ufun(point[0]))
            reason = ("a state or output is not finite" if found is None
                      else f"block {found[0]!r}: {found[1]} is not finite")
        message = f"simulation of {sys.name!r} failed at t = {time:.6g}: " \
                  f"{reason}{_max_step_hint(max_step, T, reason)}"
        if _DROP_IN[0]:
            # python-control's words first for its callers (phase_plane_plot
            # says "initial_state=..., solve_ivp failed: ...")
            message = "solve_ivp failed: " + message
    # the evaluation times among the points reached
    sel = slice(0, n) if keep is None else np.flatnonzero(keep[:n])
    if keep is not None and sel.size == 0:
        sel = np.array([0])
    response = ct.TimeResponseData(
        t[sel], Y[:, sel], X[:, sel] if sys.nstates else None, Ut[:, sel],
        params=params, issiso=sys.issiso(), output_labels=sys.output_labels,
        input_labels=input_labels, state_labels=sys.state_labels,
        sysname=sys.name, title="Input/output response for " + sys.name,
        transpose=transpose, return_x=return_states, squeeze=squeeze,
        success=failure is None, message=message,
        plot_inputs=sys.ninputs > 0)       # resp.plot() on a loop without
    response.solver_restarts = tuple(float(r) for r in restarts)
    response.backend = runner.name
    if failure is not None and not ignore_errors:
        raise SimulationError(message, response, failure[0])
    return response


def _discrete_response(sys, T, U, X0, params, t_eval, transpose,
                       return_states, squeeze):
    """A discrete-time system as `input_output_response` runs it:
    ``x[k+1] = f(t_k, x_k, u_k)``, ``y_k = g(t_k, x_k, u_k)`` at the time
    points, which must be spaced by the sample period."""
    if isinstance(t_eval, str) and t_eval == "T":
        times = T
    elif t_eval is None:
        # python-control: from T[0] to T[1] in steps of the sample period
        # (the two-point form T = [t0, tf])
        step = 1.0 if sys.dt is True else sys.dt
        times = np.arange(T[0], T[1] + step, step)
    else:
        times = _checks.vector("evaluation_times", t_eval, broadcast=False)
    if times.size < 2:
        raise ValueError("parameter `t_eval`: a discrete-time response "
                         "needs two time points or more")
    dt = times[1] - times[0]
    if not np.allclose(np.diff(times), dt):
        raise ValueError("parameter `t_eval`: time values must be equally "
                         "spaced (the time points of a discrete-time "
                         "system)")
    if sys.dt is not True and not np.isclose(dt, sys.dt):
        raise ValueError(f"Time steps `T` must be equal to sampling time "
                         f"(their spacing {dt:g}, the sample period dt = "
                         f"{sys.dt:g})")
    Ut = _interpolate(T, U, times)         # as python-control: linear in T
    _pycontrol.apply_params(sys, params)
    x, states, outputs = np.array(X0, dtype=float), [], []
    for k, t in enumerate(times):
        states.append(x)
        outputs.append(_pycontrol.output(sys, t, x, Ut[:, k]))
        x = _pycontrol.update(sys, t, x, Ut[:, k])
    return ct.TimeResponseData(
        times, np.transpose(outputs), np.transpose(states), Ut,
        params=params,
        issiso=sys.issiso(), output_labels=sys.output_labels,
        input_labels=sys.input_labels, state_labels=sys.state_labels,
        sysname=sys.name, title="Input/output response for " + sys.name,
        transpose=transpose, return_x=return_states, squeeze=squeeze,
        success=True, plot_inputs=sys.ninputs > 0)


# python-control's legacy names (a PendingDeprecationWarning there)
def _solver_steps(plan, T, X0, ufun, method, rtol, atol, max_step):
    """The times `scipy.integrate.solve_ivp` steps to from T[0] to T[-1]
    on the loop's Python plan: python-control's response times for
    ``t_eval=None`` (its default method RK45 and tolerances unless given).
    """
    import scipy.integrate
    from .backends import FALLBACK_BUDGET
    options = {k: v for k, v in (("rtol", rtol), ("atol", atol))
               if v is not None}
    solver = method if method in METHODS else "RK45"
    calls = [0]

    def fun(t, x):
        calls[0] += 1
        if calls[0] > FALLBACK_BUDGET:
            raise SimulationError(
                f"t_eval=None: {FALLBACK_BUDGET} derivative evaluations "
                f"without reaching T[-1] = {T[-1]:g}: give evaluation times",
                None, t)
        return plan.rhs(t, x, ufun(t))

    with np.errstate(all="ignore"):
        soln = scipy.integrate.solve_ivp(fun, (T[0], T[-1]), X0,
                                         method=solver, max_step=max_step,
                                         **options)
    return soln.t if soln.t[-1] == T[-1] else np.append(soln.t, T[-1])


@contextlib.contextmanager
def drop_in():
    """`simulate` in place of `control.input_output_response`, everywhere
    python-control calls it, for the ``with`` block.

    Its own callers included: `control.optimal` (shooting, MPC),
    `control.phase_plane_plot`, `control.forced_response` of a nonlinear
    system, the estimators of `control.stochsys`; the modules patched are
    `avscctl._pycontrol.IOR_HOMES`, restored on exit (an exception too).
    Inside the block a failed run's message starts with python-control's
    words, ``"solve_ivp failed: "``, which its callers pass on.

    Yields
    ------
    callable
        `simulate`.

    Examples
    --------
    >>> import control as ct
    >>> lag = ct.nlsys(lambda t, x, u, p: -x + u, None, inputs=1, states=1)
    >>> with drop_in():
    ...     resp = ct.input_output_response(lag, [0, 1, 2], 1.0)
    >>> resp.backend
    'casadi'
    """
    before = _pycontrol.swap_input_output_response(simulate)
    _DROP_IN[0] += 1
    try:
        yield simulate
    finally:
        _DROP_IN[0] -= 1
        _pycontrol.swap_input_output_response(before)

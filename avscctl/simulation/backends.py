"""The backends of `simulate`: the ways a continuous-time loop is run.

A backend is one module that registers, under a name, a function
``prepare(sys, plan, request) -> runner``: it builds what it needs for
this loop and these options, or raises `Unavailable` saying why it cannot.
A runner has

- ``name`` (what ``response.backend`` says),
- ``solve(request) -> Solution``: the states at the time points reached,
  the failure if any, and whether the failure is the loop's own (final) or
  the solver's, which another backend may get through,
- ``outputs(t, X, U)``: the system outputs at those points,
- ``jacobians(t, x, u) -> (A, B)`` where it has them exactly (else
  `NotImplementedError`; `avscctl.analysis.linearize` then differences).

``backend="auto"`` tries the backends of `AUTO` in turn: the compiled
path, then the Python path, saying once why it went on. The built-in
backends are `avscctl.simulation.linear_backend` (LTI systems, exactly),
`avscctl.simulation.casadi_backend` and
`avscctl.simulation.python_backend`; another is one more module calling
`register_backend` (``tests/test_backends.py`` adds one).
"""

import dataclasses
import functools
import warnings
from typing import Any

import numpy as np

__all__ = ["CompiledPathWarning", "TraceMismatchWarning", "Unavailable",
           "Request", "Solution", "register_backend", "backend_names",
           "prepare", "run", "AUTO", "budget_spent", "budget_refusal",
           "evaluation_marks", "REFUSED"]

#: How `budget_refusal` starts: a failure that is the refusal of a
#: max_step needs no second hint of it (`simulate`).
REFUSED = "the run is refused: max_step"

#: Derivative evaluations the Python path may spend between two time
#: points, whenever it runs (asked for, or taking over from a compiled run
#: that stopped): a loop that stalls (a law that jumps, a stiff loop)
#: fails in seconds instead of running for minutes. Per interval, as
#: CVODES' step budget, so that a long horizon has the budget of its time
#: points (`evaluation_marks`).
FALLBACK_BUDGET = 50_000

#: A horizon counts as this many intervals at least for the Python path's
#: budget (a run given few time points over a long horizon).
MIN_INTERVALS = 100

#: The backends ``"auto"`` tries, in order (the linear one only takes
#: continuous-time `StateSpace` systems, and says nothing of the others).
AUTO = ("linear", "casadi", "python")

_LABELS = {"linear": "exact linear solution", "casadi": "compiled path",
           "python": "Python path"}


class CompiledPathWarning(UserWarning):
    """``backend="auto"`` took the Python path: the reason, said once."""


class TraceMismatchWarning(CompiledPathWarning):
    """The Python path was taken because the loop's trace disagreed with
    its Python derivative (a law that computes something else on symbols,
    or a fault in the package): the test suite turns it into an error."""


_said: set[str] = set()


def say_once(message, category=CompiledPathWarning):
    """Warn with `message` the first time it is met in this process."""
    if message not in _said:
        _said.add(message)
        warnings.warn(message, category, stacklevel=4)


class Unavailable(Exception):
    """A backend cannot run this loop with these options.

    Parameters
    ----------
    reason : str
        Why, said to the user.
    category : type, optional
        The warning ``"auto"`` says it with.
    quiet : bool
        ``"auto"`` goes on without a word (the user asked for another
        solver).
    error : Exception, optional
        What to raise instead of a ValueError when this backend was asked
        for by name.
    """

    def __init__(self, reason, *, category=CompiledPathWarning, quiet=False,
                 error=None):
        super().__init__(reason)
        self.reason, self.category = reason, category
        self.quiet, self.error = quiet, error


@dataclasses.dataclass
class Request:
    """What a run asks of a backend (checked by `simulate`).

    Attributes
    ----------
    T : ndarray
        Time points, strictly increasing.
    X0 : ndarray
    U : ndarray, shape (ninputs, len(T))
    ufun : callable
        ``ufun(t)``: the inputs at any time (linear between points).
    method : str or None
    rtol : float
    atol : float or ndarray
    max_step : float
    jit : bool
    envelope : ResolvedEnvelope or None
    budget : int or None
        Derivative evaluations the Python path may spend between two time
        points (None: `FALLBACK_BUDGET`; `evaluation_marks`).
    blas_threads : int or None
    """

    T: np.ndarray
    X0: np.ndarray
    U: np.ndarray
    ufun: Any
    method: Any
    rtol: float
    atol: Any
    max_step: float
    jit: bool = False
    envelope: Any = None
    budget: Any = None
    blas_threads: Any = 1

    @functools.cached_property
    def piecewise(self):
        """`U` as a `PiecewiseLinear` (built once: its knots are the only
        times a solver stops at)."""
        from .inputs import PiecewiseLinear
        return PiecewiseLinear(self.T, self.U)


@dataclasses.dataclass
class Solution:
    """What a backend's solve gives.

    Attributes
    ----------
    t : ndarray
        The time points reached.
    X : ndarray, shape (nstates, len(t))
    failure : tuple or None
        ``(time, reason, point)``: reason None for a state or derivative
        that is not finite (named later from `point`, ``(t, x)``).
    final : bool
        The failure is the loop's (a crossing, a blow-up), not the
        solver's: no other backend is tried.
    restarts : tuple of float
        Times the solver was restarted at (jumps of the input, sample
        instants).
    """

    t: np.ndarray
    X: np.ndarray
    failure: Any = None
    final: bool = True
    restarts: tuple = ()


#: Built-in backends: name -> module (imported when first used; each has a
#: ``prepare``).
_BUILTIN = {"linear": "linear_backend", "casadi": "casadi_backend",
            "python": "python_backend"}

#: Backends registered by `register_backend`.
_REGISTRY: dict[str, Any] = {}


def register_backend(name, prepare):
    """Make `prepare` the backend `name` of `simulate` (``backend=name``).

    Parameters
    ----------
    name : str
        Not ``"auto"``; a built-in name replaces that backend.
    prepare : callable
        ``prepare(sys, plan, request) -> runner`` (see the module), raising
        `Unavailable` when it cannot run the loop.

    Returns
    -------
    None
    """
    if not (isinstance(name, str) and name and name != "auto"):
        raise ValueError(f"name must be a backend name other than 'auto', "
                         f"got {name!r}")
    if not callable(prepare):
        raise TypeError(f"prepare must be callable, got {prepare!r}")
    _REGISTRY[name] = prepare


def backend_names():
    """The names `simulate` takes as ``backend``.

    Returns
    -------
    tuple of str
        ``"auto"``, the built-in backends, then the registered ones.
    """
    return ("auto", *dict.fromkeys([*_BUILTIN, *_REGISTRY]))


def prepare(name, sys, plan, request):
    """The runner of backend `name` for this loop.

    Parameters
    ----------
    name : str
        A built-in or registered backend.
    sys : control.InputOutputSystem
        The system, its parameters applied.
    plan : Plan
        Its Python plan.
    request : Request

    Returns
    -------
    runner

    Raises
    ------
    Unavailable
        If the backend cannot run this loop with these options.
    """
    found = _REGISTRY.get(name)
    if found is None:
        import importlib
        found = importlib.import_module(f".{_BUILTIN[name]}",
                                        __package__).prepare
    return found(sys, plan, request)


def run(sys, plan, request, backend):
    """Run the loop on `backend` (or, for ``"auto"``, the first of `AUTO`
    that can).

    Parameters
    ----------
    sys : control.InputOutputSystem
    plan : Plan
    request : Request
    backend : str
        ``"auto"`` or a backend name.

    Returns
    -------
    runner, Solution

    Raises
    ------
    ValueError
        If a backend asked for by name cannot run the loop (or its own
        `Unavailable.error`).
    """
    names = AUTO if backend == "auto" else (backend,)
    forced = backend != "auto"
    if not sys.nstates:
        names, forced = ("python",), False   # nothing to integrate
    for k, name in enumerate(names):
        following = names[k + 1] if k + 1 < len(names) else None
        try:
            runner = prepare(name, sys, plan, request)
            solution = runner.solve(request)
        except Unavailable as err:
            if forced:
                if err.error is not None:
                    raise err.error from None
                raise ValueError(f"backend={backend!r} cannot simulate "
                                 f"{sys.name!r}: {err.reason}") from None
            if following is None:
                raise
            if not err.quiet:
                say_once(f"simulate({sys.name!r}): {_label(following)}, "
                         f"{err.reason}", err.category)
            continue
        if (solution.failure is not None and not solution.final
                and following is not None):
            # the solver itself stopped inside the bound (no state or
            # derivative went non-finite): the next may get through
            time, reason = solution.failure[:2]
            # (within the next one's own budget)
            say_once(f"simulate({sys.name!r}): {_label(following)}, "
                     f"{_solver_name(name)} stopped at t = {time:.6g} "
                     f"({reason})")
            continue
        return runner, solution
    raise AssertionError("no backend ran")          # (AUTO ends in python)


def _label(name):
    return _LABELS.get(name, f"backend {name!r}")


def _solver_name(name):
    return "CVODES" if name == "casadi" else f"backend {name!r}"


def budget_spent(solver, budget):
    """What a run is told when its solver spent its budget between two
    time points (the compiled and the Python path say it alike).

    Parameters
    ----------
    solver : str
        ``"CVODES"``, ``"LSODA"``, ...
    budget : str
        The budget, with its unit: ``"100000 steps"``.

    Returns
    -------
    str
    """
    return (f"{solver} spent its step budget ({budget}) between two time "
            f"points (a very stiff loop, or a law that jumps: np.sign, a "
            f"branch; write the jump smoothly, e.g. np.tanh(v / eps))")


def evaluation_marks(T, dt=None):
    """The times between which a solver's budget is counted: the time
    points, the horizon cut in `MIN_INTERVALS` equal parts and, for a loop
    with sampled blocks of period `dt`, its sample instants (each period
    is integrated on its own).

    Parameters
    ----------
    T : array_like
        The time points, increasing.
    dt : float, optional
        The sample period of the loop's sampled blocks, if any.

    Returns
    -------
    ndarray
        Increasing, from ``T[0]`` to ``T[-1]``.
    """
    T = np.asarray(T, dtype=float)
    marks = np.union1d(T, np.linspace(T[0], T[-1], MIN_INTERVALS + 1))
    if dt is not None:
        count = int(np.floor((T[-1] - T[0]) / dt + 1e-9))
        marks = np.union1d(marks, T[0] + dt * np.arange(count + 1))
    return marks


def budget_refusal(max_step, marks, budget, unit, solver):
    """Why `max_step` alone asks for more steps between two marks than the
    budget allows (None: it does not); such a run is refused before its
    first step.

    Parameters
    ----------
    max_step : float
    marks : ndarray
        The times between which the budget is counted (the time points,
        `evaluation_marks`).
    budget : int
        Steps, or derivative evaluations (one a step at least), allowed
        between two marks.
    unit : str
        ``"CVODES steps"``, ``"derivative evaluations"``.
    solver : str
        Whose budget: ``"the compiled path"``, ``"the Python path"``.

    Returns
    -------
    str or None
    """
    if not np.isfinite(max_step) or np.size(marks) < 2:
        return None
    gaps = np.diff(marks)
    # the first of the widest (equal ones differ by rounding)
    j = int(np.argmax(gaps >= gaps.max() * (1 - 1e-9)))
    steps = gaps[j] / max_step
    if not steps > budget:
        return None
    return (f"{REFUSED} = {max_step:g} asks for "
            f"{steps:.3g} steps between t = {marks[j]:g} and "
            f"{marks[j + 1]:g}, more than {solver}'s budget of {budget} "
            f"{unit} there (more time points, timepts, raise the budget)")

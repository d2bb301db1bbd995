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
           "prepare", "run", "AUTO"]

#: Derivative evaluations allowed to a backend that takes over from one
#: whose solver stopped (CVODES' step budget): a loop that defeats CVODES
#: fails in seconds on the Python path too, instead of running for minutes.
FALLBACK_BUDGET = 50_000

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
        Derivative evaluations allowed (None: no limit).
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
            # derivative went non-finite): the next may get through,
            # within a budget
            time, reason = solution.failure[:2]
            say_once(f"simulate({sys.name!r}): {_label(following)}, "
                     f"{_solver_name(name)} stopped at t = {time:.6g} "
                     f"({reason})")
            request = dataclasses.replace(request, budget=FALLBACK_BUDGET)
            continue
        return runner, solution
    raise AssertionError("no backend ran")          # (AUTO ends in python)


def _label(name):
    return _LABELS.get(name, f"backend {name!r}")


def _solver_name(name):
    return "CVODES" if name == "casadi" else f"backend {name!r}"

"""The arguments of `simulate`, read as `control.input_output_response`
reads them: its names and aliases (and its legacy-name warnings), the
solver options, X0 with python-control's padding (said), the evaluation
grid, and the checks of tolerances and parameters.
"""

import difflib
import numbers as _numbers_module
import warnings
from collections.abc import Mapping

import control as ct
import numpy as np
from scipy.integrate import OdeSolver

from .. import _checks, _pycontrol
from ..law import LawSystem
from .inputs import _interpolate

__all__ = ["METHODS", "RTOL_MIN", "ALIASES", "LEGACY", "DEFAULTS",
           "check_options", "read_aliases", "is_default", "t_eval_option",
           "given_tolerances", "u_shape_message", "solver_options",
           "initial_state_vector", "padding_warning", "sized",
           "evaluation_grid", "check_params", "numbers"]


#: Solvers of `scipy.integrate.solve_ivp` accepted by name.
METHODS = ("RK45", "RK23", "DOP853", "Radau", "BDF", "LSODA")

#: Smallest relative tolerance: 100 machine epsilons, as in solve_ivp.
RTOL_MIN = 100 * np.finfo(float).eps

# python-control's names and their aliases (control.timeresp)
ALIASES = {"timepts": ("T",), "inputs": ("U", "u"),
            "initial_state": ("X0", "x0"), "return_states": ("return_x",),
            "evaluation_times": ("t_eval",)}

LEGACY = ("u", "x0")

DEFAULTS = {"timepts": None, "inputs": 0.0, "initial_state": 0.0,
             "return_states": False, "evaluation_times": "T"}

def check_options(method, rtol, atol, max_step, nstates):
    from .compiled import METHODS as COMPILED
    if method is None:
        pass
    elif isinstance(method, str):
        if method not in METHODS + COMPILED:
            raise ValueError(f"method must be None, one of {METHODS} "
                             f"(solve_ivp), {COMPILED} (CasADi) or an "
                             f"OdeSolver class, got {method!r}")
    elif not (isinstance(method, type) and issubclass(method, OdeSolver)):
        raise TypeError(f"method must be a solver name or an OdeSolver "
                        f"class, got {method!r}")
    rtol = _checks.positive("rtol", rtol)
    if rtol >= 1:
        # (CVODES at rtol 10 returns a trajectory of zeros, as a success)
        raise ValueError(f"rtol must be < 1 (a relative error of 100 % or "
                         f"more is no tolerance; default 1e-6), got {rtol:g}")
    if rtol < RTOL_MIN:
        # (solve_ivp would raise rtol to it with a warning; LSODA stops)
        raise ValueError(f"rtol must be >= {RTOL_MIN:.3g} (100 machine "
                         f"epsilons), got {rtol:g}")
    atol = (_checks.positive("atol", atol) if np.ndim(atol) == 0 else
            _checks.vector("atol", atol, length=nstates, positive=True))
    if not isinstance(max_step, _numbers_module.Real) or isinstance(max_step, bool):
        raise TypeError(f"max_step must be a real number, got {max_step!r}")
    if not max_step > 0:
        raise ValueError(f"max_step must be > 0 (inf for no limit), "
                         f"got {max_step}")
    return rtol, atol, float(max_step)

def read_aliases(kwargs, *values):
    """The arguments given under their names or python-control's aliases
    (``T``, ``U``, ``X0``, ``return_x``, ``t_eval``); each at most once."""
    out = []
    for (name, aliases), value in zip(ALIASES.items(), values):
        for alias in aliases:
            if alias in kwargs and alias in LEGACY:
                warnings.warn(f"alias `{alias}` is legacy name; use "
                              f"`{name}` instead", PendingDeprecationWarning,
                              stacklevel=3)
            if alias in kwargs:
                if not is_default(value, DEFAULTS[name]):
                    raise TypeError(f"simulate() got {name} twice (also as "
                                    f"{alias})")
                value = kwargs.pop(alias)
        out.append(value)
    return out

def is_default(value, default):
    return value is default or (isinstance(value, (str, float, bool))
                                and type(value) is type(default)
                                and value == default)

def t_eval_option(solve_ivp_kwargs, t_eval):
    """python-control's ``solve_ivp_kwargs["t_eval"]``: the evaluation
    times, where `evaluation_times` is left at ``"T"``."""
    if not isinstance(solve_ivp_kwargs, Mapping) or \
            "t_eval" not in solve_ivp_kwargs:
        return solve_ivp_kwargs, t_eval
    rest = dict(solve_ivp_kwargs)
    given = rest.pop("t_eval")
    if not (isinstance(t_eval, str) and t_eval == "T"):
        raise ValueError("t_eval specified more than once")
    return rest, given

def given_tolerances(solve_ivp_kwargs, rtol, atol):
    # rtol and atol as the caller gave them (None: solve_ivp's defaults)
    given = dict(solve_ivp_kwargs) if isinstance(solve_ivp_kwargs,
                                                 Mapping) else {}
    return (rtol if rtol is not None else given.get("rtol"),
            atol if atol is not None else given.get("atol"))

def u_shape_message(U, ninputs, n):
    """python-control's words for a U of the wrong shape."""
    shape = np.shape(U)
    legal = (f"({n},) or (1, {n})" if ninputs in (None, 1)
             else f"({ninputs}, {n})")
    return (f"Parameter `U`: Wrong shape (rows, columns): {shape}. "
            f"Expected: {legal}.")

def solver_options(kwargs, solve_ivp_kwargs, method, rtol, atol,
                    max_step):
    """method, rtol, atol and max_step from the keywords, python-control's
    ``solve_ivp_method`` and ``solve_ivp_kwargs`` (each given once)."""
    given = dict(solve_ivp_kwargs or {})
    if solve_ivp_kwargs is not None and not isinstance(solve_ivp_kwargs,
                                                       Mapping):
        raise TypeError(f"solve_ivp_kwargs must be a dict, got "
                        f"{solve_ivp_kwargs!r}")
    if "solve_ivp_method" in kwargs:
        given.setdefault("method", None)
        if given["method"] is not None or method is not None:
            raise ValueError("the solver method is given more than once "
                             "(method, solve_ivp_method, solve_ivp_kwargs)")
        given["method"] = kwargs.pop("solve_ivp_method")
    own = dict(method=method, rtol=rtol, atol=atol, max_step=max_step)
    for key, value in list(given.items()):
        if key not in own:
            raise ValueError(
                f"solve_ivp_kwargs[{key!r}] is not supported by simulate "
                f"(it takes method, rtol, atol and max_step); use "
                f"control.input_output_response for other solve_ivp options")
        if own[key] is not None and value is not None:
            raise ValueError(f"{key} is given twice (keyword and "
                             f"solve_ivp_kwargs)")
        own[key] = value if value is not None else own[key]
    return (own["method"], 1e-6 if own["rtol"] is None else own["rtol"],
            1e-8 if own["atol"] is None else own["atol"],
            np.inf if own["max_step"] is None else own["max_step"])

def initial_state_vector(X0, sys):
    """X0 as `input_output_response` reads it: a scalar for every state,
    a column, pieces of a list concatenated, zero-padded when short.

    Padding is said whenever it happens, with the states that got the
    values (python-control warns only when the last value given is not
    zero: ``X0=[0.1, 0, 0, 0]`` on a closed loop would silently start its
    first controller state at 0.1).
    """
    nstates = sys.nstates
    if isinstance(X0, np.ndarray) and X0.ndim == 2 and 1 in X0.shape:
        X0 = X0.ravel()                 # a column or row vector
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message="X0 too short")
        try:
            value, _ = _pycontrol.process_vector_argument(X0, "X0",
                                                             nstates)
        except ValueError as err:
            raise ValueError(f"X0 (initial_state): {err}") from None
    if value is None:
        value = np.zeros(0)
    given = (sum(np.size(v) for v in X0) if isinstance(X0, (list, tuple))
             else np.size(X0) if isinstance(X0, np.ndarray) else None)
    if nstates is not None and given is not None and 0 < given < nstates:
        padding_warning(sys, given)
    return _checks.vector("X0", np.asarray(value, dtype=float).ravel(),
                          length=nstates, broadcast=False)

def padding_warning(sys, given):
    # python-control's words first (its users match them), then which
    # states the values went to
    labels = list(sys.state_labels)
    got = ", ".join(labels[:given])
    message = (f"X0 too short; padding with zeros: {given} value(s) for the "
               f"{len(labels)} states of {sys.name!r} went to {got}; the "
               f"others start at 0")
    if hasattr(sys, "design") and hasattr(sys, "plant"):
        message += (" (for a closed loop, avscctl.initial_state(loop, "
                    "plant_x0) gives every state from the plant's)")
    warnings.warn(message, UserWarning, stacklevel=4)

def sized(sys, ninputs, nstates, t0):
    """`sys` with every size declared: python-control sizes an ``nlsys``
    built without counts from X0, U and its output function."""
    if None not in (sys.ninputs, sys.noutputs, sys.nstates):
        return sys
    if isinstance(sys, ct.InterconnectedSystem):
        raise ValueError(f"sys {sys.name!r} has undeclared sizes")
    nx = sys.nstates if sys.nstates is not None else nstates
    if sys.noutputs is not None:
        ny = sys.noutputs
    elif sys.outfcn is None:
        ny = nx
    else:
        ny = np.size(sys.outfcn(t0, np.zeros(nx), np.zeros(ninputs),
                                sys.params))
    sized = ct.nlsys(sys.updfcn, sys.outfcn, inputs=ninputs, outputs=ny,
                     states=nx, params=sys.params, name=sys.name, dt=sys.dt)
    for attr in ("direct_feedthrough",):
        if hasattr(sys, attr):
            setattr(sized, attr, getattr(sys, attr))
    return sized

def evaluation_grid(T, U, t_eval):
    """The solver's grid (T and the evaluation times) with U on it, and
    which of its points the response keeps (None: all)."""
    if t_eval is None or (isinstance(t_eval, str) and t_eval == "T"):
        return T, U, None
    if isinstance(t_eval, str):
        raise ValueError(f"evaluation_times must be 'T' or time points, got "
                         f"{t_eval!r}")
    times = _checks.vector("evaluation_times", t_eval, broadcast=False)
    if times.size == 0 or np.any(np.diff(times) <= 0):
        raise ValueError("evaluation_times must be increasing time points")
    if times[0] < T[0] or times[-1] > T[-1]:
        raise ValueError(f"evaluation_times must lie within timepts "
                         f"[{T[0]:g}, {T[-1]:g}]")
    grid = np.union1d(T, times)
    return grid, _interpolate(T, U, grid), np.isin(grid, times)

def check_params(sys, params):
    """Refuse parameters no block has (when every block declares its own)
    and values a block declares must be positive."""
    blocks = sys.syslist if isinstance(sys, ct.InterconnectedSystem) \
        else [sys]
    known = set(sys.params)
    for blk in blocks:
        known |= set(blk.params)
    unknown = sorted(k for k in params if k not in known)
    if unknown:
        message = (f"params names {unknown}, which no block of {sys.name!r} "
                   f"has; its parameters: {', '.join(sorted(known))}")
        close = difflib.get_close_matches(unknown[0], known, n=1)
        if close:
            message += f" (did you mean {close[0]!r}?)"
        if all(isinstance(b, LawSystem) for b in blocks):
            raise ValueError(message)
        # a user's function may read keys its block does not declare
        warnings.warn(message + "; passed on to every block as "
                      "python-control does", UserWarning, stacklevel=3)
    for key, value in params.items():
        law = next((b for b in blocks if isinstance(b, LawSystem)
                    and key in b.params), None)
        if law is None and callable(value):
            continue        # a user's law may call it: python-control's way
        if law is None and _complex_numbers(value):
            continue        # a complex pole of a user's law (the Python path)
        arr = numbers(value)
        if arr is None or not np.all(np.isfinite(arr)):
            if callable(value):
                name = getattr(value, "__name__", type(value).__name__)
                raise ValueError(f"params[{key!r}] must be finite numbers, "
                                 f"got the function {name}: a gain that "
                                 f"changes in time is a signal, give it as "
                                 f"an input")
            raise ValueError(f"params[{key!r}] must be finite numbers, got "
                             f"{value!r}")
        shape = None if law is None else np.shape(law.params[key])
        if shape is not None and arr.shape != shape:
            form = "a number" if shape == () else f"an array of shape {shape}"
            raise ValueError(f"params[{key!r}] must be {form}, as block "
                             f"{law.name!r} declares it, got {value!r}")
        if any(key in getattr(b, "positive_params", ()) for b in blocks) \
                and np.any(arr <= 0):
            raise ValueError(f"params[{key!r}] must be > 0 (a gain or time "
                             f"constant), got {value!r}")

def _complex_numbers(value):
    # finite complex numbers (python-control's steering example has poles)
    try:
        return bool(np.iscomplexobj(value) and np.all(np.isfinite(value)))
    except TypeError:
        return False


def numbers(value):
    # the value as a float array, or None where it is not numbers
    if isinstance(value, (str, bytes, bool, np.bool_)):
        return None
    try:
        return np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        return None

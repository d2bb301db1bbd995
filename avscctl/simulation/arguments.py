"""The arguments of `simulate`, read as `control.input_output_response`
reads them: its names and aliases (and its legacy-name warnings), the
solver options, X0 with python-control's padding (said), the evaluation
grid, and the checks of tolerances and parameters.
"""

import difflib
import functools
import inspect
import numbers as _numbers_module
import warnings
from collections.abc import Mapping

import control as ct
import numpy as np
from scipy.integrate import OdeSolver

from .. import _checks, _pycontrol
from ..law import LawSystem
from .inputs import _interpolate

__all__ = ["METHODS", "RTOL_MIN", "SMALL_STATES", "TIGHT", "ALIASES",
           "LEGACY", "DEFAULTS",
           "check_options", "read_aliases", "is_default", "t_eval_option",
           "given_tolerances", "u_shape_message", "solver_options",
           "initial_state_vector", "padding_warning", "sized",
           "evaluation_grid", "check_params", "numbers",
           "default_tolerances", "check_input_elements", "check_output_size",
           "names_read"]


#: Solvers of `scipy.integrate.solve_ivp` accepted by name.
METHODS = ("RK45", "RK23", "DOP853", "Radau", "BDF", "LSODA")

#: Smallest relative tolerance: 100 machine epsilons, as in solve_ivp.
RTOL_MIN = 100 * np.finfo(float).eps

#: Systems of at most this many states are solved at `TIGHT` unless the
#: caller gives a tolerance (`default_tolerances`).
SMALL_STATES = 4

#: rtol and atol of a small system by default.
TIGHT = (1e-10, 1e-12)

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
    if rtol >= 1 and (method is None or method in COMPILED):
        # (CVODES at rtol 10 returns a trajectory of zeros, as a success;
        # solve_ivp's methods take it as they do in python-control)
        raise ValueError(f"rtol must be < 1 for CVODES (the default method: "
                         f"a relative error of 100 % or more is no tolerance "
                         f"to it; default 1e-6); a solve_ivp method (method="
                         f"'RK45', 'LSODA', ...) takes rtol >= 1 as solve_ivp "
                         f"does, got {rtol:g}")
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
                    # python-control's words first: its users match them
                    raise TypeError(f"multiple values for parameter `{name}` "
                                    f"(via {alias}): simulate() got {name} "
                                    f"twice (also as {alias})")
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

def check_input_elements(U, n):
    """Refuse an element of a list U that python-control refuses.

    A list (or tuple) of other than `n` elements is stacked: each element a
    scalar or a vector (constant) or one or more rows of `n` samples.

    Parameters
    ----------
    U : object
        The inputs as given.
    n : int
        The number of time points.

    Raises
    ------
    ValueError
        python-control's words first ("Input element i has inconsistent
        shape"), then the element's shape and the forms it may take.
    """
    if not isinstance(U, (list, tuple)) or len(U) == n:
        return
    for i, u in enumerate(U):
        shape = np.shape(u)
        if len(shape) == 0 or len(shape) == 1 or (
                len(shape) == 2 and shape[1] == n):
            continue
        raise ValueError(f"Input element {i} has inconsistent shape: U[{i}] "
                         f"has shape {shape}; give a scalar, a vector or "
                         f"rows of {n} samples (timepts has {n} points)")


def check_output_size(sys, t0, x0, u0):
    """Refuse a system whose output function gives another number of
    outputs than it declares, as `input_output_response` does.

    Checked on a single system (the blocks of an interconnection are
    checked by the loop's plan, by name) at the first time point, with the
    run's parameters applied.

    Parameters
    ----------
    sys : control.NonlinearIOSystem
    t0 : float
    x0, u0 : ndarray

    Raises
    ------
    RuntimeError
        python-control's words first ("inconsistent size of outputs"), as
        python-control's type.
    """
    if isinstance(sys, (ct.InterconnectedSystem, ct.StateSpace,
                        LawSystem)) or _pycontrol.functions(sys)[1] is None \
            or not _pycontrol.is_plain(sys):
        return
    got = np.size(_pycontrol.output(sys, t0, x0, u0))
    if got != sys.noutputs:
        raise RuntimeError(
            f"inconsistent size of outputs; system specified {sys.noutputs}, "
            f"output function returned {got} (sys {sys.name!r}: its output "
            f"function gives {got} value(s) at t = {t0:g}; declare outputs="
            f"{got} or return {sys.noutputs})")


def solver_options(kwargs, solve_ivp_kwargs, method, rtol, atol,
                    max_step):
    """method, rtol, atol and max_step from the keywords, python-control's
    ``solve_ivp_method`` and ``solve_ivp_kwargs`` (each given once); rtol
    and atol None where not given (`default_tolerances` fills them)."""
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
    return (own["method"], own["rtol"], own["atol"],
            np.inf if own["max_step"] is None else own["max_step"])


def default_tolerances(rtol, atol, nstates):
    """rtol and atol where the caller gave neither: `TIGHT` for a system of
    at most `SMALL_STATES` states, else 1e-6 and 1e-8.

    A small system's steps cost microseconds, and at 1e-6 two equivalent
    loops on different paths (a gain-scheduled controller on the Python
    path, its `StateSpace` solved exactly) differ by 1e-4 relative on a
    decayed state, where python-control's single path gives them equal to
    1e-14; an optimiser differencing a shooting simulation needs the
    tight answer too.

    Parameters
    ----------
    rtol, atol : float, array_like or None
        As given (None: not given).
    nstates : int

    Returns
    -------
    rtol, atol
    """
    if rtol is None and atol is None and nstates <= SMALL_STATES:
        return TIGHT
    return (1e-6 if rtol is None else rtol, 1e-8 if atol is None else atol)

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
    """Check `params` against the blocks of `sys` before any run.

    A name a block of the package's declares (a `LawSystem` gain) takes
    finite numbers of the declared shape (> 0 where the block says so). A
    name a user's block declares or reads (`names_read`) is passed on as
    python-control passes it: a boolean switch, a callable, a complex pole.
    A name no block declares or reads is refused where every block is the
    package's, and said otherwise (a warning); its value must be numbers
    (it can reach no function by name, so a switch there is a mistake).

    Parameters
    ----------
    sys : control.NonlinearIOSystem
    params : dict

    Raises
    ------
    ValueError
        Naming the parameter and the form expected.
    """
    blocks = _leaves(sys)
    known = set(sys.params)
    for blk in blocks:
        known |= set(blk.params)
    read = names_read(sys)          # None: some block may read any name
    unknown = sorted(k for k in params if k not in known
                     and read is not None and k not in read)
    if unknown:
        message = (f"params names {unknown}, which no block of {sys.name!r} "
                   f"has; its parameters: {', '.join(sorted(known))}")
        close = difflib.get_close_matches(unknown[0], known, n=1)
        if close:
            message += f" (did you mean {close[0]!r}?)"
        if all(isinstance(b, LawSystem) for b in blocks):
            raise ValueError(message)
        warnings.warn(message + " (nor does any block's function read it); "
                      "passed on to every block as python-control does",
                      UserWarning, stacklevel=3)
    for key, value in params.items():
        law = next((b for b in blocks if isinstance(b, LawSystem)
                    and key in b.params), None)
        if law is None and key not in unknown:
            continue        # a user's block reads it: python-control's way
        if law is None and (callable(value) or _complex_numbers(value)):
            continue        # python-control passes any value on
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


def _leaves(sys):
    # the blocks of sys, nested interconnections opened
    if not isinstance(sys, ct.InterconnectedSystem):
        return [sys]
    return [leaf for blk in _pycontrol.subsystems(sys)
            for leaf in _leaves(blk)]


def names_read(sys):
    """The parameter names the blocks of `sys` can read.

    A `LawSystem` reads the names it declares, a `StateSpace` none; a
    user's block its declared names and the strings its update and output
    functions hold (``params.get('m', 1600.)`` names ``'m'``), in their own
    code, the functions they define and the functions of their module or
    closure they call, and the systems they close over (python-control's
    reversed system of a phase plot).

    Parameters
    ----------
    sys : control.NonlinearIOSystem

    Returns
    -------
    set of str or None
        None where a block may read any name: a function that is not
        Python code (a C function, a CasADi Function) or a block class with
        its own evaluation.
    """
    names = set()
    for blk in _leaves(sys):
        names |= set(blk.params)
        if isinstance(blk, (LawSystem, ct.StateSpace)):
            continue
        if not _pycontrol.is_plain(blk):
            return None
        for fcn in _pycontrol.functions(blk):
            found = set() if fcn is None else _strings_read(fcn, set())
            if found is None:
                return None
            names |= found
    return names


def _strings_read(fcn, seen, module=None):
    # the strings of fcn's code and of the code it reaches (None: not
    # Python code); `module`: the root function's, the calls followed
    if isinstance(fcn, functools.partial):
        fcn = fcn.func
    fcn = getattr(fcn, "__func__", fcn)              # a bound method
    if not inspect.isfunction(fcn):
        # a callable object: its class's __call__
        call = type(fcn).__call__ if callable(fcn) else None
        if not inspect.isfunction(call):
            return None
        fcn = call
    code = fcn.__code__
    if code in seen:
        return set()
    seen.add(code)
    module = module or fcn.__module__
    out = _code_strings(code)
    reached = [cell.cell_contents for cell in fcn.__closure__ or ()
               if _filled(cell)]
    reached += [fcn.__globals__[name] for name in _code_names(code)
                if name in fcn.__globals__]
    for ref in reached:
        if isinstance(ref, ct.InputOutputSystem):
            found = names_read(ref)
        elif (inspect.isfunction(ref) or inspect.ismethod(ref)) and \
                getattr(ref, "__module__", None) == module:
            found = _strings_read(ref, seen, module)
        else:
            continue
        if found is None:
            return None
        out |= found
    return out


def _filled(cell):
    try:
        return cell.cell_contents is not _UNSET
    except ValueError:              # a cell not yet assigned
        return False


_UNSET = object()


def _code_strings(code):
    # string constants of a code object and the code objects in it
    out = set()
    for const in code.co_consts:
        if isinstance(const, str):
            out.add(const)
        elif isinstance(const, (tuple, frozenset)):
            out |= {c for c in const if isinstance(c, str)}
        elif inspect.iscode(const):
            out |= _code_strings(const)
    return out


def _code_names(code):
    # global names a code object and the code objects in it use
    out = set(code.co_names)
    for const in code.co_consts:
        if inspect.iscode(const):
            out |= _code_names(const)
    return out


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

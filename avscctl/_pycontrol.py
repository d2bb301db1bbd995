"""The one boundary to python-control's private and undocumented names.

avscctl evaluates python-control systems itself (its own plan, a CasADi
trace, exact Jacobians), so it needs a few things python-control keeps to
itself: a block's parameters after ``params=`` was applied, its update and
output functions with python-control's argument handling, and the
connection matrices of an `InterconnectedSystem`. Every such name is used
here and nowhere else in the package (a test fails otherwise:
``tests/test_pycontrol_boundary.py``), each with why it is needed.

Checked against python-control 0.10.1 and 0.10.2 (`CHECKED`): a release
that renames one breaks this module alone.
"""

import numpy as np

__all__ = ["CHECKED", "apply_params", "params_of", "update", "output",
           "is_plain", "connection_maps", "block_names", "functions",
           "subsystems",
           "process_vector_argument", "IOR_HOMES",
           "swap_input_output_response"]

#: python-control versions these names were checked against.
CHECKED = ("0.10.1", "0.10.2")


def apply_params(sys, params):
    """Apply `params` to `sys` and its blocks for one run.

    As `control.input_output_response` does (``_update_params``): the
    system's defaults merged with the call's values, pushed down to every
    block of an interconnection.

    Parameters
    ----------
    sys : control.NonlinearIOSystem
    params : dict or None

    Returns
    -------
    None
    """
    sys._update_params(params)


def params_of(sys):
    """The parameters a block runs with now.

    ``_current_params``: its defaults updated by the last `apply_params`;
    what python-control passes to its functions as ``params``.

    Parameters
    ----------
    sys : control.NonlinearIOSystem

    Returns
    -------
    dict
    """
    return sys._current_params


def update(sys, t, x, u):
    """``dx/dt`` (or the next state) of `sys` with its current parameters.

    ``_rhs``: python-control's own call of the update function, with its
    reshaping of the arguments (the public ``dynamics`` applies the
    parameters again on every call).

    Parameters
    ----------
    sys : control.NonlinearIOSystem
    t : float
    x, u : array_like

    Returns
    -------
    ndarray
    """
    return sys._rhs(t, x, u)


def output(sys, t, x, u):
    """The output of `sys` with its current parameters (``_out``).

    Parameters
    ----------
    sys : control.NonlinearIOSystem
    t : float
    x, u : array_like

    Returns
    -------
    ndarray
    """
    return sys._out(t, x, u)


def is_plain(sys):
    """Whether `sys` uses python-control's own ``_rhs`` and ``_out``.

    Its class overrides neither, so its ``updfcn`` and ``outfcn`` may be
    called directly with its current parameters.

    Parameters
    ----------
    sys : control.NonlinearIOSystem

    Returns
    -------
    bool
    """
    import control as ct
    return all(getattr(type(sys), name) is getattr(ct.NonlinearIOSystem,
                                                    name)
               for name in ("_rhs", "_out"))


def functions(sys):
    """A block's ``(updfcn, outfcn)``, as given to ``control.nlsys``.

    Attributes python-control keeps but does not document; None where the
    block has no update or output function.

    Parameters
    ----------
    sys : control.NonlinearIOSystem

    Returns
    -------
    updfcn, outfcn : callable or None
    """
    return getattr(sys, "updfcn", None), getattr(sys, "outfcn", None)


def subsystems(sys):
    """The blocks of an interconnection, in ``syslist`` order (``[sys]``
    for any other system).

    Parameters
    ----------
    sys : control.InputOutputSystem

    Returns
    -------
    list
    """
    import control as ct
    if isinstance(sys, ct.InterconnectedSystem):
        return list(sys.syslist)
    return [sys]


def connection_maps(sys):
    """The matrices python-control itself simulates an interconnection with.

    ``connect_map`` (block inputs from block outputs), ``input_map`` (block
    inputs from external inputs) and ``output_map`` (system outputs from
    ``[block outputs | block inputs]``): attributes outside python-control's
    reference documentation; reading them means the diagram evaluated is
    exactly the one python-control would evaluate.

    Parameters
    ----------
    sys : control.InterconnectedSystem

    Returns
    -------
    connect, inputs, outputs : ndarray
    """
    return (np.asarray(sys.connect_map), np.asarray(sys.input_map),
            np.asarray(sys.output_map))


def block_names(sys):
    """The block names of an interconnection, in ``syslist`` order.

    ``syslist_index``: python-control's name of each block, which differs
    from ``block.name`` where it renamed a copy.

    Parameters
    ----------
    sys : control.InterconnectedSystem

    Returns
    -------
    list of str
    """
    index = {i: name for name, i in sys.syslist_index.items()}
    return [index.get(i, s.name) for i, s in enumerate(sys.syslist)]


def process_vector_argument(arg, name, size):
    """python-control's reading of X0 and U given as lists or scalars.

    ``control.nlsys._process_vector_argument``: so that avscctl accepts
    exactly the forms `input_output_response` accepts, with its padding
    rules and warnings.

    Parameters
    ----------
    arg : scalar, array_like or list of them
    name : str
        Its name in messages.
    size : int or None

    Returns
    -------
    value : ndarray
    size : int
    """
    from control.nlsys import _process_vector_argument
    return _process_vector_argument(arg, name, size)


#: The modules whose name ``input_output_response`` python-control's own
#: callers look up: ``control`` (`control.optimal`, `control.stochsys`:
#: ``ct.input_output_response``), ``control.nlsys`` (`forced_response` of a
#: nonlinear system imports it from there when called, and the function's
#: own recursion over a list of systems) and ``control.phaseplot`` (imported
#: by name at its import).
IOR_HOMES = ("control", "control.nlsys", "control.phaseplot")


def swap_input_output_response(replacement):
    """Put `replacement` in every place python-control calls
    ``input_output_response`` from (`IOR_HOMES`).

    Parameters
    ----------
    replacement : callable
        With `control.input_output_response`'s signature.

    Returns
    -------
    dict
        The functions replaced, by module name: give them back to
        `swap_input_output_response` to restore them (``restore``).
    """
    import importlib
    before = {}
    for name in IOR_HOMES:
        module = importlib.import_module(name)
        before[name] = module.input_output_response
    for name in IOR_HOMES:
        target = (replacement if callable(replacement)
                  else replacement[name])
        importlib.import_module(name).input_output_response = target
    return before

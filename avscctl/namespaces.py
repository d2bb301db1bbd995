"""Math namespaces a block law is written against (see `avscctl.law`).

A law ``law(t, x, u, p, m)`` does its arithmetic with operators and the
functions of ``m``; the same law then runs on three kinds of number:

* `FLOATS`: Python floats, one point (``math``; the RBF basis as one numpy
  vector). The fast path of `avscctl.simulate`'s Python plan.
* `NUMPY`: numpy scalars (one point, where a float operation raised) or
  rows of many points at once (``x[0]`` of shape (N,)).
* `CASADI`: CasADi ``SX`` symbols: the law traced into an expression, for
  compiled simulation, exact Jacobians and generated C code.

Every namespace has the same names. Vectors (the RBF basis, weight
vectors) have their nodes on the first axis; ``vexp`` and ``vsqrt`` apply
``exp`` and ``sqrt`` to a vector (on floats a vector is a numpy array),
``nodes`` gives the network's constant node vectors in the namespace's
form. ``basis`` and ``beta`` evaluate a network's ``S(Z)`` and ``beta(Z)``
by its own `~avscctl.rbf.RBFNetwork.basis_on` and
`~avscctl.rbf.RBFNetwork.beta_on`, written once over these names. Builtin
``abs`` works on every kind of number, so laws use it directly.
"""

import contextlib
import math
from types import SimpleNamespace

import numpy as np

_add_reduce = np.add.reduce         # sum along an axis, without the wrapper

__all__ = ["FLOATS", "NUMPY", "casadi_namespace", "casadi_available",
           "casadi_tracing"]


#: Functions every namespace takes by name from its library.
_ELEMENTARY = ("sqrt", "exp", "log", "tanh", "sin", "cos")


def _namespace(name, scalars, vectors, **entries):
    """A math namespace: the `_ELEMENTARY` functions of `scalars`, ``exp``
    and ``sqrt`` of `vectors` as ``vexp`` and ``vsqrt``, the `entries`,
    and ``basis`` and ``beta``: a network's own ``S(Z)`` and ``beta(Z)``
    (eq. 2.13, 2.18) on the namespace."""
    m = SimpleNamespace(name=name, vexp=vectors.exp, vsqrt=vectors.sqrt,
                        **{f: getattr(scalars, f) for f in _ELEMENTARY},
                        **entries)
    m.basis = lambda net, Z: net.basis_on(Z, m)
    m.beta = lambda net, Z, eps, form: net.beta_on(Z, eps, form, m)
    return m


def _float_if_else(cond, a, b):
    return a if cond else b


def _float_pack(v):
    # a list of floats as it is; a vector as a list
    return v if type(v) is list else list(map(float, np.ravel(v)))


#: Python floats, one point; vectors are numpy arrays.
FLOATS = _namespace(
    "floats", math, np, fmin=min, fmax=max,
    if_else=_float_if_else, logic_and=lambda a, b: a and b,
    nodes=lambda columns, Z: columns,
    vector=lambda x: np.array(x, dtype=float),
    const=lambda a: np.asarray(a, dtype=float),
    sum=lambda v: float(_add_reduce(v)),
    pack=_float_pack,
)


def _numpy_nodes(columns, Z):
    # node vectors (l, 1, ..): the points' axes of the inputs follow
    tail = (1,) * max(map(np.ndim, Z))
    return [col.reshape(col.shape + tail) for col in columns]


def _numpy_pack(v):
    if isinstance(v, np.ndarray):
        return v
    return np.array(np.broadcast_arrays(*v), dtype=float) if v else \
        np.zeros(0)


def _numpy_sum(v):
    # sum over the nodes (first axis), for each point in the order of a
    # 1-D sum (numpy's pairwise order depends on the axis and the strides):
    # the same value as the float path's at one point
    return _add_reduce(np.ascontiguousarray(np.moveaxis(v, 0, -1)), axis=-1)


#: numpy scalars (one point) or rows (many points along the last axis).
NUMPY = _namespace(
    "numpy", np, np, fmin=np.minimum, fmax=np.maximum,
    if_else=np.where, logic_and=np.logical_and,
    nodes=_numpy_nodes,
    vector=lambda x: np.asarray(x, dtype=float),
    const=lambda a: np.asarray(a, dtype=float),
    sum=_numpy_sum,
    pack=_numpy_pack,
)


def casadi_available():
    """Whether CasADi can be imported (the compiled path needs it)."""
    try:
        import casadi  # noqa: F401
    except ImportError:
        return False
    return True


_CASADI = None


def casadi_namespace():
    """The CasADi ``SX`` namespace (imports CasADi on first use).

    Raises
    ------
    ImportError
        If CasADi is not installed.
    """
    global _CASADI
    if _CASADI is None:
        import casadi as ca

        _CASADI = _namespace(
            "casadi", ca, ca, fmin=ca.fmin, fmax=ca.fmax,
            if_else=ca.if_else, logic_and=ca.logic_and,
            nodes=lambda columns, Z: [ca.DM(col) for col in columns],
            vector=lambda x: x if isinstance(x, ca.SX) else ca.vertcat(*x),
            const=lambda a: ca.DM(np.asarray(a, dtype=float)),
            sum=ca.sum1,
            pack=lambda v: v if isinstance(v, ca.SX) else (
                ca.vertcat(*v) if len(v) else ca.SX(0, 1)),
        )
    return _CASADI


@contextlib.contextmanager
def casadi_tracing():
    """Context in which numpy ufuncs on CasADi symbols return symbols.

    A user's function written with ``np.exp`` or ``np.sin`` then traces as
    it is. CasADi's legacy numpy behaviour, without its FutureWarning
    (numpy mode -1); the caller's mode is restored on exit. ``float()`` and
    ``int()`` of a symbol raise `TypeError` inside (CasADi's own give NaN,
    which would trace to a wrong constant).
    """
    import casadi as ca
    options = ca.GlobalOptions
    numpy_mode = hasattr(options, "setNumpyMode")
    if numpy_mode:
        mode = options.getNumpyMode()
        options.setNumpyMode(-1)
    # CasADi gives float(symbol) as NaN, silently: math.sin(x[0]) or
    # np.asarray(u, dtype=float) would trace to a NaN constant (a block
    # "without feedthrough", a NaN derivative); here it raises, so such a
    # function does not trace and the Python path runs it
    saved = ca.SX.__float__, ca.SX.__int__
    ca.SX.__float__ = _strict(saved[0], "float")
    ca.SX.__int__ = _strict(saved[1], "int")
    try:
        yield
    finally:
        ca.SX.__float__, ca.SX.__int__ = saved
        if numpy_mode:
            options.setNumpyMode(mode)


def _strict(convert, name):
    # SX's float() or int(), for constants only
    def strict(value):
        if not value.is_constant():
            raise TypeError(f"{name}() of a signal on CasADi symbols "
                            f"(math.sin, float(), np.asarray(.., dtype="
                            f"float) of a state or input): write it with "
                            f"numpy (np.sin) or the math namespace m")
        return convert(value)
    return strict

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
vectors) have their nodes on the first axis; builtin ``abs`` works on every
kind of number, so laws use it directly.
"""

import contextlib
import math
from types import SimpleNamespace

import numpy as np

from .rbf import _add_reduce, beta_from_basis

__all__ = ["FLOATS", "NUMPY", "casadi_namespace", "casadi_available",
           "casadi_tracing"]


def _float_if_else(cond, a, b):
    return a if cond else b


def _float_pack(v):
    # a list of floats as it is; a vector as a list
    return v if type(v) is list else list(map(float, np.ravel(v)))


#: Python floats, one point.
FLOATS = SimpleNamespace(
    name="floats",
    sqrt=math.sqrt, exp=math.exp, log=math.log, tanh=math.tanh,
    sin=math.sin, cos=math.cos, fmin=min, fmax=max,
    if_else=_float_if_else, logic_and=lambda a, b: a and b,
    # S(Z) as a numpy vector from q floats; beta(Z) as a float (2.13, 2.18)
    basis=lambda net, Z: net._basis_1d(Z),
    beta=lambda net, Z, eps, form: float(beta_from_basis(
        net._basis_1d(Z), eps, form)),
    vector=lambda x: np.array(x, dtype=float),
    const=lambda a: np.asarray(a, dtype=float),
    sum=lambda v: float(_add_reduce(v)),
    pack=_float_pack,
)


def _numpy_Z(Z):
    # q scalars or rows of N points -> (..., q), the basis' input
    return np.stack(np.broadcast_arrays(*Z), axis=-1).astype(float)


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
NUMPY = SimpleNamespace(
    name="numpy",
    sqrt=np.sqrt, exp=np.exp, log=np.log, tanh=np.tanh, sin=np.sin,
    cos=np.cos, fmin=np.minimum, fmax=np.maximum,
    if_else=np.where, logic_and=np.logical_and,
    basis=lambda net, Z: np.moveaxis(net._basis_batch(_numpy_Z(Z)), -1, 0),
    beta=lambda net, Z, eps, form: beta_from_basis(
        net._basis_batch(_numpy_Z(Z)), eps, form),
    vector=lambda x: np.asarray(x, dtype=float),
    const=lambda a: np.asarray(a, dtype=float),
    sum=lambda v: _numpy_sum(v),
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

        def basis(net, Z):
            # (2.13) s_m = exp(-sum_d (Z_d/lambda_d - mu_md/lambda_d)^2)
            r = 0
            for d, col in enumerate(net._scaled_columns):
                dz = Z[d] / net._widths[d] - ca.DM(col)
                r = r + dz * dz
            return ca.exp(-r)

        def beta(net, Z, eps, form):
            S = basis(net, Z)
            if form == "sum":
                # (2.18) beta = sum_m sqrt(s_m^2 + epsilon) + 1
                return ca.sum1(ca.sqrt(S * S + eps)) + 1
            # sqrt(l) sqrt(sum_m s_m^2 + epsilon) + 1
            return math.sqrt(net.n_nodes) * ca.sqrt(ca.sum1(S * S) + eps) + 1

        _CASADI = SimpleNamespace(
            name="casadi",
            sqrt=ca.sqrt, exp=ca.exp, log=ca.log, tanh=ca.tanh, sin=ca.sin,
            cos=ca.cos, fmin=ca.fmin, fmax=ca.fmax,
            if_else=ca.if_else, logic_and=ca.logic_and,
            basis=basis, beta=beta,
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
    (numpy mode -1); the caller's mode is restored on exit.
    """
    import casadi as ca
    options = ca.GlobalOptions
    if not hasattr(options, "setNumpyMode"):
        yield
        return
    mode = options.getNumpyMode()
    options.setNumpyMode(-1)
    try:
        yield
    finally:
        options.setNumpyMode(mode)

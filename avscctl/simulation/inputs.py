"""Time points and external inputs of a simulation, as
`control.input_output_response` takes them."""

import numpy as np

from .. import _checks

def _time_points(T):
    T = _checks.vector("T", T, broadcast=False)
    if T.size < 2:
        raise ValueError(f"T must hold at least 2 time points, got {T.size}")
    if np.any(np.diff(T) <= 0):
        raise ValueError("T must be strictly increasing")
    return T


def _n_inputs(sys, U, n_times):
    # Undeclared inputs are counted from U, as input_output_response does.
    if sys.ninputs is not None:
        return sys.ninputs
    shape = np.shape(U)
    if len(shape) == 2:
        return shape[0]
    return 1 if len(shape) == 0 or shape[0] == n_times else shape[0]


def _stack_inputs(U, n_times):
    """A list of scalars, vectors and rows stacked into rows, as
    `input_output_response` reads it (a list of `n_times` values is one
    row)."""
    if not isinstance(U, (list, tuple)) or len(U) == n_times:
        return U
    rows = []
    for i, u in enumerate(U):
        try:
            u = np.asarray(u, dtype=float)
        except (TypeError, ValueError):
            raise TypeError(f"U[{i}] must be numbers, got {u!r}") from None
        if u.ndim == 0 or (u.ndim == 1 and u.shape[0] != n_times):
            u = np.outer(u, np.ones(n_times))   # constant over time
        elif u.ndim == 1:
            u = u[None, :]
        elif not (u.ndim == 2 and u.shape[1] == n_times):
            raise ValueError(f"U[{i}] has shape {u.shape}: give a scalar, "
                             f"a vector or rows of {n_times} samples")
        rows.append(u)
    return np.vstack(rows) if rows else np.zeros((0, n_times))


def _input_array(U, ninputs, T, sys=None):
    n = T.size
    try:
        arr = np.asarray(U, dtype=float)
    except (TypeError, ValueError):
        raise TypeError("U must be a number or an array of numbers, "
                        f"got {U!r}") from None
    if sys is not None and ninputs == 0 and arr.size > 1 and (
            arr.ndim == 1 or arr.shape[-1] != n):
        # simulate(loop, T, X0) in the order of avscctl < 0.2
        raise ValueError(
            f"U (inputs) has {arr.size} values but {sys.name!r} has no "
            f"inputs: simulate takes python-control's order (sys, T, U, "
            f"X0); give the initial state as X0=...")
    if arr.ndim == 0:
        arr = np.full((ninputs, n), float(arr))
    elif arr.ndim == 1 and arr.size == ninputs:
        arr = np.repeat(arr[:, None], n, axis=1)      # constant input
    elif arr.ndim == 1 and ninputs == 1 and arr.size == n:
        arr = arr[None, :]
    elif arr.shape != (ninputs, n):
        raise ValueError(
            f"U must be a scalar, a vector of length {ninputs} or an array "
            f"of shape ({ninputs}, {n}), got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError("U must be finite")
    return arr


def _interpolate(T, U, t):
    """U sampled at T, linearly at t (a time or an array of times).

    As `input_output_response` does, extrapolating linearly outside T.
    """
    idx = np.clip(np.searchsorted(T, t, side="left"), 1, len(T) - 1)
    dt = (t - T[idx - 1]) / (T[idx] - T[idx - 1])
    return U[:, idx - 1] * (1.0 - dt) + U[:, idx] * dt


def _input_function(T, U):
    """``u(t)`` for the solver; no interpolation for a constant input."""
    if U.shape[0] == 0 or np.all(U == U[:, :1]):
        u0 = U[:, 0].copy()
        return lambda t: u0
    return lambda t: _interpolate(T, U, t)

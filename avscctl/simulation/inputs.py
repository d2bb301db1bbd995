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


def _input_function(pieces):
    """``u(t)`` for the solver from the input's `PiecewiseLinear`; no
    interpolation for a constant input.

    Linear between the points of `T`, evaluated on the input's pieces
    (`PiecewiseLinear.at`): the same numbers whichever points between its
    knots `U` is given on, so that the run does not depend on them.
    """
    if pieces.constant:
        u0 = pieces.U[:, 0].copy()
        return lambda t: u0
    return pieces.at


class PiecewiseLinear:
    """An input sampled at time points and linear between them, as the
    fewest affine pieces.

    Samples on one line are merged into one piece (an input given on a fine
    grid is the same function as on its knots), so the pieces' ends, the
    knots where the slope changes, are the only times a solver must stop
    at: adding time points does not change the run.

    Parameters
    ----------
    T : ndarray, shape (N,)
        Strictly increasing time points.
    U : ndarray, shape (ninputs, N)
        The input at them.

    Attributes
    ----------
    T, U : ndarray
    breaks : ndarray of int
        Indices into `T` of the pieces' ends (0 and N - 1 included).
    constant : bool
        One piece of slope 0.
    """

    def __init__(self, T, U):
        self.T = np.asarray(T, dtype=float)
        self.U = np.asarray(U, dtype=float).reshape(-1, self.T.size)
        self.breaks = _breaks(self.T, self.U)
        self.constant = bool(self.U.shape[0] == 0
                             or np.all(self.U == self.U[:, :1]))
        self._table = None

    @property
    def stops(self):
        """The knots inside ``(T[0], T[-1])``: times where the slope
        changes."""
        return self.T[self.breaks[1:-1]]

    def _pieces(self):
        # (start time, start value, slope) of each piece, and the piece of
        # each interval [T[j], T[j + 1]]
        a, b = self.breaks[:-1], self.breaks[1:]
        slope = (self.U[:, b] - self.U[:, a]) / (self.T[b] - self.T[a])
        piece = np.searchsorted(self.breaks, np.arange(self.T.size - 1),
                                side="right") - 1
        return self.T[a], self.U[:, a], slope, piece

    def controls(self, end=None):
        """The piece of each interval, ``(1 + 2 ninputs, N - 1)``: its start
        time, the value there and the slope, ``u(t) = u_a + s (t - t_a)``.

        Intervals of one piece get identical columns (an integrator that
        stops where its controls change stops at the knots only). `end`:
        the controls of ``T[:end]`` only.
        """
        ta, ua, slope, piece = self._pieces()
        out = np.vstack([ta[None, :], ua, slope])[:, piece]
        return out if end is None else out[:, :max(end - 1, 0)]

    def pieces(self, t0, t1):
        """``[(t_start, t_end, (t_a, u_a, slope))]``: `[t0, t1]` cut at the
        knots inside it, each part with its piece (the one of its
        midpoint)."""
        inner = self.stops[(self.stops > t0) & (self.stops < t1)]
        cuts = np.concatenate([[t0], inner, [t1]])
        ta, ua, slope, piece = self._pieces()
        out = []
        for lo, hi in zip(cuts[:-1], cuts[1:]):
            j = int(np.clip(np.searchsorted(self.T, 0.5 * (lo + hi)) - 1, 0,
                            self.T.size - 2))
            k = piece[j]
            out.append((float(lo), float(hi),
                        (float(ta[k]), ua[:, k], slope[:, k])))
        return out

    def __call__(self, t):
        """The input at the times `t` (an array), ``(ninputs, len(t))``,
        linear in `T` (`_interpolate`)."""
        return _interpolate(self.T, self.U, t)

    def at(self, t):
        """The input at one time `t`, from its piece: ``u_a + s (t -
        t_a)`` (extrapolated beyond `T`; at a knot, the piece after it)."""
        if np.ndim(t):
            return self(t)
        if self._table is None:
            ta, ua, slope, _ = self._pieces()
            self._table = (self.T[self.breaks[1:-1]], ta, ua.T.copy(),
                           slope.T.copy())
        knots, ta, ua, slope = self._table
        k = int(np.searchsorted(knots, t, side="right"))
        return ua[k] + slope[k] * (t - ta[k])


def _breaks(T, U):
    """Indices of the points of `T` where a row of `U`, linear between
    them, changes slope (both ends included).

    Points that lie on the line of their neighbours to rounding (64
    machine epsilons of the row's size, the slope times the times' size
    included) are not knots; a last pass makes every sample lie on its
    piece's line to that tolerance, so slope changes below it cannot add
    up along a long piece.
    """
    n = T.size
    ends = np.array([0, n - 1]) if n > 1 else np.array([0])
    if n <= 2 or U.shape[0] == 0:
        return ends
    dT = np.diff(T)
    S = np.diff(U, axis=1) / dT
    tol = 64 * np.finfo(float).eps * (
        np.max(np.abs(U), axis=1) + np.max(np.abs(S), axis=1)
        * np.max(np.abs(T)))[:, None]
    # how far the line through k-1, k misses the next point (and back)
    miss = np.abs(S[:, 1:] - S[:, :-1]) * np.minimum(dT[1:], dT[:-1])
    knots = np.flatnonzero(np.any(miss > tol, axis=0)) + 1
    breaks = np.union1d(ends, knots)
    for _ in range(64):
        a = breaks[np.searchsorted(breaks, np.arange(n), side="right") - 1]
        a = np.minimum(a, breaks[-2])
        b = breaks[np.searchsorted(breaks, a, side="right")]
        line = U[:, a] + (U[:, b] - U[:, a]) * ((T - T[a]) / (T[b] - T[a]))
        off = np.flatnonzero(np.any(np.abs(line - U) > tol, axis=0))
        if off.size == 0:
            break
        breaks = np.union1d(breaks, off)
    else:
        breaks = np.arange(n)              # (never: every point a knot)
    return breaks

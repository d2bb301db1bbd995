"""Observers as blocks: the measured output and its derivatives, estimated.

Two estimators of ``y, y', .., y^(n-1)`` from the measured ``y`` alone, each
one law over the math namespaces (`avscctl.namespaces`), so each traces,
compiles, runs sampled and exports to C as every other block
(`avscctl.law.LawSystem`):

- `high_gain_observer`: the Khalil-Praly high-gain observer of a chain of
  n integrators, gains from a Hurwitz polynomial and ``epsilon``, its
  estimates saturated outside a declared compact set so that the start-up
  peaking does not reach the plant; sampled as the observer of the
  sampled chain with the continuous error poles sampled
  (`SampledChainObserver`, exact on polynomials of degree < n, stable at
  any period), or with ``y`` held (the matrix exponential in closed form
  over the namespace, `CompanionExponential`), or by Euler;
- `levant_differentiator`: Levant's robust exact differentiator of any
  order (the recursive homogeneous sliding-mode form), finite-time exact on
  signals whose (k+1)-th derivative is bounded by ``L``; smoothed by
  default (`smooth_signed_power`), so that CVODES integrates it; sampled
  by the Euler step with Taylor terms of Livne and Levant.

Both blocks read one input (`measured`, default ``"y"``) and give the
estimates ``xhat[0] .. xhat[n-1]`` (``xhat[i]`` estimates the i-th
derivative of the measured signal, that is ``x[i]`` of the chain ``x_1 =
y, x_{i+1} = x_i'``; rename with ``estimate=``), then their own states
(``xi[i]``, ``zeta[i]``; ``state=``). Neither output depends on the input
at the same instant: no direct feedthrough. The equations, the assumptions
and the references are in ``docs/observers.md``.
"""

from __future__ import annotations

import math
import sys

import numpy as np

from . import _checks
from .law import LawSystem

__all__ = ["high_gain_observer", "levant_differentiator", "observer_from",
           "OBSERVERS", "hurwitz_gains", "epsilon_floor",
           "high_gain_matrices", "euler_step_limit", "high_gain_rates",
           "saturate", "levant_rates", "signed_power", "smooth_signed_power",
           "levant_taylor_step", "CompanionExponential",
           "SampledChainObserver", "LEVANT_LAMBDAS",
           "LEVANT_LAMBDAS_2005", "SMOOTH_SATURATION_WIDTH"]

#: Levant's recursive-form parameters lambda_0 .. lambda_5, enough for
#: differentiators of order k <= 5 (Levant 2003, Int. J. Control 76(9-10),
#: the set the literature quotes from it): the differentiator of order k
#: uses lambda_0 .. lambda_k.
LEVANT_LAMBDAS = (1.1, 1.5, 2.0, 3.0, 5.0, 8.0)

#: The larger set quoted from Levant's later papers (Levant 2005,
#: Automatica 41(5); Shtessel et al. 2014, "Sliding Mode Control and
#: Observation"): ``lambdas=LEVANT_LAMBDAS_2005``.
LEVANT_LAMBDAS_2005 = (1.1, 1.5, 3.0, 5.0, 8.0, 12.0)

#: Half-width h of the smooth saturation's blend. `saturate` is the
#: identity on ``|x| <= (1 - h) M`` and constant M beyond ``(1 + h) M``.
SMOOTH_SATURATION_WIDTH = 0.1


# -- the high-gain observer -------------------------------------------------

def hurwitz_gains(n, coefficients=None):
    """The gains ``a_i`` of ``s^n + sum_i a_i s^(n-i)``, checked Hurwitz by
    its roots.

    Parameters
    ----------
    n : int
        Order, >= 1.
    coefficients : sequence of float, optional
        ``a_1 .. a_n``. Default: the binomial coefficients of ``(s + 1)^n``
        (every observer pole at ``-1/epsilon``).

    Returns
    -------
    tuple of float

    Raises
    ------
    ValueError
        If `coefficients` has not n values, or the polynomial has a root
        with real part >= 0 (named, with the roots).
    """
    n = _checks.count("n", n)
    if coefficients is None:
        return tuple(float(math.comb(n, i)) for i in range(1, n + 1))
    a = _checks.vector("coefficients", coefficients, length=n,
                       broadcast=False)
    roots = np.roots(np.r_[1.0, a])
    if np.any(roots.real >= 0):
        raise ValueError(
            f"coefficients must make s^{n} + a_1 s^{n - 1} + .. + a_{n} "
            f"Hurwitz (every root with real part < 0), got {a.tolist()} "
            f"with roots {np.round(roots, 6).tolist()}")
    return tuple(float(v) for v in a)


def epsilon_floor(coefficients):
    """The smallest epsilon the high-gain observer's arithmetic holds.

    The gains are ``a_i / epsilon^i`` (up to ``a_n / epsilon^n``) and the
    sampled forms scale by ``epsilon^i``: every gain must be a finite
    double (``<= sys.float_info.max``, 1.8e308) and ``epsilon^n`` a normal
    one (``>= sys.float_info.min``, 2.2e-308; below, each power keeps fewer
    bits, and from 5e-324 on it is 0 and the gains infinite). So
    ``epsilon >= max_i max((a_i / DBL_MAX)^(1/i), DBL_MIN^(1/n))``:
    1.5e-154 for n = 2, 2.8e-103 for n = 3 with the default gains.

    Parameters
    ----------
    coefficients : sequence of float
        ``a_1 .. a_n`` (`hurwitz_gains`).

    Returns
    -------
    float
    """
    a = [float(v) for v in coefficients]
    n = len(a)
    # in logarithms: the powers themselves are what overflows
    low = math.log(sys.float_info.min) / n
    for i, ai in enumerate(a, start=1):
        low = max(low, (math.log(ai) - math.log(sys.float_info.max)) / i)
    return math.exp(low) * (1 + 1e-12)          # rounding of exp and log


def _check_epsilon(epsilon, a):
    """`epsilon` > 0 and not below `epsilon_floor`, as a float."""
    epsilon = _checks.positive("epsilon", epsilon)
    floor = epsilon_floor(a)
    if epsilon < floor:
        raise ValueError(
            f"epsilon must be >= {floor:.3g} for n = {len(a)}: the "
            f"observer's gains a_i / epsilon^i must be finite doubles and "
            f"epsilon^{len(a)} a normal one (see epsilon_floor), got "
            f"{epsilon:g}")
    return epsilon


def high_gain_matrices(n, epsilon, coefficients=None):
    """The observer as a linear system, ``xi' = A xi + l y``, in numbers.

    ``A[i, i+1] = 1``, ``A[i, 0] = -a_{i+1} / epsilon^{i+1}``, ``l[i] =
    a_{i+1} / epsilon^{i+1}`` (0-based rows); the estimation error of a
    chain of integrators ``x_n' = phi`` obeys ``e' = A e + b phi``, ``b =
    (0, .., 0, 1)``.

    Parameters
    ----------
    n : int
    epsilon : float
        > 0.
    coefficients : sequence of float, optional
        As in `hurwitz_gains`.

    Returns
    -------
    A : ndarray, shape (n, n)
    l : ndarray, shape (n,)
    """
    a = hurwitz_gains(n, coefficients)
    epsilon = _check_epsilon(epsilon, a)
    gains = np.array(_gains(a, epsilon))
    A = np.diag(np.ones(n - 1), 1)
    A[:, 0] -= gains
    return A, gains


def euler_step_limit(epsilon, coefficients):
    """The largest sample period at which forward Euler keeps the high-gain
    observer stable: ``|1 + dt lambda_j / epsilon| < 1`` for every root
    ``lambda_j`` of the gain polynomial, ``dt < 2 epsilon min_j
    (-Re lambda_j) / |lambda_j|^2``; ``2 epsilon`` for ``(s + 1)^n``.

    Parameters
    ----------
    epsilon : float
        > 0.
    coefficients : sequence of float
        ``a_1 .. a_n`` (Hurwitz).

    Returns
    -------
    float
    """
    roots = np.roots(np.r_[1.0, np.asarray(coefficients, dtype=float)])
    return float(2 * epsilon * np.min(-roots.real / np.abs(roots) ** 2))


def _gains(a, epsilon):
    # a_i / epsilon^i: numbers or symbols
    return [ai / epsilon ** (i + 1) for i, ai in enumerate(a)]


def high_gain_rates(xi, y, gains):
    """The high-gain observer's right-hand side.

    ``xi_i' = xi_{i+1} + (a_i / epsilon^i) (y - xi_1)`` for i < n and
    ``xi_n' = (a_n / epsilon^n) (y - xi_1)``: the chain's unknown last
    derivative (``x_n' = F(x, u)``) is taken as 0: with F bounded its
    effect on ``xi_i`` is ``O(epsilon^{n-i+1})`` (Khalil and Praly 2014).

    Parameters
    ----------
    xi : sequence
        The estimates ``xi_1 .. xi_n``.
    y : scalar
        The measured output.
    gains : sequence
        ``a_i / epsilon^i``.

    Returns
    -------
    list
        ``xi_1' .. xi_n'``.
    """
    n = len(gains)
    innovation = y - xi[0]
    return [(xi[i + 1] if i < n - 1 else 0.0) + gains[i] * innovation
            for i in range(n)]


def saturate(value, bound, m, smooth=False):
    """``M sat(x / M)``: the estimate kept in ``[-M, M]``.

    Plain (Khalil's choice, `smooth` False): ``min(max(x, -M), M)``.
    Smooth: C^1, the identity on ``|x| <= (1 - h) M``, M beyond ``(1 + h)
    M`` and a quadratic blend between (``h`` =
    `SMOOTH_SATURATION_WIDTH`): ``x - M (c_+^2 - c_-^2) / (4h)``, ``c_pm =
    min(max(pm x / M - (1 - h), 0), 2h)``, clipped to ``[-M, M]``.

    Parameters
    ----------
    value : scalar
    bound : float
        M > 0.
    m : namespace
    smooth : bool

    Returns
    -------
    scalar
    """
    if not smooth:
        return m.fmin(m.fmax(value, -bound), bound)
    h = SMOOTH_SATURATION_WIDTH
    r = value / bound
    up = m.fmin(m.fmax(r - (1 - h), 0.0), 2 * h)
    down = m.fmin(m.fmax(-r - (1 - h), 0.0), 2 * h)
    # (the correction added to x itself: the identity inside is exact)
    blended = value - bound * (up * up - down * down) / (4 * h)
    return m.fmin(m.fmax(blended, -bound), bound)


class CompanionExponential:
    """``expm(A_0 s)`` of a constant matrix, for a scalar ``s`` given at
    call time on any math namespace (a symbol on the compiled path).

    ``A_0`` is the high-gain observer's matrix at ``epsilon = 1``; at any
    epsilon ``expm(A dt) = D^-1 expm(A_0 dt / epsilon) D``, ``D = diag(1,
    epsilon, .., epsilon^{n-1})``, so this one function of ``s = dt /
    epsilon`` gives the exact discretisation for every epsilon and dt.

    Closed form by the spectral decomposition: the roots of the gain
    polynomial in clusters C (a repeated root is one cluster), each with its
    spectral projector ``P_C`` (a contour integral of the resolvent) and
    nilpotent part ``N_C = (A_0 - c I) P_C``, ``c = tr(A_0 P_C) / tr(P_C)``:
    ``expm(A_0 s) = sum_C e^{c s} sum_k s^k N_C^k P_C / k!``, in real
    arithmetic (a complex pair as ``2 e^{sigma s} (cos(omega s) Re -
    sin(omega s) Im)``). The clustering and the number of terms are chosen
    at construction as those closest to `scipy.linalg.expm` over ``s`` from
    1e-3 to well past the slowest decay; `error` is that distance.

    Parameters
    ----------
    matrix : array_like, shape (n, n)
        A Hurwitz matrix whose characteristic polynomial has the roots
        `roots`.
    roots : array_like, shape (n,)

    Attributes
    ----------
    error : float
        Largest entry of ``|closed form - expm| / max(1, |expm|)`` over the
        check points.

    Raises
    ------
    ValueError
        If no closed form reaches 1e-9 of `scipy.linalg.expm`.
    """

    _THRESHOLDS = (1e-8, 1e-6, 1e-4, 1e-3, 1e-2, 3e-2, 1e-1)
    _EXTRA_TERMS = (0, 1, 2, 4, 8)

    def __init__(self, matrix, roots):
        from scipy.linalg import expm
        A = np.asarray(matrix, dtype=float)
        roots = np.asarray(roots, dtype=complex)
        self.n = A.shape[0]
        slowest = float(np.min(-roots.real))
        points = np.logspace(-3, math.log10(60.0 / slowest), 48)
        exact = [expm(A * s) for s in points]
        best = None
        for threshold in self._THRESHOLDS:
            for extra in self._EXTRA_TERMS:
                try:
                    terms = _spectral_terms(A, roots, threshold, extra)
                except np.linalg.LinAlgError:
                    continue
                error = max(float(np.max(np.abs(
                    _evaluate_terms(terms, s) - ref)) / max(
                        1.0, float(np.max(np.abs(ref)))))
                    for s, ref in zip(points, exact))
                if best is None or error < best[0]:
                    best = (error, terms)
            if best is not None and best[0] < 1e-13:
                break                       # at rounding: look no further
        if best is None or best[0] > 1e-9:
            raise ValueError(
                "coefficients: no closed-form matrix exponential of the "
                "observer reaches 1e-9 (roots "
                f"{np.round(roots, 6).tolist()}); use sampled='matched' or "
                "'euler'")
        self.error, self._terms = best
        self._last = (None, None)

    def __call__(self, s, m):
        """``expm(A_0 s)`` as nested lists of scalars of namespace `m`.

        Parameters
        ----------
        s : scalar
            A float or a symbol.
        m : namespace

        Returns
        -------
        list of list
        """
        key = (m.name, s) if isinstance(s, float) else None
        if key is not None and self._last[0] == key:
            return self._last[1]      # the same period and epsilon again
        n = self.n
        out = [[0.0] * n for _ in range(n)]
        for sigma, omega, re, im in self._terms:
            decay = m.exp(sigma * s)
            cos, sin = ((m.cos(omega * s), m.sin(omega * s)) if omega
                        else (1.0, 0.0))
            powers = [1.0]
            for _ in range(1, len(re)):
                powers.append(powers[-1] * s)
            for i in range(n):
                for j in range(n):
                    acc = 0.0
                    for k in range(len(re)):
                        if re[k][i][j]:
                            acc = acc + powers[k] * re[k][i][j] * cos
                        if omega and im[k][i][j]:
                            acc = acc - powers[k] * im[k][i][j] * sin
                    out[i][j] = out[i][j] + decay * acc
        if key is not None:
            self._last = (key, out)
        return out


class SampledChainObserver:
    """The high-gain observer of the sampled chain: its error poles are the
    continuous observer's, sampled.

    ``xi_{k+1} = Phi xi_k + K (y_k - xi_{1,k})``, ``Phi = expm(A_c dt)``
    (``A_c`` the shift: ``Phi[i, j] = dt^{j-i} / (j-i)!``), ``K = p(Phi)
    O^-1 e_n`` (Ackermann) with ``p(z) = prod_j (z - exp(lambda_j dt /
    epsilon))`` over the roots ``lambda_j`` of the gain polynomial and ``O``
    the observability matrix of ``(Phi, e_1)``. Written without
    cancellation: with ``Phi = T^-1 Phi_1 T``, ``T = diag(1, dt, ..,
    dt^{n-1})`` and ``W = Phi_1 - I``, ``K = T^-1 prod_j (W + d_j I)
    O_1^-1 e_n``, ``d_j = 1 - exp(lambda_j dt / epsilon)`` (a complex pair
    as one real quadratic factor). The error of a chain whose n-th
    derivative is 0 then obeys ``e_{k+1} = (Phi - K e_1^T) e_k`` exactly.

    Parameters
    ----------
    coefficients : sequence of float
        ``a_1 .. a_n`` (Hurwitz).
    """

    def __init__(self, coefficients):
        a = np.asarray(coefficients, dtype=float)
        n = self.n = a.size
        roots = np.roots(np.r_[1.0, a])
        # one factor per real root, one per complex pair (LAPACK gives the
        # pairs exactly conjugate)
        self._real = [float(r.real) for r in roots if r.imag == 0]
        self._pairs = [(float(r.real), float(r.imag)) for r in roots
                       if r.imag > 0]
        phi1 = np.array([[1.0 / math.factorial(j - i) if j >= i else 0.0
                          for j in range(n)] for i in range(n)])
        self._W = (phi1 - np.eye(n)).tolist()     # floats: symbols mix
        O1 = np.array([np.linalg.matrix_power(phi1, k)[0] for k in range(n)])
        self._v = np.linalg.solve(O1, np.eye(n)[-1]).tolist()

    def gain(self, dt, epsilon, m):
        """K for the period and epsilon (numbers or symbols).

        Parameters
        ----------
        dt : float
        epsilon : scalar
        m : namespace

        Returns
        -------
        list
        """
        n, W = self.n, self._W

        def times_w(vec):
            return [sum(W[i][j] * vec[j] for j in range(i + 1, n))
                    for i in range(n)]
        s = dt / epsilon
        vec = list(self._v)
        for lam in self._real:
            d = 1.0 - m.exp(lam * s)          # (W + d I) vec
            vec = [w + d * v for w, v in zip(times_w(vec), vec)]
        for sigma, omega in self._pairs:
            decay = m.exp(sigma * s)
            c = decay * m.cos(omega * s)
            # (W + d I)(W + conj(d) I) = W^2 + 2 Re(d) W + |d|^2 I
            wv = times_w(vec)
            wwv = times_w(wv)
            re2, mod2 = 2.0 * (1.0 - c), 1.0 - 2.0 * c + decay * decay
            vec = [a2 + re2 * a1 + mod2 * v
                   for a2, a1, v in zip(wwv, wv, vec)]
        return [vec[i] / dt ** i for i in range(n)]

    def step(self, xi, y, dt, epsilon, m):
        """``xi_{k+1}`` from ``xi_k`` and the sample ``y_k``.

        Parameters
        ----------
        xi : sequence
        y : scalar
        dt : float
        epsilon : scalar
        m : namespace

        Returns
        -------
        list
        """
        n = self.n
        K = self.gain(dt, epsilon, m)
        innovation = y - xi[0]
        return [sum(dt ** (j - i) / math.factorial(j - i) * xi[j]
                    for j in range(i, n)) + K[i] * innovation
                for i in range(n)]


def _clusters(roots, tolerance):
    # single linkage: roots closer than the tolerance are one cluster
    label = list(range(len(roots)))

    def find(i):
        while label[i] != i:
            i = label[i]
        return i
    for i in range(len(roots)):
        for j in range(i + 1, len(roots)):
            if abs(roots[i] - roots[j]) <= tolerance:
                label[find(i)] = find(j)
    groups = {}
    for i, r in enumerate(roots):
        groups.setdefault(find(i), []).append(r)
    return [np.array(g) for g in groups.values()]


def _spectral_terms(A, roots, threshold, extra):
    """Per cluster (one of each complex pair): (sigma, omega, real parts,
    imaginary parts) of ``f P_C N_C^k / k!``, f = 2 for a pair, else 1."""
    n = A.shape[0]
    scale = max(1.0, float(np.max(np.abs(roots))))
    groups = _clusters(roots, threshold * scale)
    eye = np.eye(n)
    terms = []
    for g in groups:
        if g.mean().imag < -1e-9 * scale:
            continue                        # its conjugate stands for it
        others = [r for h in groups if h is not g for r in h]
        if others:
            # the projector: the resolvent around the cluster, on a circle
            # half-way to the nearest other root (trapezoidal rule, exact
            # to rounding for this analytic integrand)
            centre = g.mean()
            rho = float(np.min(np.abs(np.array(others) - centre))) / 2
            P = np.zeros((n, n), dtype=complex)
            for w in np.exp(2j * np.pi * np.arange(128) / 128):
                P += rho * w * np.linalg.inv((centre + rho * w) * eye - A)
            P /= 128
        else:
            P = eye.astype(complex)
        c = np.trace(A @ P) / np.trace(P).real   # the cluster's mean root
        real = abs(c.imag) <= 1e-9 * scale
        nil = (A - (c.real if real else c) * eye) @ P
        mats, term = [P], P
        for k in range(1, len(g) + extra):
            term = nil @ term / k
            mats.append(term)
        f = 1.0 if real else 2.0
        # (entries as Python floats: numpy scalars do not mix with symbols)
        terms.append((float(c.real), 0.0 if real else float(c.imag),
                      [(f * M.real).tolist() for M in mats],
                      [(f * M.imag).tolist() for M in mats]))
    return terms


def _evaluate_terms(terms, s):
    # the closed form in numbers (the construction's check)
    out = 0.0
    for sigma, omega, re, im in terms:
        out = out + math.exp(sigma * s) * sum(
            s ** k * (math.cos(omega * s) * np.array(re[k])
                      - math.sin(omega * s) * np.array(im[k]))
            for k in range(len(re)))
    return out


def high_gain_observer(n, epsilon, coefficients=None, *, measured="y",
                       bounds=None, saturation="plain", estimate="xhat",
                       state="xi", start=True, sampled="matched",
                       name="observer"):
    """The Khalil-Praly high-gain observer of a chain of n integrators.

    Estimates ``xi_1 .. xi_n`` of ``y, y', .., y^(n-1)`` from ``y``
    (`high_gain_rates`)::

        xi_i' = xi_{i+1} + (a_i / epsilon^i) (y - xi_1),   i < n
        xi_n' = (a_n / epsilon^n) (y - xi_1)

    The chain's last derivative ``y^(n) = F(x, u)`` is unknown and taken as
    0 in the observer; with F bounded on the compact set the error is
    ``O(epsilon^{n-i+1})`` in ``xi_i`` after a transient of ``O(epsilon)``
    seconds (the scaled error ``eta_i = (x_i - xi_i) / epsilon^{n-i}``
    obeys ``epsilon eta' = A_0 eta + epsilon b F``). Over the transient
    the estimates peak, ``xi_i ~ 1/epsilon^{i-1}``: the outputs are
    saturated outside a declared compact set, ``xhat_i = M_i sat(xi_i /
    M_i)`` (`saturate`), so that the peaking does not reach the plant
    (Esfandiari and Khalil 1992).

    Parameters
    ----------
    n : int
        Order of the chain (the relative degree), >= 1.
    epsilon : float
        > 0; the observer poles are the roots of the gain polynomial over
        epsilon. Parameter ``{name}_epsilon``. At least `epsilon_floor`
        (1.5e-154 for n = 2): below, a gain ``a_i / epsilon^i`` overflows
        or ``epsilon^n`` loses its precision.
    coefficients : sequence of float, optional
        ``a_1 .. a_n`` of a Hurwitz ``s^n + a_1 s^{n-1} + .. + a_n``
        (checked by its roots). Default ``(s + 1)^n``: the binomial
        coefficients.
    measured : str
        Name of the input: the measured signal.
    bounds : float or sequence of float, optional
        ``M_1 .. M_n`` > 0 (one number: the same for every estimate): the
        compact set the estimates are kept in. None: no saturation
        (``xhat = xi``).
    saturation : {"plain", "smooth"}
        Plain ``min(max(xi, -M), M)`` (Khalil's choice; it traces and
        leaves the observer's own dynamics smooth, so CVODES meets a kink
        only in what the controller reads), or the C^1 one of `saturate`.
    estimate, state : str
        Names of the saturated estimates, ``{estimate}[i]``, and of the
        states, ``{state}[i]``, also outputs (i = 0 .. n-1). ``estimate="x"``
        gives the plant-state names the AVSC designs read.
    start : bool
        True: at the first instant of a loop or of the sampled controller
        (`LawSystem.start`) ``xi_1`` starts at the measured ``y``, the
        others where they are (the largest part of the peaking is gone:
        for n = 2 none is left). False: where they are.
    sampled : {"matched", "zoh", "euler"}
        The sampled form (`LawSystem.sampled`), one step per period dt:

        - "matched" (default): the observer of the sampled chain,
          ``xi_{k+1} = Phi xi_k + K (y_k - xi_{1,k})``, ``Phi = expm(A_c
          dt)`` the chain's exact transition (``Phi[i, j] = dt^{j-i} /
          (j-i)!``) and K placing the error poles at the continuous ones
          sampled, ``exp(lambda_j dt / epsilon)`` (`SampledChainObserver`).
          Exact on polynomials of degree < n, stable at any period, the
          continuous observer for ``dt << epsilon`` and the deadbeat one
          (backward differences) for ``dt >> epsilon``.
        - "zoh": the exact discretisation with ``y`` held over the period,
          ``xi_{k+1} = xi* + expm(A dt) (xi_k - xi*)``, ``xi* = (y_k, 0, ..,
          0)`` (`CompanionExponential`): stable at any period, but the held
          staircase has no slope, so at ``dt ~ epsilon`` the derivative
          estimates collapse (measured: y = sin t, n = 2, epsilon = 0.01,
          dt = 0.02, ``max |x_2 - xi_2|`` 0.28 against 0.036 matched).
        - "euler": ``xi + dt xi'``, stable only for ``dt <
          euler_step_limit(epsilon, coefficients)`` (``2 epsilon`` for
          ``(s + 1)^n``): the observer is stiff.
    name : str
        Block name.

    Returns
    -------
    LawSystem
        Input `measured`; states ``{state}[i]``; outputs ``{estimate}[i]``
        then ``{state}[i]``; parameter ``{name}_epsilon``; no direct
        feedthrough.

    Raises
    ------
    ValueError
        If n < 1, epsilon <= 0 or below `epsilon_floor`, the coefficients
        are not Hurwitz or not n, a bound is <= 0, or a name clashes (each
        naming the argument).

    Examples
    --------
    >>> obs = high_gain_observer(2, 0.01, bounds=[2.0, 5.0])
    >>> obs.output_labels
    ['xhat[0]', 'xhat[1]', 'xi[0]', 'xi[1]']
    >>> obs.dynamics(0.0, [0.0, 0.0], [1.0]).tolist()   # a_i / eps^i (y - xi_1)
    [200.0, 10000.0]
    """
    n = _checks.count("n", n)
    a = hurwitz_gains(n, coefficients)
    epsilon = _check_epsilon(epsilon, a)
    smooth = _checks.choice("saturation", saturation,
                            ("plain", "smooth")) == "smooth"
    _checks.choice("sampled", sampled, ("matched", "zoh", "euler"))
    M = _bounds(bounds, n)
    outputs, states = _names(n, measured, estimate, state)
    key_eps = f"{name}_epsilon"

    def law(t, x, u, p, m):
        xi = [x[i] for i in range(n)]
        xhat = xi if M is None else [saturate(xi[i], M[i], m, smooth)
                                     for i in range(n)]
        if u is None:                           # no feedthrough: output only
            return xhat + xi, None
        return xhat + xi, high_gain_rates(xi, u[0], _gains(a, p[key_eps]))

    if sampled == "matched":
        poles = SampledChainObserver(a)

        def sampled_law(x, u, dx, dt, p, m):
            return poles.step([x[i] for i in range(n)], u[0], dt,
                              p[key_eps], m)
    elif sampled == "zoh":
        A0, _ = high_gain_matrices(n, 1.0, a)
        exponential = CompanionExponential(A0, np.roots(np.r_[1.0, a]))

        def sampled_law(x, u, dx, dt, p, m):
            # xi_{k+1} = xi* + D^-1 expm(A_0 dt/eps) D (xi_k - xi*), y held
            eps = p[key_eps]
            phi = exponential(dt / eps, m)
            d = [x[0] - u[0]] + [x[j] for j in range(1, n)]
            scale = [eps ** j for j in range(n)]          # D
            return [(u[0] if i == 0 else 0.0)
                    + sum(phi[i][j] * (scale[j] * d[j]) for j in range(n))
                    / scale[i] for i in range(n)]
    else:
        sampled_law = None                  # forward Euler, LawSystem's own

    def start_law(t, x, u, p, m):
        return [u[0]] + [x[i] for i in range(1, n)]     # xi_1(t0) = y(t0)

    key = ("high-gain-observer", n, a, M, smooth, measured, estimate, state,
           bool(start), sampled)
    return LawSystem(law, inputs=[measured], outputs=outputs, states=states,
                     params={key_eps: epsilon}, name=name, feedthrough=False,
                     key=key, positive=[key_eps],
                     sampled=sampled_law,
                     start=start_law if start else None)


def _bounds(bounds, n):
    if bounds is None:
        return None
    return tuple(float(v) for v in _checks.vector("bounds", bounds, length=n,
                                                  positive=True))


def _names(n, measured, estimate, state):
    for what, value in (("measured", measured), ("estimate", estimate),
                        ("state", state)):
        if not isinstance(value, str) or not value:
            raise TypeError(f"{what} must be a non-empty string, got "
                            f"{value!r}")
    if estimate == state:
        raise ValueError(f"estimate and state must differ, both {state!r}")
    outputs = [f"{estimate}[{i}]" for i in range(n)]
    states = [f"{state}[{i}]" for i in range(n)]
    if measured in outputs + states:
        raise ValueError(f"measured {measured!r} is also an output of the "
                         f"block; rename estimate= or state=")
    return outputs + states, states


# -- Levant's differentiator ------------------------------------------------

def signed_power(s, alpha, m):
    """``|s|^alpha sign(s)``, exact (discontinuous at 0 for alpha = 0).

    Parameters
    ----------
    s : scalar
    alpha : float
        In [0, 1).
    m : namespace

    Returns
    -------
    scalar
    """
    if alpha == 0:
        return m.if_else(s > 0, 1.0, m.if_else(s < 0, -1.0, 0.0))
    return m.if_else(s >= 0, 1.0, -1.0) * abs(s) ** alpha


def smooth_signed_power(s, alpha, delta, m):
    """``s (s^2 + delta^2)^{(alpha - 1)/2}``: ``|s|^alpha sign(s)`` for
    ``|s| >> delta``, linear (slope ``delta^{alpha-1}``) for ``|s| <<
    delta``, smooth everywhere; ``s / sqrt(s^2 + delta^2)`` for the sign.

    Parameters
    ----------
    s : scalar
    alpha : float
        In [0, 1).
    delta : scalar
        > 0.
    m : namespace

    Returns
    -------
    scalar
    """
    return s * (s * s + delta * delta) ** ((alpha - 1) / 2)


def levant_rates(z, f, lipschitz, lambdas, power):
    """Levant's differentiator of order k = len(z) - 1, recursive form.

    ``z_i' = v_i``, ``v_i = -lambda_{k-i} L^{1/(k-i+1)} |z_i -
    v_{i-1}|^{(k-i)/(k-i+1)} sign(z_i - v_{i-1}) + z_{i+1}`` (``v_{-1} =
    f``, no ``z_{k+1}``): the last, ``z_k' = -lambda_0 L sign(z_k -
    v_{k-1})`` (Levant 2003, eq. for the k-th order differentiator).

    Parameters
    ----------
    z : sequence
        ``z_0 .. z_k``.
    f : scalar
        The measured signal.
    lipschitz : scalar
        L > 0, a bound of ``|f^(k+1)|``.
    lambdas : sequence of float
        ``lambda_0 .. lambda_k``.
    power : callable
        ``power(s, alpha, i) -> |s|^alpha sign(s)`` at level i (exact or
        smoothed).

    Returns
    -------
    list
        ``v_0 .. v_k``.
    """
    k = len(z) - 1
    target, rates = f, []
    for i in range(k + 1):
        j = k - i                               # order left below level i
        v = -lambdas[j] * lipschitz ** (1.0 / (j + 1)) * power(
            z[i] - target, j / (j + 1), i)
        if i < k:
            v = v + z[i + 1]
        rates.append(v)
        target = v
    return rates


def levant_taylor_step(z, rates, dt):
    """One sample of the differentiator (Livne and Levant 2014).

    ``z_i <- z_i + dt v_i + sum_{j=2}^{k-i} dt^j / j! z_{i+j}``: Euler with
    the Taylor terms of the chain, which keeps the accuracy orders of the
    continuous differentiator, ``|z_i - f^(i)| = O(L dt^{k-i+1})``.

    Parameters
    ----------
    z, rates : sequence
        ``z_0 .. z_k`` and ``v_0 .. v_k`` at the instant.
    dt : float
        Sample period.

    Returns
    -------
    list
    """
    k = len(z) - 1
    return [z[i] + dt * rates[i] + sum(dt ** j / math.factorial(j) * z[i + j]
                                       for j in range(2, k - i + 1))
            for i in range(k + 1)]


def levant_differentiator(order, lipschitz, *, measured="y",
                          name="differentiator", lambdas=None,
                          resolution=1e-6, bounds=None, saturation="plain",
                          estimate="xhat", state="zeta", start=True):
    """Levant's robust exact differentiator of order k (`levant_rates`).

    ``z_0 .. z_k`` estimate ``f, f', .., f^(k)`` of the measured f; on
    noise-free signals with ``|f^(k+1)| <= L`` they are exact after a
    finite time (Levant 2003), and under noise of size eta the error of
    ``z_i`` is ``O(L^{i/(k+1)} eta^{(k+1-i)/(k+1)})``.

    The sign makes the right-hand side discontinuous: CVODES and LSODA
    then step at the chattering's scale, or stop. By default each
    ``|s|^alpha sign(s)`` is smoothed (`smooth_signed_power`) with, at
    level i, ``delta_i = L^{i/(k+1)} eta^{(k+1-i)/(k+1)}``, ``eta`` =
    `resolution` (in the units of f): the homogeneous choice, ``delta_i =
    L theta^{k+1-i}`` with ``theta = (eta / L)^{1/(k+1)}``. The smoothed
    differentiator is then linear near the origin with time constants
    ``theta / lambda_j``, and its error after convergence is of the size
    the exact one has under measurement noise of size eta, ``|z_i -
    f^(i)| ~ L^{i/(k+1)} eta^{(k+1-i)/(k+1)}``: nothing is lost where the
    noise is at least eta. eta must stay well above the solver's absolute
    tolerance (the default 1e-6 against `avscctl.simulate`'s 1e-8): below
    it the solver sees the discontinuous form again.

    Parameters
    ----------
    order : int
        k >= 0 (0: Levant's filter ``z' = -lambda_0 L sign(z - f)``), at
        most ``len(lambdas) - 1``.
    lipschitz : float
        L > 0. Parameter ``{name}_lipschitz``.
    measured : str
        Name of the input.
    name : str
        Block name.
    lambdas : sequence of float, optional
        ``lambda_0 .. lambda_k`` (> 0). Default `LEVANT_LAMBDAS` (Levant
        2003), enough for k <= 5.
    resolution : float or None
        eta > 0 (parameter ``{name}_resolution``), such that each
        ``delta_i`` squared is a normal, finite double (about 1e-154 <
        delta_i < 1e154: the smoothed power divides by it), or None: the exact,
        discontinuous form (for the sampled form, `levant_taylor_step`;
        continuous-time solvers stall on it).
    bounds, saturation, estimate, state, start
        As in `high_gain_observer` (``start``: ``z_0`` starts at the
        measured f).

    Returns
    -------
    LawSystem
        Input `measured`; states ``{state}[i]``; outputs ``{estimate}[i]``
        then ``{state}[i]`` (i = 0 .. k); parameters ``{name}_lipschitz``
        (and ``{name}_resolution``); no direct feedthrough; sampled by
        `levant_taylor_step`.

    Raises
    ------
    ValueError
        If order < 0 or above the lambda table, lipschitz <= 0, resolution
        <= 0, a lambda <= 0, a bound <= 0 (each naming the argument).

    Examples
    --------
    >>> d = levant_differentiator(2, 1.0)
    >>> d.output_labels[:3]
    ['xhat[0]', 'xhat[1]', 'xhat[2]']
    """
    k = _checks.count("order", order, minimum=0)
    table = LEVANT_LAMBDAS if lambdas is None else tuple(
        float(v) for v in _checks.vector("lambdas", lambdas,
                                         positive=True, broadcast=False))
    if k >= len(table):
        raise ValueError(f"order must be <= {len(table) - 1} for the "
                         f"{len(table)} lambdas given (lambda_0 .. lambda_"
                         f"{len(table) - 1}), got {k}; pass lambdas= of "
                         f"length order + 1")
    lam = table[:k + 1]
    lipschitz = _checks.positive("lipschitz", lipschitz)
    if resolution is not None:
        resolution = _check_resolution(resolution, lipschitz, k)
    smooth_sat = _checks.choice("saturation", saturation,
                                ("plain", "smooth")) == "smooth"
    M = _bounds(bounds, k + 1)
    outputs, states = _names(k + 1, measured, estimate, state)
    key_L, key_eta = f"{name}_lipschitz", f"{name}_resolution"

    def law(t, x, u, p, m):
        z = [x[i] for i in range(k + 1)]
        zhat = z if M is None else [saturate(z[i], M[i], m, smooth_sat)
                                    for i in range(k + 1)]
        if u is None:                           # no feedthrough: output only
            return zhat + z, None
        L = p[key_L]
        if resolution is None:
            def power(s, alpha, i):
                return signed_power(s, alpha, m)
        else:
            eta = p[key_eta]

            def power(s, alpha, i):
                # delta_i = L^{i/(k+1)} eta^{(k+1-i)/(k+1)}: the error of
                # level i under noise eta, so smoothing costs no more
                return smooth_signed_power(s, alpha, L ** (i / (k + 1))
                                           * eta ** ((k + 1 - i) / (k + 1)),
                                           m)
        return zhat + z, levant_rates(z, u[0], L, lam, power)

    def taylor(x, u, dx, dt, p, m):
        return levant_taylor_step([x[i] for i in range(k + 1)], dx, dt)

    def start_law(t, x, u, p, m):
        return [u[0]] + [x[i] for i in range(1, k + 1)]  # z_0(t0) = f(t0)

    params = {key_L: lipschitz}
    if resolution is not None:
        params[key_eta] = resolution
    key = ("levant-differentiator", k, lam, resolution is None, M, smooth_sat,
           measured, estimate, state, bool(start))
    return LawSystem(law, inputs=[measured], outputs=outputs, states=states,
                     params=params, name=name, feedthrough=False, key=key,
                     positive=list(params), sampled=taylor,
                     start=start_law if start else None)


def _check_resolution(eta, lipschitz, k):
    """`eta` > 0 such that every smoothing width ``delta_i = L^{i/(k+1)}
    eta^{(k+1-i)/(k+1)}`` has a normal, finite square: `smooth_signed_power`
    raises ``s^2 + delta^2`` to a negative power, infinite at 0 if
    ``delta^2`` is."""
    eta = _checks.positive("resolution", eta)
    for i in range(k + 1):
        # 2 log(delta_i), in logarithms: the powers are what overflows
        twice = 2 * (i * math.log(lipschitz) + (k + 1 - i) * math.log(eta)
                     ) / (k + 1)
        if not (math.log(sys.float_info.min) <= twice
                <= math.log(sys.float_info.max)):
            raise ValueError(
                f"resolution must make each smoothing width delta_i = "
                f"L^(i/(k+1)) eta^((k+1-i)/(k+1)) a double whose square is "
                f"normal (1e-154 <~ delta_i <~ 1e154); with lipschitz = "
                f"{lipschitz:g} and order {k}, delta_{i} is "
                f"{math.exp(twice / 2):.3g}, got resolution {eta:g}")
    return eta


#: The observers a scenario or an experiment file names (``observer.type``).
OBSERVERS = {"high_gain": high_gain_observer,
             "levant": levant_differentiator}


def observer_from(spec):
    """The observer block a plain-data spec describes.

    Parameters
    ----------
    spec : dict
        ``{"type": "high_gain" or "levant", <its factory's arguments>}``,
        e.g. ``{"type": "high_gain", "n": 2, "epsilon": 0.02, "bounds":
        [2.0, 2.0]}`` (a scenario's ``observer``; ``observer.epsilon`` and
        the other arguments are experiment-file keys).

    Returns
    -------
    LawSystem

    Raises
    ------
    ValueError
        If the type is unknown.
    TypeError
        If an argument is not one of its factory's.
    """
    if not isinstance(spec, dict) or "type" not in spec:
        raise TypeError(f"observer must be a dict with a 'type' "
                        f"({', '.join(OBSERVERS)}), got {spec!r}")
    kind = spec["type"]
    if kind not in OBSERVERS:
        raise ValueError(f"observer type must be one of {tuple(OBSERVERS)}, "
                         f"got {kind!r}")
    args = {k: v for k, v in spec.items() if k != "type"}
    return OBSERVERS[kind](**args)

"""Argument checks shared by every public factory.

Each check raises ``ValueError`` (bad value) or ``TypeError`` (wrong kind)
with a lowercase message that names the argument and what was expected.
"""

import difflib
import numbers

import numpy as np

from ._text import one_line

__all__ = ["positive", "finite", "vector", "count", "choice", "check_kwargs",
           "one_line", "did_you_mean"]


def _is_real(value):
    return isinstance(value, numbers.Real) and not isinstance(value, bool)


def finite(name, value):
    """Return `value` as a float after checking it is a finite real number."""
    if not _is_real(value):
        raise TypeError(f"{name} must be a real number, got {value!r}")
    value = float(value)
    if not np.isfinite(value):
        raise ValueError(f"{name} must be finite, got {value}")
    return value


def positive(name, value, allow_zero=False):
    """Return `value` as a float after checking it is finite and > 0 (>= 0)."""
    value = finite(name, value)
    if value < 0 or (value == 0 and not allow_zero):
        bound = ">= 0" if allow_zero else "> 0"
        raise ValueError(f"{name} must be {bound}, got {value}")
    return value


def vector(name, value, length=None, positive=False, allow_zero=False,
           broadcast=True):
    """Return `value` as a finite 1-D float array.

    Parameters
    ----------
    name : str
        Argument name used in error messages.
    value : float or array_like
        A scalar (broadcast to `length` when `broadcast` is true) or a 1-D
        sequence.
    length : int, optional
        Required length.
    positive, allow_zero : bool
        Require every element > 0 (or >= 0 with `allow_zero`).
    broadcast : bool
        Accept a scalar and repeat it `length` times.
    """
    # numpy would read "0.3" and True as numbers: refuse them
    not_numbers = (str, bytes, bool, np.bool_)
    if isinstance(value, not_numbers) or (
            isinstance(value, (list, tuple))
            and any(isinstance(v, not_numbers) for v in value)) or (
            isinstance(value, np.ndarray) and value.dtype.kind in "bUS"):
        raise TypeError(
            f"{name} must be a number or a 1-D sequence of numbers, "
            f"got {value!r}")
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise TypeError(
            f"{name} must be a number or a 1-D sequence of numbers, "
            f"got {value!r}") from None
    if arr.ndim == 0:
        if not broadcast:
            raise ValueError(f"{name} must be a 1-D sequence, got a scalar")
        arr = np.full(1 if length is None else length, float(arr))
    if arr.ndim != 1:
        raise ValueError(
            f"{name} must be a scalar or a 1-D sequence, got shape {arr.shape}")
    if length is not None and arr.size != length:
        raise ValueError(
            f"{name} must have length {length}, got length {arr.size}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite, got {arr.tolist()}")
    if positive:
        bad = arr < 0 if allow_zero else arr <= 0
        if np.any(bad):
            bound = ">= 0" if allow_zero else "> 0"
            raise ValueError(
                f"every element of {name} must be {bound}, got {arr.tolist()}")
    return arr


def count(name, value, minimum=1):
    """Return `value` as an int after checking it is an integer >= `minimum`."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise TypeError(f"{name} must be an integer, got {value!r}")
    if value < minimum:
        raise ValueError(f"{name} must be >= {minimum}, got {value}")
    return int(value)


def choice(name, value, choices):
    """Return `value` after checking it is one of `choices`."""
    if value not in choices:
        raise ValueError(f"{name} must be one of {tuple(choices)}, "
                         f"got {value!r}")
    return value


def check_kwargs(func_name, kwargs, allowed):
    """Raise ``TypeError`` naming unknown keywords and the allowed ones."""
    unknown = sorted(set(kwargs) - set(allowed))
    if unknown:
        raise TypeError(
            f"{func_name}() got unknown keyword argument(s) "
            f"{', '.join(map(repr, unknown))}; expected one of "
            f"{', '.join(sorted(allowed))}")


def did_you_mean(word, known):
    """``"did you mean 'horizon'? "`` for the closest of `known` to `word`
    (difflib), or ``""`` when none is close: the start of a message that
    then lists `known`."""
    close = difflib.get_close_matches(word, list(known), n=1)
    return f"did you mean {close[0]!r}? " if close else ""

"""Perturbation keys: ``perturbations.<name>.<field>`` of experiment files.

A table ``[perturbations.noise]`` with ``kind = "measurement_noise"`` and
its options (``std``, ``bandwidth``, ``seed``; ``limit`` of an
``input_saturation``) wraps the scenario's plant as the robustness and
noise studies do (`avscctl.plants.Perturbation`), in ``avscctl run``, a
sweep's every run (its grid may vary ``perturbations.noise.std``) and
``--set``. A name given again changes that perturbation's fields; a new
name adds one, and needs its ``kind``. (A tuning file's
``[tune.perturbations.<name>]`` applies to its ``metric@<name>`` only, on
top of these; the two may not share a name.)
"""

from __future__ import annotations

import inspect
import pathlib
from typing import Any

from ..plants.perturbations import PERTURBATIONS, Perturbation
from ..scenarios import Scenario
from .errors import ConfigError, checked_call

__all__ = ["HEAD", "FIELDS", "perturbation_keys", "split_field",
           "current_value", "with_perturbations"]

#: The first part of a perturbation key.
HEAD = "perturbations"

#: Fields a perturbation key may name: its kind and every kind's options.
FIELDS = ("kind",) + tuple(sorted({o for kind in PERTURBATIONS
                                   for o in Perturbation.options_of(kind)}))


def perturbation_keys(sc: Scenario) -> list[str]:
    """The keys of a scenario's named perturbations.

    Parameters
    ----------
    sc : Scenario

    Returns
    -------
    list of str
    """
    return [f"{HEAD}.{p.name}.{field}" for p in sc.perturbations if p.name
            for field in ("kind", *Perturbation.options_of(p.kind))]


def split_field(tail: str) -> tuple[str, str] | None:
    """``(name, field)`` of the part of a key after ``perturbations.``, or
    None if it is not ``<name>.<field>`` with a known field.

    Parameters
    ----------
    tail : str

    Returns
    -------
    tuple of str or None
    """
    name, dot, field = tail.partition(".")
    if not name or not dot or field not in FIELDS:
        return None
    return name, field


def current_value(sc: Scenario, name: str, field: str,
                  key: str, source: str | pathlib.Path | None = None) -> Any:
    """The value a perturbation key names now.

    Parameters
    ----------
    sc : Scenario
    name, field : str
        From `split_field`.
    key : str
        The key, for messages.
    source : str or pathlib.Path, optional
        The file, for messages.

    Returns
    -------
    object

    Raises
    ------
    ConfigError
        If the scenario has no perturbation of that name or it has no
        such field.
    """
    found = _named(sc, name)
    if found is None:
        raise ConfigError.for_key(key, f"no perturbation named {name!r} "
                                  f"(give its kind first)", source)
    if field == "kind":
        return found.kind
    if field in found.options:
        return found.options[field]
    params = inspect.signature(PERTURBATIONS[found.kind]).parameters
    if field not in params:
        raise ConfigError.for_key(key, f"{found.kind} has no option "
                                  f"{field!r}", source)
    return params[field].default


def with_perturbations(sc: Scenario,
                       entries: dict[str, dict[str, tuple[str, Any]]],
                       source: str | pathlib.Path | None = None
                       ) -> Scenario:
    """`sc` with the perturbations the keys give added or changed.

    Parameters
    ----------
    sc : Scenario
    entries : dict
        ``{name: {field: (key as given, value)}}``.
    source : str or pathlib.Path, optional
        The file, for messages.

    Returns
    -------
    Scenario

    Raises
    ------
    ConfigError
        Naming the keys: a new name without its kind, an option its kind
        does not take, a bad value.
    """
    perturbations = list(sc.perturbations)
    for name, fields in entries.items():
        labels = [label for label, _ in fields.values()]
        given = {field: value for field, (_, value) in fields.items()}
        at = next((i for i, p in enumerate(perturbations) if p.name == name),
                  None)
        old = None if at is None else perturbations[at]
        kind = given.pop("kind", None if old is None else old.kind)
        if kind is None:
            raise ConfigError.for_key(
                labels[0], f"perturbation {name!r} needs its kind: "
                f"{HEAD}.{name}.kind = one of {sorted(PERTURBATIONS)}",
                source)
        options = {**(old.options if old is not None and old.kind == kind
                      else {}), **given}
        new = checked_call(labels, source, Perturbation, kind, options,
                           name)
        if at is None:
            perturbations.append(new)
        else:
            perturbations[at] = new
    return sc.replace(perturbations=tuple(perturbations))


def _named(sc, name):
    return next((p for p in sc.perturbations if p.name == name), None)

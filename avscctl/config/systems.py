"""The scenario an experiment file names or defines: a user's system.

A file names a built-in scenario (``scenario = "cstr-dsc"``) or defines a
system by its factories (``[plant] factory = "pendulum.py:pendulum"``, see
`avscctl.config`). `scenario_source` reads which, as plain data that
pickles to sweep and tuning workers; `scenario_from` builds the scenario.
"""

from __future__ import annotations

import inspect
import pathlib
from typing import Any

from .._checks import did_you_mean
from ..controllers.protocol import LoopDesign
from ..factory_refs import absolute, check_allowed, is_reference, resolve
from ..scenarios import PLANTS, REFERENCES, Scenario, scenario, scenario_names
from .errors import ConfigError, checked_call
from .keys import EXPERIMENT_KEYS, check_x0, flatten, split_element

__all__ = ["DEFINITION_KEYS", "scenario_source", "scenario_from",
           "base_scenario"]

#: Keys of an experiment file that define a user's system.
DEFINITION_KEYS = ("name", "description", "plant.factory",
                   "reference.factory", "design.factory", "x0", "horizon",
                   "transient")


def scenario_source(table: dict[str, Any],
                    source: str | pathlib.Path | None = None, *,
                    tables: tuple[str, ...] = ()
                    ) -> tuple[str | dict[str, Any], dict[str, Any]]:
    """What scenario a file names, as plain (picklable) data.

    Parameters
    ----------
    table : dict
        The parsed file.
    source : str or pathlib.Path, optional
        The file: messages, and the directory that ``file.py`` factory
        paths are relative to.
    tables : tuple of str
        Top-level tables the caller reads itself (``("sweep",)``).

    Returns
    -------
    (str or dict, dict)
        A built-in scenario's name, or the definition of a user's system
        (`DEFINITION_KEYS`, factory paths made absolute); and the remaining
        settings of the file.

    Raises
    ------
    ConfigError
        If the file neither names a scenario nor defines one, or, when it
        does not name one, has a top-level key that is none of
        ``scenario``, `DEFINITION_KEYS`, `EXPERIMENT_KEYS`, ``plant``,
        ``reference``, ``design`` and `tables` (with the closest one).
    """
    rest = dict(table)
    _kind_reference(rest, source)
    name = rest.pop("scenario", None)
    if name is not None:
        if not isinstance(name, str):
            raise ConfigError.for_key(
                "scenario", f"must be a string, got {name!r}", source)
        return name, rest        # its keys are checked against the scenario
    # without a scenario to check them against (horizn for horizon would
    # be "horizon: missing"), the keys a file may have
    known = ("scenario", "name", "description", *EXPERIMENT_KEYS, "plant",
             "reference", "design", *tables)
    for key in rest:
        if split_element(key)[0].partition(".")[0] not in known:
            raise ConfigError.for_key(
                key, f"unknown key; {did_you_mean(key, known)}"
                f"known keys: {', '.join(known)}", source)
    flat = flatten(rest, source=source)
    if "plant.factory" not in flat:
        raise ConfigError.for_key(
            "scenario", "missing: name one of "
            f"{', '.join(scenario_names())}, or define a system "
            f"with [plant] factory = \"module:function\", "
            f"[reference] and [design]", source)
    base = pathlib.Path(source).parent if source else None
    definition = {}
    for key in DEFINITION_KEYS:
        if key in flat:
            value = flat[key]
            _pop_key(rest, key)
            if key.endswith(".factory") and isinstance(value, str):
                checked_call(key, source, check_allowed, value)
                value = absolute(value, base)
            definition[key] = value
    for key in ("reference.factory", "design.factory", "x0", "horizon"):
        if key not in definition:
            raise ConfigError.for_key(
                key, "missing: a system defined by its factories "
                "needs plant.factory, reference.factory, "
                "design.factory, x0 and horizon", source)
    definition.setdefault("name", pathlib.Path(source).stem if source
                          else "user")
    return definition, rest


def _kind_reference(rest, source):
    # design.kind = "module:Class" or "file.py:Class" is code: checked as a
    # factory is, before anything runs, and its file made absolute
    try:
        value = flatten(rest, source=source).get("design.kind")
    except ConfigError:
        return                      # said where the keys are read
    if isinstance(value, str) and is_reference(value):
        checked_call("design.kind", source, check_allowed, value)
        base = pathlib.Path(source).parent if source else None
        _pop_key(rest, "design.kind")
        rest["design.kind"] = absolute(value, base)


def _pop_key(table, key):
    # remove a dotted key from nested tables, as given (dotted or nested)
    table.pop(key, None)
    head, _, tail = key.partition(".")
    inner = table.get(head)
    if tail and isinstance(inner, dict):
        inner = dict(inner)
        _pop_key(inner, tail)
        if inner:
            table[head] = inner
        else:
            del table[head]


def scenario_from(ref: str | dict[str, Any],
                  source: str | pathlib.Path | None = None) -> Scenario:
    """The scenario `scenario_source` named or defined.

    Parameters
    ----------
    ref : str or dict
        A built-in scenario's name or a definition.
    source : str, optional
        File name for messages.

    Returns
    -------
    Scenario

    Raises
    ------
    ConfigError
        Naming the key: an unknown scenario, a factory that cannot be
        resolved or built, a design factory that returns no design.
    """
    if isinstance(ref, str):
        try:
            return scenario(ref)
        except ValueError as err:
            raise ConfigError.for_key("scenario", str(err), source) from None
    if not isinstance(ref, dict):
        raise ConfigError.for_key(
            "scenario", f"must be a scenario name or a definition "
            f"dict, got {ref!r}", source)
    unknown = sorted(set(ref) - set(DEFINITION_KEYS))
    if unknown:
        raise ConfigError.for_key(
            unknown[0], "not a key of a scenario definition "
            f"({', '.join(DEFINITION_KEYS)})", source)
    for key in ("plant.factory", "reference.factory"):
        checked_call(key, source, resolve, ref[key],
                     PLANTS if key.startswith("plant") else REFERENCES,
                     key.partition(".")[0])
    make = _design_factory(ref["design.factory"], source)
    try:
        design = make()
    except Exception as err:
        raise ConfigError.for_key(
            "design.factory", f"{ref['design.factory']}() failed: "
            f"{type(err).__name__}: {err}", source) from None
    if not isinstance(design, LoopDesign):
        raise ConfigError.for_key(
            "design.factory", f"{ref['design.factory']}() must "
            f"return a design (AVSCDesign, ShaftDesign or a "
            f"baseline), got {design!r}", source)
    horizon = ref["horizon"]
    sc = checked_call(list(ref), source, Scenario, name=ref["name"],
                      description=ref.get("description", "a user's system"),
                      plant=ref["plant.factory"], design=design,
                      reference=ref["reference.factory"], x0=ref["x0"],
                      horizon=horizon, transient=ref.get(
                          "transient", horizon / 2 if isinstance(
                              horizon, (int, float)) else horizon))
    if not _required_args(sc.plant_factory):
        # else its arguments are [plant] overrides, and apply_overrides
        # checks x0 with them
        check_x0(sc, ["plant.factory"], source)
    return sc


def base_scenario(table: dict[str, Any],
                  source: str | pathlib.Path | None = None
                  ) -> tuple[Scenario, dict[str, Any]]:
    """The scenario a file names (``scenario = "<name>"``) or defines.

    Parameters
    ----------
    table : dict
        The parsed file.
    source : str or pathlib.Path, optional
        The file, for messages and for the paths of ``file.py`` factories.

    Returns
    -------
    (Scenario, dict)
        The scenario and the remaining settings (overrides).
    """
    ref, rest = scenario_source(table, source)
    return scenario_from(ref, source), rest


def _required_args(factory):
    return [name for name, p in inspect.signature(factory).parameters.items()
            if p.default is p.empty and p.kind not in (p.VAR_POSITIONAL,
                                                       p.VAR_KEYWORD)]


def _design_factory(name, source):
    """The function a user's system names to build its design; a built-in
    design kind named there is refused saying why (the kinds are read
    here, not by `avscctl.factory_refs`, which knows no controllers)."""
    from ..controllers.kinds import KINDS
    try:
        return checked_call("design.factory", source, resolve, name, {},
                            "design")
    except ConfigError as err:
        if isinstance(name, str) and not is_reference(name) and \
                name in KINDS:
            raise ConfigError(
                f"{err} ({name!r} is a design kind: a user's system has no "
                f"built-in networks for it; name a function that builds "
                f"the design, as examples/user_system/pendulum.py:design, "
                f"and set its kind there)") from None
        raise

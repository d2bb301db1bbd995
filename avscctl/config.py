"""Experiment overrides: dotted keys that change a scenario, and TOML files.

A key names one setting of a `Scenario`:

``horizon``, ``transient``, ``n_points``, ``x0``, ``rtol``
    The experiment. A new horizon without a new transient caps the
    transient at half the horizon (`Scenario.with_horizon`).
``plant.<arg>``, ``reference.<arg>``
    A keyword argument of the scenario's plant or reference factory, e.g.
    ``plant.inertias``, ``plant.Da``, ``reference.amplitude``.
``design.<field>``
    A field of the design (``tau``, ``integral_gain``, ``epsilon``,
    ``beta_form``, ``smooth``, ``form``, ``kp``, ``ki``, ``torque``), or a
    per-step gain (``k``, ``gamma``, ``sigma``, ``delta``, ``psi0``; ``c``,
    ``gain`` for the shafting design): a scalar sets every step, a list one
    value per step.
``design.networks.<i>.<what>``
    The grid of step ``i``'s network (0-based): ``lower``, ``upper``,
    ``nodes`` or ``width``; the others keep their current values.
``<key>[<i>]``
    Element ``i`` (0-based) of a vector setting, e.g. ``design.k[0]``,
    ``plant.inertias[1]``, ``x0[0]``: the other elements keep the
    scenario's values (or those given for ``<key>`` itself, which is set
    first). The same keys in ``avscctl run --set``, experiment files,
    sweeps (whose tables name a vector's columns so) and tuning studies
    (`split_element` reads them).

An experiment file is TOML: ``scenario = "<name>"`` plus the settings, as
dotted keys or as tables (``[design]`` then ``k = 3`` is ``design.k``).
Instead of a built-in scenario it may define a user's system, with
factories named as ``"package.module:function"`` or ``"file.py:function"``
(a path relative to the file; `avscctl.factory_refs`)::

    name = "pendulum-dsc"            # optional: default the file's stem
    x0 = [0.2, 0.0]
    horizon = 20.0
    transient = 10.0                 # optional: default half the horizon
    [plant]
    factory = "pendulum.py:pendulum" # called with the other [plant] keys
    b = 0.5
    [reference]
    factory = "sinusoid"             # a built-in, or a user's factory
    amplitude = 0.5
    [design]
    factory = "pendulum.py:design"   # called without arguments; the other
    k = 3.0                          # [design] keys override its fields

The definition is plain data (`scenario_from` builds it), so sweeps and
tuning studies send it to their workers. Every mistake -- unknown key,
wrong type, bad value, malformed file, a factory that cannot be imported --
is a `ConfigError` whose message names the key and the file.
"""

from __future__ import annotations

import dataclasses
import inspect
import json
import math
import pathlib
import re
import tomllib
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

from ._checks import did_you_mean
from .controllers.protocol import LoopDesign
from .factory_refs import absolute, check_allowed, resolve
from .rbf import RBFNetwork
from .scenarios import PLANTS, REFERENCES, Scenario, scenario, scenario_names

__all__ = ["ConfigError", "apply_overrides", "get_value", "parse_assignment",
           "toml_value",
           "flatten", "load_toml", "load_experiment", "experiment_keys",
           "scenario_source", "scenario_from", "file_name", "split_element",
           "fold_elements"]

#: Settings of the experiment itself.
EXPERIMENT_KEYS = ("horizon", "transient", "n_points", "x0", "rtol")
# Design fields that fix the structure of the loop: changing them means a
# different scenario, not an override.
_STRUCTURE = ("kind", "steps", "n_masses")
_STEP_SKIP = ("network", "nn_inputs")
_GRID = ("lower", "upper", "nodes", "width")
_ELEMENT = re.compile(r"^(?P<key>.+)\[(?P<index>\d+)\]$")


class ConfigError(ValueError):
    """A bad override, experiment file or sweep file.

    The message names the file (when there is one) and the key.
    """


def _fail(key, message, source=None):
    where = f"{source}: " if source else ""
    return ConfigError(f"{where}{key}: {message}" if key else
                       f"{where}{message}")


def parse_assignment(text: str) -> tuple[str, Any]:
    """Split ``"key=value"`` and read the value as a TOML value.

    Parameters
    ----------
    text : str
        E.g. ``"design.k=3"``, ``"x0=[0.3, 1.5]"``, ``"design.smooth=tanh"``
        (a value that is not valid TOML is taken as a string).

    Returns
    -------
    (str, object)

    Raises
    ------
    ConfigError
        If there is no ``=`` or the key is empty.

    Examples
    --------
    >>> parse_assignment("design.tau=[0.01, 0.001]")
    ('design.tau', [0.01, 0.001])
    >>> parse_assignment("design.smooth=tanh")
    ('design.smooth', 'tanh')
    """
    if not isinstance(text, str) or "=" not in text:
        raise ConfigError(f"expected key=value, got {text!r}")
    key, _, raw = text.partition("=")
    key, raw = key.strip(), raw.strip()
    if not key:
        raise ConfigError(f"expected key=value, got {text!r}: empty key")
    try:
        value = tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw
    return key, value


def flatten(table: dict[str, Any], prefix: str = "", *,
            leaf: Callable[[Any], bool] | None = None,
            source: str | pathlib.Path | None = None) -> dict[str, Any]:
    """Flatten nested tables into dotted keys.

    Parameters
    ----------
    table : dict
    prefix : str
        Prepended to every key.
    leaf : callable, optional
        ``leaf(value)`` true keeps a dict value whole (e.g. a distribution).
    source : str, optional
        File name for messages.

    Returns
    -------
    dict
        ``{"design.k": 3, ..}``; lists are values, not tables.

    Raises
    ------
    ConfigError
        If two spellings give the same key.

    Examples
    --------
    >>> flatten({"design": {"k": 3, "networks": {"0": {"width": 0.7}}}})
    {'design.k': 3, 'design.networks.0.width': 0.7}
    """
    out = {}
    for key, value in table.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict) and not (leaf and leaf(value)):
            items = flatten(value, f"{name}.", leaf=leaf,
                            source=source).items()
        else:
            items = [(name, value)]
        for full, v in items:
            if full in out:
                # e.g. "design.k" = 4 and [design] k = 3: which one is meant?
                raise _fail(full, "given twice (as a dotted key and in a "
                            "table)", source)
            out[full] = v
    return out


def file_name(key, name, source=None):
    """`name` after checking it can name a file (a study's outputs).

    Parameters
    ----------
    key : str
        The setting, for messages (``"sweep.name"``).
    name : object
    source : str, optional
        File name for messages.

    Returns
    -------
    str
    """
    if not isinstance(name, str) or name in ("", ".", "..") or any(
            c in name for c in "/\\"):
        raise _fail(key, f"must be a file name, got {name!r}", source)
    return name


def load_toml(path: str | pathlib.Path) -> dict[str, Any]:
    """Read a TOML file.

    Parameters
    ----------
    path : str or pathlib.Path

    Returns
    -------
    dict

    Raises
    ------
    ConfigError
        If the file cannot be read or is not valid TOML (with the line).
    """
    path = pathlib.Path(path)
    try:
        text = path.read_bytes().decode("utf-8")
    except (OSError, UnicodeDecodeError) as err:
        raise ConfigError(f"{path}: cannot read: "
                          f"{getattr(err, 'strerror', None) or err}") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise ConfigError(f"{path}: not valid TOML: {err}") from None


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
    name = rest.pop("scenario", None)
    if name is not None:
        if not isinstance(name, str):
            raise _fail("scenario", f"must be a string, got {name!r}",
                        source)
        return name, rest        # its keys are checked against the scenario
    # without a scenario to check them against (horizn for horizon would
    # be "horizon: missing"), the keys a file may have
    known = ("scenario", "name", "description", *EXPERIMENT_KEYS, "plant",
             "reference", "design", *tables)
    for key in rest:
        if split_element(key)[0].partition(".")[0] not in known:
            raise _fail(key, f"unknown key; {did_you_mean(key, known)}"
                        f"known keys: {', '.join(known)}", source)
    flat = flatten(rest, source=source)
    if "plant.factory" not in flat:
        raise _fail("scenario", "missing: name one of "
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
                _checked({key: (key, value)}, source, check_allowed, value)
                value = absolute(value, base)
            definition[key] = value
    for key in ("reference.factory", "design.factory", "x0", "horizon"):
        if key not in definition:
            raise _fail(key, "missing: a system defined by its factories "
                        "needs plant.factory, reference.factory, "
                        "design.factory, x0 and horizon", source)
    definition.setdefault("name", pathlib.Path(source).stem if source
                          else "user")
    return definition, rest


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
            raise _fail("scenario", str(err), source) from None
    if not isinstance(ref, dict):
        raise _fail("scenario", f"must be a scenario name or a definition "
                    f"dict, got {ref!r}", source)
    unknown = sorted(set(ref) - set(DEFINITION_KEYS))
    if unknown:
        raise _fail(unknown[0], "not a key of a scenario definition "
                    f"({', '.join(DEFINITION_KEYS)})", source)
    for key in ("plant.factory", "reference.factory"):
        _checked({key: (key, ref[key])}, source, resolve, ref[key],
                 PLANTS if key.startswith("plant") else REFERENCES,
                 key.partition(".")[0])
    make = _checked({"design.factory": ("design.factory",
                                        ref["design.factory"])}, source,
                    resolve, ref["design.factory"], {}, "design")
    try:
        design = make()
    except Exception as err:
        raise _fail("design.factory", f"{ref['design.factory']}() failed: "
                    f"{type(err).__name__}: {err}", source) from None
    if not isinstance(design, LoopDesign):
        raise _fail("design.factory", f"{ref['design.factory']}() must "
                    f"return a design (AVSCDesign, ShaftDesign or a "
                    f"baseline), got {design!r}", source)
    horizon = ref["horizon"]
    entries = {k: (k, v) for k, v in ref.items()}
    sc = _checked(entries, source, Scenario, name=ref["name"],
                  description=ref.get("description", "a user's system"),
                  plant=ref["plant.factory"], design=design,
                  reference=ref["reference.factory"], x0=ref["x0"],
                  horizon=horizon, transient=ref.get(
                      "transient", horizon / 2 if isinstance(
                          horizon, (int, float)) else horizon))
    if not _required_args(sc.plant_factory):
        # else its arguments are [plant] overrides, and apply_overrides
        # checks x0 with them
        _check_x0(sc, {"plant.factory": entries["plant.factory"]}, source)
    return sc


def load_experiment(path: str | pathlib.Path) -> Scenario:
    """A scenario with the overrides of a TOML experiment file.

    Parameters
    ----------
    path : str or pathlib.Path
        ``scenario = "<name>"`` plus settings (see the module docstring).

    Returns
    -------
    Scenario

    Raises
    ------
    ConfigError
        Naming the file and the key, for any mistake in the file.
    """
    table = load_toml(path)
    sc, rest = base_scenario(table, path)
    return apply_overrides(sc, flatten(rest, source=path), source=path)


def experiment_keys(sc: Scenario) -> list[str]:
    """Every key `apply_overrides` accepts for a scenario.

    Parameters
    ----------
    sc : Scenario

    Returns
    -------
    list of str
        ``design.networks.<i>.<what>`` appear once per step with a network.
    """
    keys = list(EXPERIMENT_KEYS)
    keys += [f"plant.{a}" for a in _factory_args(sc.plant_factory)]
    keys += [f"reference.{a}" for a in _factory_args(sc.reference_factory)]
    keys += [f"design.{f}" for f in _design_fields(sc.design)]
    keys += [f"design.{f}" for f in _step_fields(sc.design)]
    keys += [f"design.networks.{i}.{w}" for i in _network_steps(sc.design)
             for w in _GRID]
    return keys


def get_value(sc: Scenario, key: str, *,
              source: str | pathlib.Path | None = None) -> Any:
    """The current value of one setting of a scenario.

    Parameters
    ----------
    sc : Scenario
    key : str
        See the module docstring.
    source : str, optional
        File the key comes from, for messages.

    Returns
    -------
    object
        A float, string or list; per-step gains as a list, one per step;
        for ``key[i]``, element ``i``.

    Raises
    ------
    ConfigError
        If the scenario has no such setting (or ``key[i]`` no element
        ``i``).

    Examples
    --------
    >>> get_value(scenario("shaft-dsc"), "plant.inertias")
    [0.5, 1.0]
    >>> get_value(scenario("shaft-dsc"), "plant.inertias[1]")
    1.0
    """
    value = _current(sc, key, source)
    index = split_element(key)[1]
    return value if index is None else _element(key, value, source)[index]


def _current(sc, key, source=None):
    """The value of `key`'s setting, the whole vector for ``key[i]``."""
    part, name, rest = _split(sc, key, source)
    if part == "experiment":
        value = getattr(sc, name)
    elif part in ("plant", "reference"):
        params = sc.plant_params if part == "plant" else sc.reference_params
        if name in params:
            value = params[name]
        else:
            factory = _factory(sc, part)
            # the built block knows its resolved defaults (inertias, ..)
            block = factory(**params) if part == "plant" else None
            value = getattr(block, name, None)
            if value is None:
                value = inspect.signature(factory).parameters[name].default
    elif part == "design":
        value = getattr(sc.design, name)
    elif part == "step":
        value = [getattr(s, name) for s in sc.design.steps]
    else:                                       # network grid
        value = _grid_spec(sc.design.steps[name].network)[rest]
    return _plain(value)


def apply_overrides(sc: Scenario, overrides: dict[str, Any], *,
                    source: str | pathlib.Path | None = None) -> Scenario:
    """A copy of a scenario with some settings changed.

    Parameters
    ----------
    sc : Scenario
    overrides : dict
        ``{key: value}``; keys as in the module docstring.
    source : str, optional
        Where the overrides come from (file name), for messages.

    Returns
    -------
    Scenario

    Raises
    ------
    ConfigError
        Naming the key (and `source`) for an unknown key or a bad value.

    Examples
    --------
    >>> sc = apply_overrides(scenario("cstr-dsc"),
    ...                      {"design.k": 3, "horizon": 10})
    >>> sc.horizon, [s.k for s in sc.design.steps]
    (10.0, [3.0, 3.0])
    """
    if not isinstance(sc, Scenario):
        raise TypeError(f"sc must be a Scenario, got {sc!r}")
    if not isinstance(overrides, dict):
        raise TypeError(f"overrides must be a dict of key: value, got "
                        f"{overrides!r}")
    for key, value in overrides.items():
        _split(sc, key, source)                    # a known key, as given
        if isinstance(value, dict):
            raise _fail(key, f"must be a value, got a table {value!r}",
                        source)
    experiment, plant, ref, design, steps, grids = {}, {}, {}, {}, {}, {}
    folded = _fold(overrides, lambda key: _current(sc, key, source), source)
    for key, (label, value) in folded.items():
        part, name, rest = _split(sc, key, source)
        target = {"experiment": experiment, "plant": plant, "reference": ref,
                  "design": design, "step": steps}.get(part)
        if part == "step":
            label = key              # _new_design names the element, key[i]
        if target is not None:
            target[name] = (label, value)
        else:
            grids.setdefault(name, {})[rest] = (label, value)
    new = sc
    if grids or steps or design:
        new = new.replace(design=_new_design(sc.design, design, steps, grids,
                                             source))
    if plant:
        new = new.replace(plant_params={**sc.plant_params,
                                        **_values(plant)})
        _check_build(new, plant, "plant", source)
    if ref:
        new = new.replace(reference_params={**sc.reference_params,
                                            **_values(ref)})
        _check_build(new, ref, "reference", source)
    if experiment:
        changes = _values(experiment)
        if "horizon" in changes and "transient" not in changes:
            new = _checked({"horizon": experiment["horizon"]}, source,
                           new.with_horizon, changes.pop("horizon"))
        new = _checked(experiment, source, new.replace, **changes)
    if plant or "x0" in experiment:
        _check_x0(new, plant, source)
    if plant or ref or design or steps or grids or "x0" in experiment:
        # the loop and the state must fit together (signals, filters)
        _checked({**plant, **ref, **design, **steps, **experiment}, source,
                 getattr, new, "initial_state")
    return new


def _check_x0(sc, entries, source):
    """x0 against the plant's states (`entries`: the keys that built the
    plant), named as x0: the loop's own check would blame every key that
    rebuilt the loop."""
    plant = _checked(entries, source, sc.plant_factory, **sc.plant_params)
    n, given = plant.nstates, [float(v) for v in sc.x0]
    if len(given) != n:
        raise _fail("x0", f"has the wrong length: the plant has {n} states "
                    f"({', '.join(plant.state_labels)}), so x0 needs length "
                    f"{n}, one value per state, got length {len(given)}: "
                    f"{given}", source)


# --- keys -----------------------------------------------------------------

def _split(sc, key, source=None):
    """(part, name, rest) of a key, checked against the scenario."""
    if not isinstance(key, str) or not key:
        raise _fail(None, f"keys must be non-empty strings, got {key!r}",
                    source)
    # key[i] is an element of the setting key; messages name it as given
    head, _, tail = split_element(key)[0].partition(".")
    if not tail:
        if head in EXPERIMENT_KEYS:
            return "experiment", head, None
        raise _unknown(sc, key, source)
    if head in ("plant", "reference"):
        factory = _factory(sc, head)
        if tail in _factory_args(factory):
            return head, tail, None
        raise _unknown(sc, key, source)
    if head != "design":
        raise _unknown(sc, key, source)
    if tail in _STRUCTURE:
        raise _fail(key, "fixes the structure of the loop and cannot be "
                    "overridden; choose another scenario", source)
    if tail in _design_fields(sc.design):
        return "design", tail, None
    if tail in _step_fields(sc.design):
        return "step", tail, None
    parts = tail.split(".")
    if len(parts) == 3 and parts[0] == "networks":
        _, index, what = parts
        with_net = _network_steps(sc.design)
        if not index.isdigit() or int(index) not in with_net:
            raise _fail(key, f"no network {index!r}: steps with a network "
                        f"are {with_net} (0-based)", source)
        if what not in _GRID:
            raise _fail(key, f"a network grid has {', '.join(_GRID)}",
                        source)
        return "grid", int(index), what
    raise _unknown(sc, key, source)


def _unknown(sc, key, source):
    known = experiment_keys(sc)
    return _fail(key, f"unknown key for scenario {sc.name!r}; "
                 f"{did_you_mean(key, known)}known keys: {', '.join(known)} "
                 f"(and key[i] for an element of a vector)", source)


def split_element(key: str) -> tuple[str, int | None]:
    """The setting and element of a key: ``key[i]`` is element ``i``.

    The one reading of the element grammar, for overrides, sweeps and
    tuning studies.

    Parameters
    ----------
    key : str

    Returns
    -------
    (str, int or None)
        The setting's key and the 0-based index, None for a whole setting.

    Examples
    --------
    >>> split_element("design.k[1]")
    ('design.k', 1)
    >>> split_element("design.k")
    ('design.k', None)
    """
    match = _ELEMENT.match(key) if isinstance(key, str) else None
    if match is None:
        return key, None
    return match["key"], int(match["index"])


def fold_elements(overrides: Mapping[str, Any],
                  vectors: Mapping[str, Any]) -> dict[str, Any]:
    """Overrides with every ``key[i]`` set in the whole vector ``key``.

    Parameters
    ----------
    overrides : dict
        ``{key: value}``, keys whole or ``key[i]``.
    vectors : dict
        The current vector of each ``key`` whose elements are set and that
        `overrides` does not give whole (e.g. `get_value` of each).

    Returns
    -------
    dict
        ``{key: value}`` without element keys, in the order given: each
        vector is the ``key`` given (a scalar repeated for every element)
        or its value in `vectors`, with the elements given set.

    Raises
    ------
    ConfigError
        If a ``key[i]`` names no element of its vector.

    Examples
    --------
    >>> fold_elements({"design.k[1]": 3.0, "design.tau": 0.02},
    ...               {"design.k": [1.0, 2.0]})
    {'design.k': [1.0, 3.0], 'design.tau': 0.02}
    """
    folded = _fold(overrides, lambda key: vectors[split_element(key)[0]])
    return {key: value for key, (_, value) in folded.items()}


def _fold(overrides, current, source=None):
    """``{key: (label, value)}`` of `fold_elements`; `current(key)` is the
    vector that ``key[i]`` goes into, `label` the keys given (messages)."""
    out = {key: (key, value) for key, value in overrides.items()
           if split_element(key)[1] is None}
    for key, value in overrides.items():
        whole, index = split_element(key)
        if index is None:
            continue
        label, vector = out.get(whole, (None, None))
        if label is None:
            label, vector = key, current(key)
        else:
            label = f"{label}, {key}"
            if not isinstance(vector, (list, tuple)):
                # a scalar for every element, then this one
                now = current(key)
                vector = ([vector] * len(now) if isinstance(now, list)
                          else vector)
        vector = list(_element(key, vector, source))
        vector[index] = value
        out[whole] = (label, vector)
    # in the order given
    return {key: out[key] for key in dict.fromkeys(
        split_element(k)[0] for k in overrides)}


def _element(key, vector, source=None):
    """`vector` after checking that ``key[i]`` names one of its elements."""
    whole, index = split_element(key)
    if not isinstance(vector, (list, tuple)):
        raise _fail(key, f"{whole} is not a vector (its value is "
                    f"{vector!r}): set it without [{index}]", source)
    if index >= len(vector):
        n = len(vector)
        raise _fail(key, f"{whole} has {n} element{'s' * (n != 1)} (0 to "
                    f"{n - 1})", source)
    return vector


def _factory(sc, part):
    """The plant or reference factory of `sc` (`part`: "plant" or
    "reference")."""
    return sc.plant_factory if part == "plant" else sc.reference_factory


def _factory_args(factory):
    return [name for name, p in inspect.signature(factory).parameters.items()
            if name != "name" and p.kind in (p.POSITIONAL_OR_KEYWORD,
                                             p.KEYWORD_ONLY)]


def _required_args(factory):
    return [name for name, p in inspect.signature(factory).parameters.items()
            if p.default is p.empty and p.kind not in (p.VAR_POSITIONAL,
                                                       p.VAR_KEYWORD)]


def _design_fields(design):
    return [f.name for f in dataclasses.fields(design)
            if f.name not in _STRUCTURE]


def _step_fields(design):
    steps = getattr(design, "steps", ())
    if not steps:
        return []
    return [f.name for f in dataclasses.fields(steps[0])
            if f.name not in _STEP_SKIP]


def _network_steps(design):
    return [i for i, s in enumerate(getattr(design, "steps", ()))
            if getattr(s, "network", None) is not None]


# --- values ---------------------------------------------------------------

def _values(entries):
    return {name: value for name, (_, value) in entries.items()}


def _plain(value):
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, tuple):
        return [_plain(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    return value


def _checked(entries, source, build, *args, **kwargs):
    """``build(*args, **kwargs)``; its TypeError/ValueError becomes a
    ConfigError that names the key(s) responsible."""
    try:
        return build(*args, **kwargs)
    except (TypeError, ValueError) as err:
        keys = ", ".join(key for key, _ in entries.values())
        raise _fail(keys, str(err), source) from None


def _check_build(sc, entries, part, source):
    factory = _factory(sc, part)
    params = sc.plant_params if part == "plant" else sc.reference_params
    _checked(entries, source, factory, **params)


def _new_design(design, fields, steps, grids, source):
    steps_now = list(getattr(design, "steps", ()))
    for index, entries in grids.items():
        net = steps_now[index].network
        spec = _grid_spec(net)
        spec.update(_values(entries))
        new_net = _checked(entries, source, RBFNetwork.grid, **spec)
        if new_net.n_inputs != net.n_inputs:
            keys = ", ".join(k for k, _ in entries.values())
            raise _fail(keys, f"the network of step {index} has "
                        f"{net.n_inputs} inputs; the new grid has "
                        f"{new_net.n_inputs}", source)
        steps_now[index] = dataclasses.replace(steps_now[index],
                                               network=new_net)
    n = len(steps_now)
    for name, (key, value) in steps.items():
        # a list names its bad element key[i] (the element grammar)
        per = _per_step(key, value, n, source)
        steps_now = [_checked(
            {name: (f"{key}[{i}]" if isinstance(value, list) else key,
                    value)}, source, dataclasses.replace, s, **{name: v})
            for i, (s, v) in enumerate(zip(steps_now, per))]
    changes = {name: _broadcast(getattr(design, name), value)
               for name, (_, value) in fields.items()}
    if steps or grids:
        changes["steps"] = tuple(steps_now)
    entries = {**fields, **steps,
               **{k: v for e in grids.values() for k, v in e.items()}}
    return _checked(entries, source, dataclasses.replace, design, **changes)


def _per_step(key, value, n, source):
    if isinstance(value, list):
        if len(value) != n:
            raise _fail(key, f"needs one value per step ({n}), got "
                        f"{len(value)}", source)
        return value
    return [value] * n


def _broadcast(current, value):
    # a scalar for a per-filter tuple such as tau sets every entry
    if isinstance(current, tuple) and current and not isinstance(
            value, (list, tuple)):
        return (value,) * len(current)
    return value


def _grid_spec(net):
    """lower/upper/nodes/width of a network whose centres form a grid."""
    axes = net.axes()
    nodes = [len(a) for a in axes]
    if int(np.prod(nodes)) != net.n_nodes:
        raise ConfigError("the network's centres are not a regular grid: "
                          "set its grid with lower, upper, nodes and width "
                          "in Python")
    return {"lower": [float(a[0]) for a in axes],
            "upper": [float(a[-1]) for a in axes],
            "nodes": nodes, "width": net.width.tolist()}


def toml_value(value: Any) -> str:
    """The TOML of a setting's value: numbers, strings, booleans, lists.

    Parameters
    ----------
    value : float, int, bool, str or sequence of these

    Returns
    -------
    str

    Examples
    --------
    >>> toml_value([1.5, float("inf"), "a"])
    '[1.5, inf, "a"]'
    """
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float)):
        if isinstance(value, float) and math.isnan(value):
            return "nan"
        if isinstance(value, float) and math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, (list, tuple, np.ndarray)):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    raise TypeError(f"cannot write {value!r} to TOML")

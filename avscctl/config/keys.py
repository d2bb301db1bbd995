"""Settings keys: what each names, reading one, and a scenario with some set.

The key grammar is in `avscctl.config`: ``horizon``, ``plant.<arg>``,
``design.<field>``, ``design.networks.<i>.<what>``, ``key[i]``. This module
checks a key against a scenario (`experiment_keys`), reads a setting
(`get_value`), sets some (`apply_overrides`), and reads the spellings a
user writes them in: ``key=value`` (`parse_assignment`), TOML tables
(`flatten`), elements of vectors (`split_element`, `fold_elements`).
"""

from __future__ import annotations

import dataclasses
import inspect
import pathlib
import re
import tomllib
from collections.abc import Callable, Iterable, Mapping
from typing import Any

import control as ct
import numpy as np

from .._checks import did_you_mean
from ..controllers.kinds import kind_of
from ..factory_refs import check_allowed
from ..rbf import RBFNetwork
from ..scenarios import Scenario, scenario  # noqa: F401 -- the doctests'
from . import perturbations as _perturbations
from .errors import ConfigError, checked_call

__all__ = ["EXPERIMENT_KEYS", "parse_assignment", "flatten",
           "experiment_keys", "get_value", "apply_overrides", "check_x0",
           "split_element", "fold_elements"]

#: Settings of the experiment itself.
EXPERIMENT_KEYS = ("horizon", "transient", "n_points", "x0", "rtol")
# Design fields that fix the structure of the loop: changing them means a
# different scenario, not an override.
_STRUCTURE = ("steps", "n_masses")
_STEP_SKIP = ("network", "nn_inputs")
_GRID = ("lower", "upper", "nodes", "width")
_ELEMENT = re.compile(r"^(?P<key>.+)\[(?P<index>\d+)\]$")
_Entries = dict[str, tuple[str, Any]]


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
        items: Iterable[tuple[str, Any]]
        if isinstance(value, dict) and not (leaf and leaf(value)):
            items = flatten(value, f"{name}.", leaf=leaf,
                            source=source).items()
        else:
            items = [(name, value)]
        for full, v in items:
            if full in out:
                # e.g. "design.k" = 4 and [design] k = 3: which one is meant?
                raise ConfigError.for_key(
                    full, "given twice (as a dotted key and in a table)",
                    source)
            out[full] = v
    return out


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
    keys += [f"observer.{a}" for a in _observer_args(sc)]
    keys += _perturbations.perturbation_keys(sc)
    return keys


def get_value(sc: Scenario, key: str, *,
              source: str | pathlib.Path | None = None) -> Any:
    """The current value of one setting of a scenario.

    Parameters
    ----------
    sc : Scenario
    key : str
        See `avscctl.config`.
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
    elif part == "observer":
        value = sc.observer.get(name, inspect.signature(
            _observer_factory(sc)).parameters[name].default)
    elif part == "perturbation":
        value = _perturbations.current_value(sc, name, rest, key, source)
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
        ``{key: value}``; keys as in `avscctl.config`.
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
            raise ConfigError.for_key(
                key, f"must be a value, got a table {value!r}", source)
    # each part's {name: (the key or keys given, value)}
    experiment: _Entries = {}
    plant: _Entries = {}
    ref: _Entries = {}
    design: _Entries = {}
    steps: _Entries = {}
    observer: _Entries = {}
    grids: dict[int, _Entries] = {}
    perturbed: dict[str, _Entries] = {}
    folded = _fold(overrides, lambda key: _current(sc, key, source), source)
    for key, (label, value) in folded.items():
        part, name, rest = _split(sc, key, source)
        target = {"experiment": experiment, "plant": plant, "reference": ref,
                  "design": design, "step": steps,
                  "observer": observer}.get(part)
        if part == "step":
            label = key              # _new_design names the element, key[i]
        if target is not None:
            target[name] = (label, value)
        elif part == "perturbation":
            perturbed.setdefault(name, {})[rest] = (label, value)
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
    if observer:
        from ..observers import observer_from
        new = new.replace(observer={**(sc.observer or {}),
                                    **_values(observer)})
        checked_call(_labels(observer), source, observer_from, new.observer)
    if perturbed:
        new = _perturbations.with_perturbations(new, perturbed, source)
    if experiment:
        changes = _values(experiment)
        if "horizon" in changes and "transient" not in changes:
            new = checked_call(_labels({"horizon": experiment["horizon"]}),
                               source, new.with_horizon,
                               changes.pop("horizon"))
        new = checked_call(_labels(experiment), source, new.replace,
                           **changes)
    if plant or "x0" in experiment:
        check_x0(new, _labels(plant), source)
    if plant or ref or design or steps or grids or observer or perturbed \
            or "x0" in experiment:
        # the loop and the state must fit together (signals, filters, the
        # noise on each output)
        wrapped = [label for fields in perturbed.values()
                   for label, _ in fields.values()]
        checked_call(_labels({**plant, **ref, **design, **steps, **observer,
                              **experiment}) + wrapped, source,
                     getattr, new, "initial_state")
    return new


def check_x0(sc: Scenario, plant_keys: Iterable[str],
             source: str | pathlib.Path | None = None) -> None:
    """Check a scenario's x0 against its plant's states.

    A wrong length is named as ``x0``: the loop's own check would blame
    every key that rebuilt the loop.

    Parameters
    ----------
    sc : Scenario
    plant_keys : iterable of str
        The keys that built the plant: blamed if the plant cannot be built.
    source : str or pathlib.Path, optional
        File name for messages.

    Returns
    -------
    None

    Raises
    ------
    ConfigError
        If the plant cannot be built or x0 has not one value per state.
    """
    plant = checked_call(plant_keys, source, sc.plant_factory,
                         **sc.plant_params)
    if not isinstance(plant, ct.InputOutputSystem):
        raise ConfigError.for_key(
            "plant.factory", f"{sc.plant!r} must return a python-control "
            f"system, got {type(plant).__name__} {plant!r:.60}", source)
    n, given = plant.nstates, [float(v) for v in sc.x0]
    if len(given) != n:
        raise ConfigError.for_key(
            "x0", f"has the wrong length: the plant has {n} states "
            f"({', '.join(plant.state_labels)}), so x0 needs length "
            f"{n}, one value per state, got length {len(given)}: "
            f"{given}", source)


# --- keys -----------------------------------------------------------------

def _split(sc, key, source=None):
    """(part, name, rest) of a key, checked against the scenario."""
    if not isinstance(key, str) or not key:
        raise ConfigError.for_key(
            None, f"keys must be non-empty strings, got {key!r}", source)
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
    if head == "observer" and tail in _observer_args(sc):
        return "observer", tail, None
    if head == _perturbations.HEAD:
        named = _perturbations.split_field(tail)
        if named is None:
            raise ConfigError.for_key(
                key, f"write {_perturbations.HEAD}.<name>.<field>, the field "
                f"one of {', '.join(_perturbations.FIELDS)}", source)
        return "perturbation", *named
    if head != "design":
        raise _unknown(sc, key, source)
    if tail in _STRUCTURE:
        raise ConfigError.for_key(
            key, "fixes the structure of the loop and cannot be "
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
            raise ConfigError.for_key(
                key, f"no network {index!r}: steps with a network "
                f"are {with_net} (0-based)", source)
        if what not in _GRID:
            raise ConfigError.for_key(
                key, f"a network grid has {', '.join(_GRID)}", source)
        return "grid", int(index), what
    raise _unknown(sc, key, source)


def _unknown(sc, key, source):
    known = experiment_keys(sc)
    return ConfigError.for_key(
        key, f"unknown key for scenario {sc.name!r}; "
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
        raise ConfigError.for_key(
            key, f"{whole} is not a vector (its value is "
            f"{vector!r}): set it without [{index}]", source)
    if index >= len(vector):
        n = len(vector)
        raise ConfigError.for_key(
            key, f"{whole} has {n} element{'s' * (n != 1)} (0 to "
            f"{n - 1})", source)
    return vector


def _factory(sc, part):
    """The plant or reference factory of `sc` (`part`: "plant" or
    "reference")."""
    return sc.plant_factory if part == "plant" else sc.reference_factory


def _observer_factory(sc):
    from ..observers import OBSERVERS
    return OBSERVERS[sc.observer["type"]]


def _observer_args(sc):
    # the arguments of a scenario's observer (none without one)
    if sc.observer is None:
        return []
    return [a for a in _factory_args(_observer_factory(sc))
            if a != "measured"]


def _factory_args(factory):
    return [name for name, p in inspect.signature(factory).parameters.items()
            if name != "name" and p.kind in (p.POSITIONAL_OR_KEYWORD,
                                             p.KEYWORD_ONLY)]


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


def _labels(entries):
    # the keys as given of {name: (key, value)} entries, for messages
    return [label for label, _ in entries.values()]


def _check_build(sc, entries, part, source):
    factory = _factory(sc, part)
    params = sc.plant_params if part == "plant" else sc.reference_params
    checked_call(_labels(entries), source, factory, **params)


def _new_design(design, fields, steps, grids, source):
    steps_now = list(getattr(design, "steps", ()))
    for index, entries in grids.items():
        net = steps_now[index].network
        spec = _grid_spec(net)
        spec.update(_values(entries))
        new_net = checked_call(_labels(entries), source, RBFNetwork.grid,
                               **spec)
        if new_net.n_inputs != net.n_inputs:
            raise ConfigError.for_key(
                ", ".join(_labels(entries)), f"the network of step {index} "
                f"has {net.n_inputs} inputs; the new grid has "
                f"{new_net.n_inputs}", source)
        steps_now[index] = dataclasses.replace(steps_now[index],
                                               network=new_net)
    n = len(steps_now)
    for name, (key, value) in steps.items():
        # a list names its bad element key[i] (the element grammar)
        per = _per_step(key, value, n, source)
        steps_now = [checked_call(
            f"{key}[{i}]" if isinstance(value, list) else key,
            source, dataclasses.replace, s, **{name: v})
            for i, (s, v) in enumerate(zip(steps_now, per))]
    changes = {name: _broadcast(getattr(design, name), value)
               for name, (_, value) in fields.items()}
    if "kind" in changes:
        # a registered name, or "module:Class" of a DesignKind: code, so
        # allowed as a factory is (a grid's values come here unchecked)
        label = fields["kind"][0]
        checked_call(label, source, check_allowed, changes["kind"])
        changes["kind"] = checked_call(label, source, kind_of,
                                       changes["kind"])
    if steps or grids:
        changes["steps"] = tuple(steps_now)
    entries = {**fields, **steps,
               **{k: v for e in grids.values() for k, v in e.items()}}
    return checked_call(_labels(entries), source, dataclasses.replace,
                        design, **changes)


def _per_step(key, value, n, source):
    if isinstance(value, list):
        if len(value) != n:
            raise ConfigError.for_key(
                key, f"needs one value per step ({n}), got {len(value)}",
                source)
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



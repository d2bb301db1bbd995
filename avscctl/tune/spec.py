"""What a tuning study searches: settings and ranges, objectives, limits.

A tuning file is an experiment file (`avscctl.config`) with a ``[tune]``
table::

    scenario = "cstr-dsc"
    horizon = 20.0                        # applies to every trial

    [tune]
    objectives = ["max_abs_error", "control_energy"]   # all minimised
    trials = 200
    seed = 1

    [tune.settings]                       # the search space
    "design.k" = {low = 0.5, high = 8.0, log = true}
    "design.delta[1]" = {low = 0.01, high = 0.5, log = true}   # one step
    "design.tau" = {low = 0.005, high = 0.05}

    [tune.constraints]                    # feasible trials only on the front
    max_abs_u = {max = 200.0}
    "max_abs_error@noise" = {max = 0.01}

    [tune.perturbations.noise]            # a named perturbation of the plant
    kind = "measurement_noise"
    std = [0.0025, 0.0025, 0.015]

An objective or constraint is a metric of the run (`Scenario.metric_names`),
or ``metric@name``: the same metric of a run with the named perturbation
(`avscctl.plants.Perturbation`; tracking errors are then those of the true
plant output). ``key[i]`` tunes element ``i`` of a vector setting, the
others keeping their values (the keys of `avscctl.config`). The sampler is
NSGA-II (``sampler = "nsga2"``, the default for two or more objectives,
with ``population``, 20 by default) or TPE (``"tpe"``, the default for
one). Trials are asked in batches of
``batch`` (default: the population for NSGA-II, 8 for TPE) and told in
trial order, so a seed gives the same study however the trials are run.
"""

from __future__ import annotations

import json
import math
import pathlib
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Self

from .. import config
from ..config import ConfigError
from ..config.study import (StudySpec, check_integer, check_metric_names,
                            is_finite_number, read_study_file,
                            unknown_metric)
from ..plants.perturbations import Perturbation

if TYPE_CHECKING:
    import optuna

    from ..config.study import StudyFile

__all__ = ["Setting", "Limit", "TuneSpec", "load_tune", "SAMPLERS"]

#: Samplers a study may use.
SAMPLERS = ("nsga2", "tpe")


@dataclass(frozen=True)
class Setting:
    """A tuned setting and its range.

    Parameters
    ----------
    low, high : float
        The range, ``low < high``.
    log : bool
        Search on a log scale (needs ``low > 0``).
    integer : bool
        Integer values only.
    """

    low: float
    high: float
    log: bool = False
    integer: bool = False

    def __post_init__(self):
        for name in ("low", "high"):
            value = getattr(self, name)
            if not is_finite_number(value):
                raise ConfigError(f"{name} must be a finite number, got "
                                  f"{value!r}")
        for name in ("log", "integer"):
            if not isinstance(getattr(self, name), bool):
                raise ConfigError(f"{name} must be true or false, got "
                                  f"{getattr(self, name)!r}")
        if not self.low < self.high:
            raise ConfigError(f"the range is empty: low ({self.low}) must be "
                              f"below high ({self.high})")
        if self.log and self.low <= 0:
            raise ConfigError(f"a log range must be above 0, got low = "
                              f"{self.low}")
        if self.integer and not (float(self.low).is_integer()
                                 and float(self.high).is_integer()):
            raise ConfigError(f"an integer range needs integer bounds, got "
                              f"{self.low} and {self.high}")

    @classmethod
    def from_table(cls, table: dict[str, Any]) -> Self:
        """Read ``{low = .., high = .., log = true}``.

        Parameters
        ----------
        table : dict

        Returns
        -------
        Setting
        """
        if not isinstance(table, dict):
            raise ConfigError(f"must be a table {{low = .., high = .., log = "
                              f"true}}, got {table!r}")
        table = dict(table)
        if "int" in table:
            table["integer"] = table.pop("int")
        unknown = sorted(set(table) - {"low", "high", "log", "integer"})
        if unknown:
            raise ConfigError(f"unknown field(s) {unknown}; a setting has low,"
                              f" high, log and int")
        missing = [n for n in ("low", "high") if n not in table]
        if missing:
            raise ConfigError(f"needs {' and '.join(missing)}")
        return cls(**table)

    def distribution(self) -> (optuna.distributions.IntDistribution
                               | optuna.distributions.FloatDistribution):
        """The Optuna distribution of this range."""
        import optuna
        if self.integer:
            return optuna.distributions.IntDistribution(
                int(self.low), int(self.high), log=self.log)
        return optuna.distributions.FloatDistribution(
            float(self.low), float(self.high), log=self.log)

    def as_dict(self) -> dict[str, Any]:
        """The fields, for the study's record of its settings."""
        return {"low": self.low, "high": self.high, "log": self.log,
                "integer": self.integer}


@dataclass(frozen=True)
class Limit:
    """A constraint ``min <= metric <= max`` (either bound may be absent)."""

    min: float | None = None
    max: float | None = None

    def __post_init__(self):
        if self.min is None and self.max is None:
            raise ConfigError("a constraint needs min, max or both")
        for name in ("min", "max"):
            value = getattr(self, name)
            if value is not None and not is_finite_number(value):
                raise ConfigError(f"{name} must be a finite number, got "
                                  f"{value!r}")
        if self.min is not None and self.max is not None and \
                not self.min <= self.max:
            raise ConfigError(f"min ({self.min}) must not exceed max "
                              f"({self.max})")

    def violations(self, value: float | None) -> dict[str, float]:
        """How far `value` is outside each bound (<= 0: inside), Optuna's
        constraint values; infinite for a value that is not finite.

        Returns
        -------
        dict
            ``{"min": ..}`` and/or ``{"max": ..}``.
        """
        if value is None or not math.isfinite(value):
            return {name: math.inf for name, bound in (("min", self.min),
                                                        ("max", self.max))
                    if bound is not None}
        out = {}
        if self.min is not None:
            out["min"] = self.min - value
        if self.max is not None:
            out["max"] = value - self.max
        return out


@dataclass(frozen=True)
class TuneSpec(StudySpec):
    """A tuning study: a scenario, what to search, what to minimise.

    Parameters
    ----------
    scenario : str or dict
        Name of a built-in scenario, or the definition of a user's system
        (`avscctl.config.scenario_source`).
    settings : dict
        ``{key: Setting}``; ``key`` as in `avscctl.config`, or ``key[i]``
        for element ``i`` of a per-step setting.
    objectives : tuple of str
        Metrics to minimise, ``metric`` or ``metric@perturbation``.
    base : dict
        Overrides applied to every trial.
    constraints : dict
        ``{metric: Limit}``; metrics as in `objectives`.
    perturbations : dict
        ``{name: Perturbation}`` that objectives and constraints may name.
    trials : int
        Number of trials of the study.
    seed : int
    sampler : {"nsga2", "tpe"}, optional
        Default NSGA-II for two or more objectives, TPE for one.
    population : int
        NSGA-II population size.
    batch : int, optional
        Trials asked at once (run in parallel), default `population` for
        NSGA-II and 8 for TPE.
    name : str
        The study's name (its storage and file names).
    """

    scenario: str | dict
    settings: dict
    objectives: tuple
    base: dict = field(default_factory=dict)
    constraints: dict = field(default_factory=dict)
    perturbations: dict = field(default_factory=dict)
    trials: int = 100
    seed: int = 0
    sampler: str | None = None
    population: int = 20
    batch: int | None = None
    name: str = "tune"

    def __post_init__(self):
        if not isinstance(self.settings, dict) or not self.settings or not \
                all(isinstance(s, Setting) for s in self.settings.values()):
            raise ConfigError(f"settings must map each key to a Setting, got "
                              f"{self.settings!r}")
        object.__setattr__(self, "objectives",
                           check_metric_names("objectives", self.objectives))
        if len(set(self.objectives)) < len(self.objectives):
            raise ConfigError(f"objectives name a metric twice: "
                              f"{list(self.objectives)}")
        if not isinstance(self.constraints, dict) or not all(
                isinstance(c, Limit) for c in self.constraints.values()):
            raise ConfigError(f"constraints must map metrics to a Limit, got "
                              f"{self.constraints!r}")
        if not isinstance(self.perturbations, dict) or not all(
                isinstance(p, Perturbation)
                for p in self.perturbations.values()):
            raise ConfigError(f"perturbations must map names to a "
                              f"Perturbation, got {self.perturbations!r}")
        for name, minimum in (("trials", 1), ("seed", 0), ("population", 2)):
            check_integer(name, getattr(self, name), minimum)
        sampler = self.sampler or ("tpe" if len(self.objectives) == 1
                                   else "nsga2")
        if sampler not in SAMPLERS:
            raise ConfigError(f"sampler must be one of {SAMPLERS}, got "
                              f"{self.sampler!r}")
        object.__setattr__(self, "sampler", sampler)
        batch = self.batch if self.batch is not None else (
            self.population if sampler == "nsga2" else 8)
        object.__setattr__(self, "batch", check_integer("batch", batch, 1))
        # a [perturbations.NAME] of the file applies to every run; one of
        # [tune.perturbations] only to its metric@NAME, on top of those
        clash = sorted({p.name for p in self.base_scenario().perturbations}
                       & set(self.perturbations))
        if clash:
            raise ConfigError(
                f"[tune.perturbations.{clash[0]}]: the scenario has a "
                f"perturbation {clash[0]!r} too ([perturbations."
                f"{clash[0]}], on every run), so metric@{clash[0]} would "
                f"run under both: rename one")
        for key in self.metrics():
            _, _, under = key.partition("@")
            if under and under not in self.perturbations:
                raise ConfigError(
                    f"{key}: no perturbation {under!r}; define it in "
                    f"[tune.perturbations.{under}]" +
                    (f" (defined: {', '.join(self.perturbations)})"
                     if self.perturbations else ""))

    def metrics(self) -> list[str]:
        """Every metric a trial must report: objectives, then constraints.

        Returns
        -------
        list of str
        """
        return list(self.objectives) + [c for c in self.constraints
                                        if c not in self.objectives]

    def check(self, source: str | pathlib.Path | None = None) -> None:
        """Check the spec against its scenario: the tuned settings exist and
        take every value of their range, the metrics are reported by the
        scenario's runs, the perturbations fit its plant.

        Parameters
        ----------
        source : str, optional
            File name for messages.

        Raises
        ------
        ConfigError
            Naming the key (and the file).
        """
        sc = self.base_scenario()
        nominal = self.nominal(source)
        for key, setting in self.settings.items():
            for end in (setting.low, setting.high):
                trial = overrides_of({key: end}, nominal)
                try:
                    config.apply_overrides(sc, trial, source=source)
                except ConfigError as err:
                    raise ConfigError.for_key(
                        f"tune.settings.{key}", f"the end {end} of its range"
                        f" is refused: {err}", source) from None
        known = sc.metric_names()
        for where, keys in (("tune.objectives", self.objectives),
                            ("tune.constraints", self.constraints)):
            for key in keys:
                metric = key.partition("@")[0]
                if metric not in known:
                    raise unknown_metric(where, f"metric {metric!r}", sc,
                                         source)
        for name, perturbation in self.perturbations.items():
            try:
                perturbation.apply(sc.system.plant)
            except (TypeError, ValueError) as err:
                raise ConfigError.for_key(f"tune.perturbations.{name}",
                                          str(err), source) from None

    def nominal(self, source: str | pathlib.Path | None = None
                ) -> dict[str, Any]:
        """The base scenario's values of the tuned settings' keys (the whole
        vector for ``key[i]``).

        Returns
        -------
        dict
        """
        sc = self.base_scenario()
        out = {}
        for key in self.settings:
            try:
                value = config.get_value(sc, key)     # an element for key[i]
            except ConfigError as err:
                message = str(err).removeprefix(f"{key}: ")
                raise ConfigError.for_key(f"tune.settings.{key}", message,
                                          source) from None
            if not (is_finite_number(value) or isinstance(value, list)
                    and value and all(map(is_finite_number, value))):
                # a number, or a per-step vector that a scalar sets whole
                raise ConfigError.for_key(
                    f"tune.settings.{key}", f"cannot be tuned: its value "
                    f"{value!r} is not a number", source)
            whole = config.split_element(key)[0]
            out[whole] = config.get_value(sc, whole)
        return out

    def record(self) -> dict[str, Any]:
        """The settings of the study as plain data: kept in its storage, so a
        resumed study is the same study."""
        return json.loads(json.dumps({
            "scenario": self.scenario, "base": self.base,
            "settings": {k: s.as_dict() for k, s in self.settings.items()},
            "objectives": list(self.objectives),
            "constraints": {k: [c.min, c.max]
                            for k, c in self.constraints.items()},
            "perturbations": {k: [p.kind, p.options]
                              for k, p in self.perturbations.items()},
            "trials": self.trials, "seed": self.seed,
            "sampler": self.sampler, "population": self.population,
            "batch": self.batch}, default=_plain))


def overrides_of(params: Mapping[str, Any],
                 nominal: Mapping[str, Any]) -> dict[str, Any]:
    """The scenario overrides of a trial's parameters.

    Parameters
    ----------
    params : dict
        ``{key: value}``, keys as in `TuneSpec.settings`.
    nominal : dict
        `TuneSpec.nominal`: the vectors that ``key[i]`` elements go into.

    Returns
    -------
    dict
        ``{key: value}`` for `avscctl.config.apply_overrides`.

    Examples
    --------
    >>> overrides_of({"design.k[1]": 3.0, "design.tau": 0.02},
    ...              {"design.k": [1.0, 2.0], "design.tau": 0.01})
    {'design.k': [1.0, 3.0], 'design.tau': 0.02}
    """
    return config.fold_elements(params, nominal)


def load_tune(path: str | pathlib.Path) -> TuneSpec:
    """Read a tuning file.

    Parameters
    ----------
    path : str or pathlib.Path

    Returns
    -------
    TuneSpec
        Checked against its scenario (`TuneSpec.check`); its ``name`` is
        the ``[tune] name`` or the file's stem.

    Raises
    ------
    ConfigError
        Naming the file and the key, for any mistake.
    """
    study = read_study_file(path, "tune", "objectives and [tune.settings]")
    study.reject_unknown(("name", "objectives", "settings", "constraints",
                          "perturbations", "trials", "seed", "sampler",
                          "population", "batch"))
    name = study.pop_name()
    objectives = study.pop_metric_names("objectives")
    tune = study.table
    settings = _tables(tune.pop("settings", None), "tune.settings",
                       Setting.from_table, study, leaf=True)
    if not settings:
        raise study.error("tune.settings", "missing or empty: name the "
                          "settings to tune and their ranges")
    constraints = _tables(tune.pop("constraints", {}), "tune.constraints",
                          lambda t: Limit(**_fields(t, ("min", "max"))),
                          study, leaf=True)
    perturbations = _tables(tune.pop("perturbations", {}),
                            "tune.perturbations", _perturbation, study)
    spec = study.build(TuneSpec, scenario=study.scenario_ref,
                       settings=settings, objectives=tuple(objectives),
                       base=study.base, constraints=constraints,
                       perturbations=perturbations, name=name, **tune)
    spec.check(study.path)
    return spec


def _tables(table, where, read, study: StudyFile, leaf=False):
    # {key: sub-table} read one by one, errors naming the key
    if not isinstance(table, dict):
        raise study.error(where, f"must be a table, got {table!r}")
    if leaf:
        table = config.flatten(table, leaf=_is_leaf, source=study.path)
    out = {}
    for key, value in table.items():
        try:
            out[key] = read(value)
        except (ConfigError, TypeError, ValueError) as err:
            raise study.error(f"{where}.{key}", str(err)) from None
    return out


def _is_leaf(value):
    # a range or limit table, not a level of dotted keys
    return bool(set(value) & {"low", "high", "log", "int", "min", "max"})


def _fields(table, names):
    if not isinstance(table, dict):
        fields = ", ".join(f"{n} = .." for n in names)
        raise ConfigError(f"must be a table {{{fields}}}, got {table!r}")
    unknown = sorted(set(table) - set(names))
    if unknown:
        raise ConfigError(f"unknown field(s) {unknown}; expected "
                          f"{' and/or '.join(names)}")
    return table


def _perturbation(table):
    if not isinstance(table, dict) or "kind" not in table:
        raise ConfigError(f"must be a table with kind = \"measurement_noise\""
                          f" or \"input_saturation\" and its options, got "
                          f"{table!r}")
    options = dict(table)
    return Perturbation(options.pop("kind"), options)


def _plain(value):
    # numpy arrays and numbers in options, as JSON
    import numpy as np
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(f"not plain data: {value!r}")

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
``observer.<arg>``
    An argument of an output-feedback scenario's observer
    (`avscctl.observers.observer_from`), e.g. ``observer.epsilon``.
``perturbations.<name>.<field>``
    A perturbation of the plant (`avscctl.plants.Perturbation`): ``kind``
    (``"measurement_noise"``, ``"input_saturation"``) and its options
    (``std``, ``bandwidth``, ``seed``; ``limit``); in a file, a table
    ``[perturbations.noise]``. A new name needs its kind; a name given
    again changes that perturbation (`avscctl.config.perturbations`).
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

The package, one job a module: `avscctl.config.keys` (the keys, reading
and setting them), `avscctl.config.systems` (the scenario a file names or
defines), `avscctl.config.files` (reading TOML and experiment files),
`avscctl.config.errors` (`ConfigError`), `avscctl.config.perturbations`
(the perturbation keys) and `avscctl.config.study` (what sweep and tuning
files share).
"""

from .errors import ConfigError
from .files import file_name, load_experiment, load_toml, toml_value
from .keys import (EXPERIMENT_KEYS, apply_overrides, experiment_keys,
                   flatten, fold_elements, get_value, parse_assignment,
                   split_element)
from .systems import (DEFINITION_KEYS, base_scenario, scenario_from,
                      scenario_source)

__all__ = ["ConfigError", "apply_overrides", "get_value", "parse_assignment",
           "toml_value",
           "flatten", "load_toml", "load_experiment", "experiment_keys",
           "scenario_source", "scenario_from", "file_name", "split_element",
           "fold_elements", "base_scenario", "EXPERIMENT_KEYS",
           "DEFINITION_KEYS"]

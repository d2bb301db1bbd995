"""Named setups of the thesis studies (methods.md sections 7 and 8).

``scenario(name)`` returns one; ``scenario_names()`` lists them in thesis
order: chapters 2-4 (`pure_feedback`) then chapter 5 (`shafting`).

The names come from the light `index`; the scenarios themselves, and the
names of `base`, are built on first use (PEP 562), so listing them imports
neither python-control nor numpy.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from .index import DESCRIPTIONS

__all__ = ["Scenario", "ScenarioResult", "scenario", "scenario_names",
           "SCENARIOS", "PLANTS", "REFERENCES"]

_FROM_BASE = ("Scenario", "ScenarioResult", "PLANTS", "REFERENCES")

if TYPE_CHECKING:
    from .base import PLANTS, REFERENCES, Scenario, ScenarioResult

    #: Every named scenario, by name.
    SCENARIOS: dict[str, Scenario]


def _build() -> dict[str, Any]:
    from . import pure_feedback, shafting
    return {s.name: s for s in pure_feedback.scenarios()
            + shafting.scenarios()}


def __getattr__(name):
    if name == "SCENARIOS":
        value = _build()
    elif name in _FROM_BASE:
        value = getattr(importlib.import_module(".base", __name__), name)
    else:
        raise AttributeError(f"module {__name__!r} has no attribute "
                             f"{name!r}")
    globals()[name] = value             # once: later reads are plain
    return value


def scenario_names() -> list[str]:
    """Names of the built-in scenarios, in thesis order.

    Returns
    -------
    list of str
    """
    return list(DESCRIPTIONS)


def scenario(name: str) -> Scenario:
    """The built-in scenario called `name`.

    Parameters
    ----------
    name : str
        One of `scenario_names`.

    Returns
    -------
    Scenario
        A fresh copy (its closed loop is built on first use).

    Raises
    ------
    ValueError
        If `name` is unknown; the message lists the known names.

    Examples
    --------
    >>> sc = scenario("cstr-dsc")
    >>> sc.design.kind, sc.horizon
    ('dsc', 50.0)
    """
    if name not in DESCRIPTIONS:
        raise ValueError(f"unknown scenario {name!r}; known scenarios: "
                         f"{', '.join(DESCRIPTIONS)}")
    built = globals().get("SCENARIOS") or __getattr__("SCENARIOS")
    return built[name].replace()

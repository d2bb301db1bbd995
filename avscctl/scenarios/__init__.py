"""Named setups of the thesis studies (methods.md sections 7 and 8).

``scenario(name)`` returns one; ``scenario_names()`` lists them in thesis
order: chapters 2-4 (`pure_feedback`) then chapter 5 (`shafting`).
"""

from __future__ import annotations

from . import pure_feedback, shafting
from .base import PLANTS, REFERENCES, Scenario, ScenarioResult

__all__ = ["Scenario", "ScenarioResult", "scenario", "scenario_names",
           "SCENARIOS", "PLANTS", "REFERENCES"]

#: Every named scenario, by name.
SCENARIOS = {s.name: s for s in pure_feedback.scenarios()
             + shafting.scenarios()}


def scenario_names() -> list[str]:
    """Names of the built-in scenarios, in thesis order.

    Returns
    -------
    list of str
    """
    return list(SCENARIOS)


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
    if name not in SCENARIOS:
        raise ValueError(f"unknown scenario {name!r}; known scenarios: "
                         f"{', '.join(SCENARIOS)}")
    return SCENARIOS[name].replace()

"""A design written out as an experiment file (``avscctl design``).

`suggest_design` returns a design object; to run, sweep or tune it from the
command line it has to live in an experiment file. A design holds networks
and per-step gains that a TOML table cannot rebuild for another kind or
order, so it is written as a short Python module, ``design()`` rebuilding
it with the package's own factory and every number in full (the module is
code that runs, as every ``file.py`` factory is), and the experiment file
is the given one with its ``[design]`` table pointing at it.
"""

from __future__ import annotations

import json
import pathlib
from typing import Any

import numpy as np

from . import config
from ._atomic import write_atomically
from .controllers.design import AVSCDesign
from .factory_refs import absolute, check_allowed, resolve
from .rbf import RBFNetwork

__all__ = ["design_source", "write_design_experiment", "read_system"]


def _number(value):
    # repr keeps every digit: the module rebuilds the design exactly
    return repr(float(value))


def _numbers(values):
    return "[" + ", ".join(_number(v) for v in values) + "]"


def _network_source(net: RBFNetwork) -> str:
    axes = net.axes()
    lower, upper = [a[0] for a in axes], [a[-1] for a in axes]
    nodes = [a.size for a in axes]
    width = np.ravel(net.width)
    grid = RBFNetwork.grid(lower, upper, nodes, width.tolist())
    if grid == net:
        return (f"RBFNetwork.grid({_numbers(lower)}, {_numbers(upper)}, "
                f"{nodes}, {_numbers(width)})")
    rows = ", ".join(_numbers(c) for c in net.centers)
    return f"RBFNetwork([{rows}], {_numbers(width)})"


def design_source(design: AVSCDesign, *, comment: str = "") -> str:
    """Python source of a module whose ``design()`` rebuilds `design`.

    Parameters
    ----------
    design : AVSCDesign
        From `avscctl.controllers.decoupled`, `coupled` or `dsc`.
    comment : str
        Lines put at the top of the module as comments (why the numbers).

    Returns
    -------
    str

    Examples
    --------
    >>> from avscctl.controllers import dsc
    >>> d = dsc([RBFNetwork.grid([-1, -1], [1, 1], 3, 1.0)] * 2, k=2.0,
    ...         gamma=0.5, sigma=0.05, delta=0.05, tau=0.01)
    >>> space = {}
    >>> exec(design_source(d), space)
    >>> space["design"]() == d
    True
    """
    if not isinstance(design, AVSCDesign):
        raise TypeError(f"design must be an AVSCDesign (decoupled, coupled "
                        f"or dsc), got {type(design).__name__}")
    steps = design.steps
    nets = ",\n        ".join(_network_source(s.network) for s in steps)
    args = [f"k={_numbers(s.k for s in steps)}",
            f"gamma={_numbers(s.gamma for s in steps)}",
            f"sigma={_numbers(s.sigma for s in steps)}",
            f"delta={_numbers(s.delta for s in steps)}",
            f"psi0={_numbers(s.psi0 for s in steps)}",
            f"nn_inputs={[list(s.nn_inputs) for s in steps]!r}",
            f"epsilon={_number(design.epsilon)}",
            f"beta_form={design.beta_form!r}", f"smooth={design.smooth!r}"]
    if design.tau:
        args.insert(4, f"tau={_numbers(design.tau)}")
    if design.integral_gain is not None:
        args.append(f"integral_gain={_number(design.integral_gain)}")
    if design.signs is not None:
        args.append(f"signs={list(design.signs)!r}")
    header = "".join(f"# {line}\n" for line in comment.splitlines())
    body = ",\n        ".join(args)
    return (f'{header}"""A {design.kind} design written by avscctl."""\n\n'
            f"from avscctl.controllers import avsc_design\n"
            f"from avscctl.rbf import RBFNetwork\n\n\n"
            f"def design():\n"
            f"    return avsc_design({design.kind!r}, [\n        {nets}],"
            f"\n        {body})\n")


def read_system(path: str | pathlib.Path) -> dict[str, Any]:
    """The plant, reference, x0 and horizon an experiment file defines.

    A file for ``avscctl design`` needs no ``[design]``: that is what is
    asked for.

    Parameters
    ----------
    path : str or pathlib.Path

    Returns
    -------
    dict
        ``plant``, ``reference`` (built by their factories with the file's
        keywords), ``x0`` (a tuple, or None) and ``horizon`` (or None).

    Raises
    ------
    ConfigError
        If the file does not define its system, or a factory fails.
    """
    from .scenarios import PLANTS, REFERENCES
    path = pathlib.Path(path)
    table = config.flatten(config.load_toml(path), source=path)
    if "scenario" in table or "plant.factory" not in table or \
            "reference.factory" not in table:
        raise config.ConfigError(
            f"{path}: avscctl design needs a file that defines its system "
            f"([plant] factory = ..., [reference] factory = ..., x0, "
            f"horizon), not a registered scenario")
    built = {}
    for part, registry in (("plant", PLANTS), ("reference", REFERENCES)):
        try:
            check_allowed(table[f"{part}.factory"])
        except ValueError as err:
            raise config.ConfigError(f"{path}: {part}.factory: {err}") \
                from None
        ref = absolute(table[f"{part}.factory"], path.parent)
        kwargs = {k.partition(".")[2]: v for k, v in table.items()
                  if k.startswith(f"{part}.") and k != f"{part}.factory"}
        try:
            built[part] = resolve(ref, registry, part)(**kwargs)
        except Exception as err:          # noqa: BLE001 (named below)
            raise config.ConfigError(
                f"{path}: {part}.factory {table[f'{part}.factory']!r} with "
                f"{kwargs} failed: {type(err).__name__}: {err}") from None
    x0 = table.get("x0")
    return {"plant": built["plant"], "reference": built["reference"],
            "x0": None if x0 is None else tuple(float(v) for v in x0),
            "horizon": table.get("horizon")}


def _reference_source(factory, kwargs, onset):
    # a reference() that builds the file's reference and starts it as the
    # rule suggested (`avscctl.rules.onset_reference`)
    args = ", ".join(f"{k}={v!r}" for k, v in kwargs.items())
    start = ", ".join(f"{k}={v!r}" for k, v in onset.items())
    return (f"\n\ndef reference():\n"
            f"    \"\"\"The file's reference, started at the plant's rest.\"\"\"\n"
            f"    from avscctl.factory_refs import resolve\n"
            f"    from avscctl.rules import onset_reference\n"
            f"    from avscctl.scenarios import REFERENCES\n"
            f"    user = resolve({factory!r}, REFERENCES, \"reference\")({args})\n"
            f"    return onset_reference(user, {start})\n")


def write_design_experiment(source: str | pathlib.Path, design: AVSCDesign,
                            out: str | pathlib.Path, *,
                            comment: str = "",
                            reference=None) -> tuple[pathlib.Path,
                                                     pathlib.Path]:
    """The experiment file `source` with its design replaced by `design`.

    Parameters
    ----------
    source : str or pathlib.Path
        An experiment file that defines its system (``[plant] factory``,
        ``[reference] factory``, ``x0``, ``horizon``).
    design : AVSCDesign
    out : str or pathlib.Path
        The experiment file to write (``.toml``); the design's module is
        written beside it, ``<stem>_design.py``.
    comment : str
        Why the numbers, written at the top of both files.
    reference : control.NonlinearIOSystem, optional
        The reference to track, when it is the file's started at the
        plant's rest (`avscctl.rules.onset_reference`, as
        `SuggestedDesign.reference` is): the module then has a
        ``reference()`` too, with the file's reference settings in it, and
        the experiment names it.

    Returns
    -------
    (pathlib.Path, pathlib.Path)
        The experiment file and the design's module.

    Raises
    ------
    ConfigError
        If `source` does not define its own system, or `out` is not a
        ``.toml`` path.
    """
    source, out = pathlib.Path(source), pathlib.Path(out)
    if out.suffix != ".toml":
        raise config.ConfigError(f"--out must name a .toml file, got {out}")
    table = config.flatten(config.load_toml(source))
    if "scenario" in table or "plant.factory" not in table:
        raise config.ConfigError(
            f"{source}: avscctl design needs a file that defines its system"
            f" ([plant] factory = ..., [reference] factory = ..., x0, "
            f"horizon), not a registered scenario")
    from .rules import onset_of
    module = out.with_name(f"{out.stem}_design.py")
    onset = None if reference is None else onset_of(reference)
    entries: dict[str, Any] = {}
    for key, value in table.items():
        if key.startswith("design.") or (onset is not None and
                                          key.startswith("reference.")):
            continue              # the old design and its overrides
        if key.endswith(".factory") and isinstance(value, str) and \
                ".py:" in value:
            value = absolute(value, source.parent)     # from out's folder
        entries[key] = value
    entries["design.factory"] = f"{module.name}:design"
    code = design_source(design, comment=comment)
    if onset is not None:
        factory = absolute(table["reference.factory"], source.parent)
        kwargs = {k.partition(".")[2]: v for k, v in table.items()
                  if k.startswith("reference.") and k != "reference.factory"}
        code += _reference_source(factory, kwargs, onset)
        entries["reference.factory"] = f"{module.name}:reference"
    lines = [f"# {line}" for line in comment.splitlines()]
    lines += [f"{json.dumps(k)} = {config.toml_value(v)}"
              for k, v in entries.items()]
    out.parent.mkdir(parents=True, exist_ok=True)
    # each whole or not at all; the module first, which the file names
    write_atomically(module, code)
    write_atomically(out, "\n".join(lines) + "\n")
    return out, module

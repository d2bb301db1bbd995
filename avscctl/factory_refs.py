"""Factories named by strings, so a user's plant, reference or design can be
named in a scenario, an experiment file, a sweep or a tuning study.

A factory reference is one of:

- a built-in name (``"cstr"``, ``"sinusoid"``): a key of the registry;
- ``"package.module:function"``: an importable module's attribute;
- ``"path/to/file.py:function"``: a Python file's attribute, the path
  relative to the experiment file that names it (`absolute`) and stored
  absolute, so pool and Dask workers load the same file. While the file is
  loaded its folder is first on ``sys.path``, as Python puts a script's
  folder, so it can ``import helper`` of a ``helper.py`` beside it (see
  `resolve`).

References are plain strings: specs holding them pickle, and every worker
resolves them itself.

Every reference is checked by `check_allowed` where it is resolved
(`resolve`, the one function that imports by name): a function a data file
may name (an avscctl helper such as `avscctl.controllers.kinds.kind_of`,
or `resolve` itself) that is given another reference resolves it through
the same check, so no chain of names reaches a module that is not allowed.
"""


from __future__ import annotations

import hashlib
import importlib
import importlib.util
import pathlib
import sys
from collections.abc import Callable, Mapping
from typing import Any

__all__ = ["resolve", "absolute", "is_reference", "FactoryError",
           "check_allowed", "ALLOW_ENV"]

#: The environment variable naming the modules (comma-separated, each with
#: its submodules) whose functions experiment files may name as factories,
#: beside avscctl's own and ``file.py`` files.
ALLOW_ENV = "AVSCCTL_FACTORY_MODULES"


class FactoryError(ValueError):
    """A factory reference that cannot be resolved; the message says why."""


def is_reference(text: object) -> bool:
    """True if `text` names a factory by module or file (has a ``:``).

    Parameters
    ----------
    text : object

    Returns
    -------
    bool
    """
    return isinstance(text, str) and ":" in text


def absolute(ref: str, base_dir: str | pathlib.Path | None) -> str:
    """`ref` with a relative ``file.py`` path made absolute from `base_dir`.

    Parameters
    ----------
    ref : str
    base_dir : str or pathlib.Path or None
        Directory of the file that names `ref` (None: the working
        directory).

    Returns
    -------
    str
    """
    if not is_reference(ref):
        return ref
    where, _, attr = ref.rpartition(":")
    if not where.endswith(".py"):
        return ref
    path = pathlib.Path(where)
    if not path.is_absolute():
        path = pathlib.Path(base_dir or ".") / path
    return f"{path.resolve()}:{attr}"


def check_allowed(ref: str) -> None:
    """Refuse a factory reference that names a module not allowed.

    A TOML file is data: a factory ``"os:system"`` in it would run a
    command while the file is read. A reference may name the built-in
    factories, ``file.py:function`` (a Python file it points to: code that
    runs, as a script does), avscctl's own modules (their public names:
    not ``avscctl._private:f`` nor ``avscctl.m:_f``), and the modules
    listed in the environment variable `ALLOW_ENV`
    (``AVSCCTL_FACTORY_MODULES=mypkg,lab.plants``: each with its
    submodules), read where the check runs (set it on every machine a
    sweep or study runs on). Called where files are read, before anything
    is imported, and again by `resolve` for every reference, from a file
    or from Python: a Python caller with a function of another module
    passes the function itself, or allows its module.

    Parameters
    ----------
    ref : str

    Returns
    -------
    None
        When `ref` may be named.

    Raises
    ------
    FactoryError
        Naming the module and how to allow it (the caller names the key).
    """
    if not is_reference(ref):
        return
    where, _, attr = ref.rpartition(":")
    if where.endswith(".py"):
        return
    if _allowed_module(where):
        if where.partition(".")[0] == "avscctl" and _private(where, attr):
            raise FactoryError(
                f"{ref!r}: a private name of avscctl is no factory (a name "
                f"starting with '_'); name a public function")
        return
    raise FactoryError(
        f"{ref!r}: an experiment file may name factories of avscctl, "
        f"of a file.py it points to, or of the modules in {ALLOW_ENV}; "
        f"{where!r} is none of these (a typo? if it is a module you trust, "
        f"run with {ALLOW_ENV}={where})")


def _allowed_module(module):
    """Whether `module` is avscctl, a module of `ALLOW_ENV` or a submodule
    of one (the environment read now)."""
    import os
    allowed = ["avscctl"] + [m.strip() for m in os.environ.get(
        ALLOW_ENV, "").split(",") if m.strip()]
    return any(module == m or module.startswith(m + ".") for m in allowed)


def _private(module, attr):
    # avscctl._pycontrol, avscctl.m:_helper: not part of what files name
    return any(part.startswith("_") for part in
               module.split(".") + attr.split("."))


def _check_defined_where_allowed(ref, obj):
    """Refuse what an avscctl reference names when it was defined in a
    module not allowed: ``avscctl.m:run`` is ``subprocess.run`` if ``m``
    imported it, and the check of the reference's text alone would let it
    pass. (A module of `ALLOW_ENV` is trusted with what it exposes.)"""
    home = getattr(obj, "__module__", None)
    if not isinstance(home, str):
        home = type(obj).__module__
    if _allowed_module(home):
        return
    raise FactoryError(
        f"{ref!r} is {home}.{getattr(obj, '__qualname__', '?')}, imported "
        f"into {ref.rpartition(':')[0]}; {home!r} is not allowed (if it is "
        f"a module you trust, run with {ALLOW_ENV}={home})")


def resolve(ref: str, registry: Mapping[str, Callable[..., Any]],
            what: str) -> Callable[..., Any]:
    """The callable a factory reference names.

    Parameters
    ----------
    ref : str
        A key of `registry`, ``"module:attr"`` or ``"file.py:attr"``.
    registry : dict
        The built-in factories by name.
    what : str
        What is named (``"plant"``), for messages.

    Returns
    -------
    callable

    Raises
    ------
    FactoryError
        Naming `ref`: an unknown name, a module not allowed
        (`check_allowed`, checked before anything is imported) or an
        attribute defined in one, a module or file that cannot be imported
        (with its error), a missing or non-callable attribute.

    Notes
    -----
    A ``file.py`` is loaded once per process, with its folder first on
    ``sys.path`` while it runs, so its top-level ``import helper`` finds a
    ``helper.py`` beside it (Python's convention for a script). The entry
    is removed afterwards: a folder of experiment files left on the path
    would shadow installed modules for the rest of the process. So import
    helpers at the top of the file, not inside a function called later.
    As for a script, a helper is then ``sys.modules["helper"]``: two
    folders with a ``helper.py`` each share the first one loaded.
    """
    if not isinstance(ref, str) or not ref:
        raise FactoryError(f"{what} must be a factory name or "
                           f"'module:function', got {ref!r}")
    if not is_reference(ref):
        if ref in registry:
            return registry[ref]
        named = (f"one of {tuple(sorted(registry))} or " if registry
                 else "")
        raise FactoryError(
            f"{what} must be {named}a factory 'package.module:function' or "
            f"'file.py:function', got {ref!r}")
    where, _, attr = ref.rpartition(":")
    if not where or not attr:
        raise FactoryError(f"{what} {ref!r}: write 'module:function' or "
                           f"'file.py:function'")
    try:
        check_allowed(ref)                   # before anything is imported
    except FactoryError as err:
        raise FactoryError(f"{what} {err}") from None
    module = _load(where, what, ref)
    try:
        obj = getattr(module, attr)
    except AttributeError:
        raise FactoryError(f"{what} {ref!r}: {where} has no attribute "
                           f"{attr!r}") from None
    if not callable(obj):
        raise FactoryError(f"{what} {ref!r}: {attr} is not callable")
    if where.partition(".")[0] == "avscctl":
        try:
            _check_defined_where_allowed(ref, obj)
        except FactoryError as err:
            raise FactoryError(f"{what} {err}") from None
    return obj


def _load(where, what, ref):
    if where.endswith(".py"):
        path = pathlib.Path(where)
        if not path.is_file():
            raise FactoryError(f"{what} {ref!r}: no file {path}")
        # one module per file, whatever process loads it
        name = "avscctl_user_" + hashlib.sha1(
            str(path.resolve()).encode()).hexdigest()[:12]
        if name in sys.modules:
            return sys.modules[name]
        spec = importlib.util.spec_from_file_location(name, path)
        module = importlib.util.module_from_spec(spec)
        sys.modules[name] = module
        folder = str(path.resolve().parent)
        before = sys.path.count(folder)
        sys.path.insert(0, folder)           # its helpers, as for a script
        try:
            spec.loader.exec_module(module)
        except Exception as err:
            del sys.modules[name]
            raise FactoryError(f"{what} {ref!r}: importing {path} failed: "
                               f"{type(err).__name__}: {err}") from None
        finally:
            # our entry only: the file may have changed sys.path itself
            if sys.path.count(folder) > before:
                sys.path.remove(folder)
        return module
    try:
        return importlib.import_module(where)
    except Exception as err:
        raise FactoryError(f"{what} {ref!r}: cannot import {where}: "
                           f"{type(err).__name__}: {err}") from None

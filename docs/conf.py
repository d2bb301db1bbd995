"""Sphinx configuration: the avscctl API reference.

Build (warnings are errors in CI and in ``tests/test_docs_build.py``)::

    pip install -e ".[docs]"
    python -m sphinx -W --keep-going -b html docs docs/_build/html

The API pages are stubs that ``sphinx.ext.autosummary`` writes into
``docs/generated/`` (git-ignored) from each module's ``__all__``; docstrings
are numpydoc, as in python-control. Nothing is fetched at build time (no
intersphinx) and the examples are shown, not run.
"""

import ast
import inspect
import pathlib
import pkgutil
import sys

from docutils import nodes
from docutils.statemachine import StringList
from sphinx.pycode import ModuleAnalyzer
from sphinx.util.docutils import SphinxDirective

DOCS = pathlib.Path(__file__).resolve().parent
ROOT = DOCS.parent
sys.path.insert(0, str(ROOT))

import avscctl  # noqa: E402

# -- Project information ----------------------------------------------------

project = "avscctl"
author = "avscctl developers"
copyright = "avscctl developers"
release = avscctl.__version__
version = ".".join(release.split(".")[:2])

# -- General configuration --------------------------------------------------

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.viewcode",
    "numpydoc",
]

# Stubs for every name in the documented modules' __all__ (the templates in
# _templates/autosummary list a module's __all__ and nothing else).
autosummary_generate = True
autosummary_ignore_module_all = False
autosummary_imported_members = False
templates_path = ["_templates"]

autodoc_default_options = {"show-inheritance": True}
autodoc_member_order = "bysource"
autodoc_typehints = "none"

# numpydoc, configured as python-control's doc/conf.py does: no member
# tables of its own (the class stubs document the members, :members:),
# no toctrees.
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False

# `name` in a docstring is a Python object reference, as in python-control;
# references that do not resolve (numpy, python-control) stay plain code.
default_role = "py:obj"
nitpicky = False

source_suffix = {".rst": "restructuredtext"}
root_doc = "index"
# docs/ also holds the bad-input table and its generator and a measurement
# note: Markdown and Python, not Sphinx sources.
exclude_patterns = ["_build", "Thumbs.db", ".DS_Store",
                    "bad_inputs.md", "bad_inputs.py", "shaft_n8_dsc.md"]
language = "en"
pygments_style = "sphinx"

# -- HTML output ------------------------------------------------------------

html_theme = "alabaster"
html_title = f"avscctl {release}"
html_static_path = []
html_show_sourcelink = False


# -- Module-level data: its ``#:`` comment and a short value ----------------
#
# A constant re-exported by a package (``avscctl.sweep.METRICS``) has its
# ``#:`` comment in the submodule that defines it, where autodoc does not
# look; it would show the docstring of its type (``tuple``) instead. Values
# are summarised (the _templates/autosummary/data.rst stub sets :no-value:):
# ``SCENARIOS`` would print 16 kB of reprs.

def _type_docstring(lines, obj):
    own = inspect.getdoc(type(obj)) or ""
    words = " ".join(" ".join(lines).split())
    return bool(words) and words == " ".join(own.split())


def _comment_in_submodules(name):
    """The ``#:`` comment of ``name`` where a submodule of its package
    assigns the same object."""
    modname, _, attr = name.rpartition(".")
    package = sys.modules.get(modname)
    obj = getattr(package, attr, None)
    for info in pkgutil.iter_modules(getattr(package, "__path__", [])):
        subname = f"{modname}.{info.name}"
        sub = sys.modules.get(subname)
        if sub is None or getattr(sub, attr, None) is not obj:
            continue
        try:
            docs = ModuleAnalyzer.for_module(subname).find_attr_docs()
        except Exception:  # noqa: BLE001 - no source: no comment
            continue
        if ("", attr) in docs:
            return list(docs["", attr])
    return []


def _value_summary(obj):
    text = repr(obj)
    if len(text) <= 160 and "\n" not in text and "``" not in text:
        return f"Value: ``{text}``."
    kind = type(obj).__name__
    if isinstance(obj, dict):
        keys = ", ".join(f"``{k!r}``" for k in list(obj)[:12])
        more = ", .." if len(obj) > 12 else ""
        return f"A ``{kind}`` of {len(obj)} entries, keyed by {keys}{more}."
    if hasattr(obj, "__len__"):
        return f"A ``{kind}`` of {len(obj)} items."
    return f"A ``{kind}``."


def data_docstring(app, what, name, obj, options, lines):
    """autodoc-process-docstring, before numpydoc: module-level data."""
    if what != "data":
        return
    if not lines or _type_docstring(lines, obj):
        lines[:] = _comment_in_submodules(name)
    lines.extend(["", _value_summary(obj)] if lines else [_value_summary(obj)])


# -- The examples page: each file's summary, then the file ------------------

def example_summary(path):
    """The module docstring of a Python file, the first comment paragraph of
    a TOML file (its lines up to the first blank or indented one)."""
    text = path.read_text(encoding="utf-8")
    if path.suffix == ".py":
        return ast.get_docstring(ast.parse(text)) or ""
    lines = []
    for line in text.splitlines():
        if not line.startswith("#"):
            break
        line = line[1:]
        line = line[1:] if line.startswith(" ") else line
        if not line.strip() or line.startswith(" "):
            break
        lines.append(line)
    return "\n".join(lines)


class ExampleSummary(SphinxDirective):
    """``.. example-summary:: ../examples/NAME`` (relative to the page): the
    file's summary, a docstring as reStructuredText, a comment as plain
    text. The page shows the file itself with ``literalinclude``; nothing
    is run."""

    required_arguments = 1

    def run(self):
        rel, path = self.env.relfn2path(self.arguments[0])
        self.env.note_dependency(rel)
        path = pathlib.Path(path)
        summary = example_summary(path)
        container = nodes.container(classes=["example-summary"])
        if path.suffix == ".py":    # a docstring: reStructuredText
            self.state.nested_parse(StringList(summary.splitlines(),
                                               source=str(path)),
                                    self.content_offset, container)
        elif summary:               # a comment: plain text
            container += nodes.paragraph(summary, summary)
        return [container]


def setup(app):
    app.add_directive("example-summary", ExampleSummary)
    app.connect("autodoc-process-docstring", data_docstring, priority=400)
    return {"parallel_read_safe": True}

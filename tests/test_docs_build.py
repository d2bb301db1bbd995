"""The Sphinx API reference builds with warnings as errors (docs/).

The build runs on a copy of docs/ and examples/ in a temporary folder, so
the autosummary stubs it writes (docs/generated/ in the tree) neither land
in the working tree nor go stale there. Needs the "docs" extra
(``pip install -e ".[docs]"``); skipped without it.
"""

import os
import pathlib
import shutil

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
EXAMPLES = ROOT / "examples"
IGNORE = shutil.ignore_patterns("_build", "generated", "__pycache__",
                                "*.pyc")


def example_files():
    patterns = ["*.py", "user_system/*", "tuning/*.toml", "sweeps/*.toml"]
    return sorted({p.relative_to(ROOT).as_posix()
                   for pattern in patterns for p in EXAMPLES.glob(pattern)
                   if p.is_file() and p.suffix in (".py", ".toml")})


def test_examples_page_shows_every_example():
    # cheap, no Sphinx needed: a new example file gets a section
    page = (DOCS / "examples.rst").read_text()
    missing = [f for f in example_files()
               if f".. literalinclude:: ../{f}\n" not in page
               or f".. example-summary:: ../{f}\n" not in page]
    assert not missing, f"docs/examples.rst lacks {missing}"


@pytest.mark.slow
def test_sphinx_build_has_no_warnings(tmp_path):
    if os.environ.get("AVSCCTL_CI_BUILDS_DOCS") == "1":
        pytest.skip("CI builds the docs with -W in a step of its own "
                    "(.ci/run): not twice")
    pytest.importorskip("sphinx", minversion="7",
                        reason="the docs extra is not installed "
                        "(pip install -e \".[docs]\")")
    pytest.importorskip("numpydoc", minversion="1.6",
                        reason="the docs extra is not installed "
                        "(pip install -e \".[docs]\")")
    from sphinx.cmd.build import build_main

    shutil.copytree(DOCS, tmp_path / "docs", ignore=IGNORE)
    shutil.copytree(EXAMPLES, tmp_path / "examples", ignore=IGNORE)
    status = build_main(["-b", "html", "-W", "--keep-going", "-q",
                         "-d", str(tmp_path / "doctrees"),
                         str(tmp_path / "docs"), str(tmp_path / "html")])
    assert status == 0, "Sphinx warnings (shown in the captured stderr)"
    html = tmp_path / "html"
    assert (html / "api.html").is_file()
    assert (html / "generated" / "avscctl.simulate.html").is_file()
    assert (html / "examples.html").is_file()

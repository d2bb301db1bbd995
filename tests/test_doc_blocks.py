"""The documentation's Python runs as a reader runs it.

Every Python block of README.md and docs/ (Markdown ```python fences,
reStructuredText ``.. code-block:: python``), each file's blocks in order
as one script, in a fresh interpreter started in an empty folder with the
project root importable (as for a script saved at the root). A block that
uses a name it never defines or imports fails here.
"""

import pathlib
import re
import subprocess
import sys
import textwrap

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md")),
        *sorted((ROOT / "docs").glob("*.rst"))]

_FENCE = re.compile(r"^```python\n(.*?)^```", re.S | re.M)
_DIRECTIVE = re.compile(r"^\.\. code-block:: python\n((?:\n|[ \t]+.*\n)+)",
                        re.M)


def python_blocks(path):
    """``(line, code)`` of each Python block of `path`, in order; `line`
    is the block's first line in the file (1-based)."""
    text = path.read_text()
    pattern = _FENCE if path.suffix == ".md" else _DIRECTIVE
    blocks = []
    for match in pattern.finditer(text):
        code = match.group(1)
        body = code.lstrip("\n")            # rST: a blank line first
        line = text.count("\n", 0, match.start(1)) + 1 + len(code) - len(body)
        blocks.append((line, textwrap.dedent(body)))
    return blocks


def script_of(path):
    """The blocks of `path` as one script, each marked with its line."""
    rel = path.relative_to(ROOT)
    return "".join(f"# ---- {rel}, line {line}\n{code}\n"
                   for line, code in python_blocks(path))


def test_blocks_are_found():
    # the extraction itself: one block of each syntax, lines 1-based
    md = python_blocks(ROOT / "README.md")
    rst = python_blocks(ROOT / "docs" / "usage.rst")
    assert len(md) >= 5 and len(rst) >= 1
    readme = (ROOT / "README.md").read_text().splitlines()
    assert readme[md[0][0] - 2] == "```python"
    assert rst[0][1].startswith("import numpy as np\n")
    usage = (ROOT / "docs" / "usage.rst").read_text().splitlines()
    assert usage[rst[0][0] - 1] == "   import numpy as np"


DOCS_WITH_CODE = [p for p in DOCS if python_blocks(p)]


@pytest.mark.slow
@pytest.mark.parametrize("path", DOCS_WITH_CODE,
                         ids=[str(p.relative_to(ROOT)) for p in DOCS_WITH_CODE])
def test_documentation_blocks_run(path, tmp_path):
    script = tmp_path / f"{path.stem}_blocks.py"
    script.write_text(script_of(path))
    env = {"PYTHONPATH": str(ROOT), "MPLBACKEND": "Agg",
           "PATH": "/usr/bin:/bin", "HOME": str(tmp_path)}
    proc = subprocess.run([sys.executable, str(script)], cwd=tmp_path,
                          env=env, capture_output=True, text=True,
                          timeout=240)
    assert proc.returncode == 0, (
        f"the Python blocks of {path.relative_to(ROOT)} fail as a reader "
        f"runs them:\n{proc.stderr[-3000:]}")

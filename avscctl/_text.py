"""Text for the command line and table cells, importing nothing heavy.

`avscctl.cli` answers ``--help``, ``--version`` and ``list`` from this and
the scenario index alone, without numpy or python-control.
"""

import sys

__all__ = ["one_line", "show_warning"]


def one_line(message):
    """`message` on one line, for error output and table cells.

    Whitespace runs become one space; other unprintable characters (a record
    separator in an argument ends a line too) are shown escaped.
    """
    text = " ".join(str(message).split())
    return "".join(c if c.isprintable() else repr(c)[1:-1] for c in text)


def show_warning(message, category, filename, lineno, file=None, line=None):
    """A warning as one line in the package's words, ``avscctl: warning:
    ...``, without the source path and code line Python prints: the
    command's `warnings.showwarning` (``avscctl -W`` keeps Python's), and
    its worker processes' (`avscctl.executors.TaskRunner`)."""
    print(f"avscctl: warning: {one_line(message)}",
          file=sys.stderr if file is None else file)

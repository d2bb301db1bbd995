"""Text for the command line and table cells, importing nothing heavy.

`avscctl.cli` answers ``--help``, ``--version`` and ``list`` from this and
the scenario index alone, without numpy or python-control.
"""

__all__ = ["one_line"]


def one_line(message):
    """`message` on one line, for error output and table cells.

    Whitespace runs become one space; other unprintable characters (a record
    separator in an argument ends a line too) are shown escaped.
    """
    text = " ".join(str(message).split())
    return "".join(c if c.isprintable() else repr(c)[1:-1] for c in text)

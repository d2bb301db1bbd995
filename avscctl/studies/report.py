"""One HTML page showing every study's figures and tables: ``report.html``.

The page sits in the output directory beside the files it shows and links
them by relative name (``<img src="fig_2_2.png">``), so the directory can be
moved or archived whole. It has no scripts and no external resources. Every
text is escaped; tables come from `pandas.DataFrame.to_html`.
"""

import datetime
import html
import numbers

import numpy as np

from .._atomic import write_atomically
from .outputs import Figure, Table

__all__ = ["format_value", "render_report", "write_report"]

_STYLE = """
body { font-family: sans-serif; max-width: 62em; margin: 2em auto;
       padding: 0 1em; color: #222; line-height: 1.4; }
h2 { border-bottom: 1px solid #ccc; margin-top: 2.5em; }
figure { margin: 1.5em 0; }
figure img { max-width: 100%; border: 1px solid #eee; }
figcaption { font-size: 0.9em; color: #444; }
table.dataframe { border-collapse: collapse; font-size: 0.8em; }
table.dataframe th, table.dataframe td { border: 1px solid #ccc;
       padding: 0.2em 0.5em; text-align: right; }
.table-wrap { overflow-x: auto; }
.ok { color: #070; } .failed, .missing { color: #a00; }
.failure { border-left: 4px solid #a00; padding: 0.2em 1em;
           background: #fff4f4; }
.failure pre { font-size: 0.75em; overflow-x: auto; }
.missing { border: 1px dashed #a00; padding: 1em; margin: 1.5em 0; }
""".strip()


def format_value(value):
    """Text of one table cell: floats to 4 significant digits.

    Parameters
    ----------
    value : object
        A cell of a metrics table.

    Returns
    -------
    str

    Examples
    --------
    >>> format_value(0.000123456), format_value(12), format_value(1 - 2j)
    ('0.0001235', '12', '1-2j')
    """
    if isinstance(value, (bool, np.bool_)):
        return str(value)
    if isinstance(value, numbers.Integral):
        return str(value)
    if isinstance(value, numbers.Complex) and not isinstance(
            value, numbers.Real):
        z = complex(value)
        return f"{z.real:.4g}{z.imag:+.4g}j"
    if isinstance(value, numbers.Real):
        return "" if np.isnan(value) else f"{float(value):.4g}"
    if isinstance(value, (list, tuple, np.ndarray)):
        return "[" + ", ".join(format_value(v) for v in value) + "]"
    return "" if value is None else str(value)


def _table_html(table):
    frame = table.frame.map(format_value)
    body = frame.to_html(index=False, escape=True, border=0)
    name = html.escape(table.path.name)
    return (f"<h3>{html.escape(table.title)}</h3>\n"
            f'<p><a href="{name}">{name}</a></p>\n'
            f'<div class="table-wrap">\n{body}\n</div>')


def _figure_label(fig):
    if fig.number:
        return f"Figure {fig.number} \u2014 {fig.caption}"
    return fig.caption


def _figure_html(fig):
    label = html.escape(_figure_label(fig))
    if fig.path is None:
        return (f'<div class="missing"><strong>{label}</strong>: '
                f"{html.escape(fig.error or 'not produced')}</div>")
    src = html.escape(fig.path.name)
    alt = html.escape(f"Figure {fig.number}" if fig.number else fig.caption)
    return (f'<figure id="fig-{html.escape(fig.number or fig.path.stem)}">\n'
            f'<img src="{src}" alt="{alt}">\n'
            f"<figcaption>{label}</figcaption>\n</figure>")


def _failure_html(failure):
    return ('<div class="failure">\n'
            f"<p><strong>Failed: {html.escape(failure.what)}</strong> "
            f"\u2014 {html.escape(failure.message)}</p>\n"
            f"<details><summary>traceback</summary>"
            f"<pre>{html.escape(failure.traceback)}</pre></details>\n</div>")


def _section_html(section):
    parts = [f'<section id="{html.escape(section.key)}">',
             f"<h2>{html.escape(section.title)}</h2>"]
    if section.intro:
        parts.append(f"<p>{html.escape(section.intro)}</p>")
    parts += [_failure_html(f) for f in section.failures]
    for item in section.items:
        if isinstance(item, Table):
            parts.append(_table_html(item))
        elif isinstance(item, Figure):
            parts.append(_figure_html(item))
    parts.append("</section>")
    return "\n".join(parts)


def render_report(sections, *, title, version, date=None, horizon=None):
    """The report page as a string.

    Parameters
    ----------
    sections : list of Section
    title : str
    version : str
        avscctl version.
    date : datetime.datetime, optional
        Run date (default: now).
    horizon : float, optional
        The horizon override of the run, if any.

    Returns
    -------
    str
        A complete HTML5 document.
    """
    date = date or datetime.datetime.now()
    failures = [(s, f) for s in sections for f in s.failures]
    run = (f"Run on {date:%Y-%m-%d %H:%M} with avscctl {version}; "
           + ("every scenario with its own horizon." if horizon is None else
              f"every horizon shortened to {horizon:g} s (a quick run: the "
              f"numbers are not the thesis').") )
    if failures:
        items = "\n".join(
            f'<li><a href="#{html.escape(s.key)}">{html.escape(s.title)}</a>'
            f": {html.escape(str(f))}</li>" for s, f in failures)
        status = (f'<p class="failed"><strong>{len(failures)} step(s) '
                  f"failed</strong>; their outputs are missing below.</p>\n"
                  f"<ul>\n{items}\n</ul>")
    else:
        status = '<p class="ok">Every study ran.</p>'
    n_figs = sum(1 for s in sections for f in s.figures if f.path is not None)
    contents = "\n".join(
        f'<li><a href="#{html.escape(s.key)}">{html.escape(s.title)}</a></li>'
        for s in sections)
    body = "\n".join(_section_html(s) for s in sections)
    return f"""<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<title>{html.escape(title)}</title>
<style>
{_STYLE}
</style>
</head>
<body>
<h1>{html.escape(title)}</h1>
<p>{html.escape(run)} {n_figs} figures.</p>
{status}
<nav>
<ul>
{contents}
</ul>
</nav>
{body}
</body>
</html>
"""


def write_report(sections, path, **kwargs):
    """Write `render_report` of `sections` to `path`.

    Parameters
    ----------
    sections : list of Section
    path : pathlib.Path
        Usually ``<out>/report.html``, beside the figures it shows.
    **kwargs
        ``title``, ``version``, ``date``, ``horizon`` of `render_report`.

    Returns
    -------
    pathlib.Path
        `path`.
    """
    # whole or not at all: a full disk leaves the last report, not half
    write_atomically(path, render_report(sections, **kwargs))
    return path

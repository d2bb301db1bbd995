"""The thesis studies of chapters 2-5, and `reproduce`, which runs them all.

`reproduce` is the main job: it runs every study (`STUDIES`: the CSTR
operating points, then chapters 2 to 5), writes the thesis figures under
their numbers (``fig_2_2.png`` .. ``fig_5_12.png``), the metric tables
(``chapter2_metrics.csv`` .. ``chapter5_metrics.csv``,
``design_comparison.csv`` and others) and one ``report.html`` showing them
all.

Modules: `runs` (running scenarios), `figures` (figure numbers, files,
captions, the panels of chapters 2-4), `tables` (metric tables),
`outputs` (what a study produces), `report` (the HTML page),
`operating_points` and `chapter2` .. `chapter5` (one study each, each with
``run(out, *, horizon, progress, earlier) -> Section``).

Failures: a step that raises (a `avscctl.SimulationError` of one scenario,
say) is recorded and the other steps still run; the report is written
whatever happened, showing each failure where its outputs would be, and
`reproduce` then raises `ReproduceError`.
"""

import datetime
import pathlib

from .. import _checks
from . import (chapter2, chapter3, chapter4, chapter5, figures, noise,
               operating_points, outputs, report, runs, sampling, scaling,
               tables)
from .outputs import Failure, Figure, Section, Table

__all__ = ["STUDIES", "TITLE", "reproduce", "run_studies", "ReproduceError",
           "Section", "Figure", "Table", "Failure", "operating_points",
           "chapter2", "chapter3", "chapter4", "chapter5", "figures",
           "noise", "outputs", "report", "runs", "scaling", "sampling",
           "tables"]

#: The studies of the main job, in thesis order.
STUDIES = [operating_points, chapter2, chapter3, chapter4, chapter5,
           scaling, sampling, noise]

#: Title of the report.
TITLE = "avscctl: the simulation studies of thesis chapters 2-5"

_BANNERS = {operating_points: "Operating points and linearisation",
            chapter2: "Chapter 2: decoupled backstepping",
            chapter3: "Chapter 3: coupled backstepping",
            chapter4: "Chapter 4: dynamic surface control",
            chapter5: "Chapter 5: marine shafting",
            scaling: "Long shafts: scaling from N = 2 to 16",
            noise: "Measurement noise: the error floor"}


class ReproduceError(RuntimeError):
    """Some steps of `reproduce` failed; the report shows which.

    Parameters
    ----------
    failures : list of Failure
    report : pathlib.Path
        The report, written in spite of the failures.

    Attributes
    ----------
    failures : list of Failure
    report : pathlib.Path
    """

    def __init__(self, failures, report):
        what = "; ".join(str(f) for f in failures[:3])
        more = f" (and {len(failures) - 3} more)" if len(failures) > 3 else ""
        super().__init__(f"{len(failures)} step(s) of the thesis studies "
                         f"failed: {what}{more}; see {report}")
        self.failures = list(failures)
        self.report = report


def _checked(out, horizon):
    if horizon is not None:
        horizon = _checks.positive("horizon", horizon)
    return pathlib.Path(out), horizon


def run_studies(out, studies=None, *, horizon=None, progress=None):
    """Run studies into `out`, each after the one before.

    Parameters
    ----------
    out : str or pathlib.Path
        Output directory, created if missing.
    studies : list of module, optional
        Study modules (default `STUDIES`); each has ``run(out, *, horizon,
        progress, earlier)``.
    horizon : float, optional
        Override every scenario's horizon (quick runs).
    progress : callable, optional
        Progress callback taking one string.

    Returns
    -------
    list of Section
        One per study; their failures are recorded, not raised.
    """
    out, horizon = _checked(out, horizon)
    out.mkdir(parents=True, exist_ok=True)
    log = progress or outputs.quiet
    sections, earlier = [], {}
    for i, study in enumerate(STUDIES if studies is None else studies):
        banner = _BANNERS.get(study, study.__name__.rsplit(".", 1)[-1])
        log(("\n" if i else "") + f"== {banner}")
        section = study.run(out, horizon=horizon, progress=progress,
                            earlier=dict(earlier))
        earlier.update(section.results)
        sections.append(section)
    return sections


def reproduce(out="results", *, horizon=None, progress=print):
    """Run every thesis study of chapters 2-5 and write ``report.html``.

    Parameters
    ----------
    out : str or pathlib.Path
        Output directory, created if missing; gets the figures
        ``fig_<chapter>_<n>.png`` under their thesis numbers, the metric
        CSVs and ``report.html``.
    horizon : float, optional
        Override every scenario's horizon in seconds (quick runs; the
        numbers are then not the thesis'). Default: each scenario's own.
    progress : callable or None
        Called with each line of progress (scenario runs, tables, files
        written); None for silence.

    Returns
    -------
    pathlib.Path
        The report, ``<out>/report.html``.

    Raises
    ------
    ValueError, TypeError
        If `horizon` is not a positive number (before anything is
        written).
    ReproduceError
        If a step of a study failed: after every other step ran and the
        report, showing the failure, was written. Its ``report`` and
        ``failures`` attributes say where and what.

    Examples
    --------
    >>> reproduce("results", horizon=2.0, progress=None)  # doctest: +SKIP
    PosixPath('results/report.html')
    """
    from .. import __version__
    out, horizon = _checked(out, horizon)
    start = datetime.datetime.now()
    sections = run_studies(out, horizon=horizon, progress=progress)
    path = report.write_report(sections, out / "report.html", title=TITLE,
                               version=__version__, date=start,
                               horizon=horizon)
    if progress is not None:
        progress(f"\nwrote {path}")
    failures = [f for s in sections for f in s.failures]
    if failures:
        raise ReproduceError(failures, path)
    return path

"""The ``avscctl`` command: run, linearise, sweep and reproduce the studies.

    avscctl list
    avscctl run SCENARIO|FILE.toml [--set KEY=VALUE ...] [--out DIR]
    avscctl linearize SCENARIO|FILE.toml [--set KEY=VALUE ...] [--out DIR]
    avscctl sweep FILE.toml [--workers N] [--scheduler ADDRESS] [--out DIR]
    avscctl export SCENARIO|FILE.toml --dt DT [--set KEY=VALUE ...] [--out DIR]
    avscctl tune FILE.toml [--workers N] [--scheduler ADDRESS] [--out DIR]
                 [--storage URL]
    avscctl design FILE.toml [--kind dsc] [--integral] [--out OUT.toml]
    avscctl reproduce [--out DIR] [--horizon T]

Exit status: 0 on success; 1 when a simulation or a check of the work
fails; 2 for bad arguments, files, keys or values (a study another process
is writing too); 74 (``EX_IOERR`` of sysexits.h) when a file cannot be
written or read for a reason of the system, not of its content: a full
disk or quota, a file-size limit, no permission, a read-only file system,
an I/O error; 130 for an interrupted sweep or tuning study (run it again
to resume). Each error is one line on standard error, ``avscctl: error:
...``. What was written before an I/O error is whole: tables, studies and
reports are written beside their place and renamed over it, and a sweep's
row that cannot be appended whole is taken back.
"""

import argparse
import os
import pathlib
import sys
import warnings

from . import __version__
from ._atomic import csv_atomically, figure_atomically
from ._text import one_line, show_warning
from .scenarios.index import DESCRIPTIONS

# Only the standard library and three light modules above: ``--help``,
# ``--version`` and ``list`` answer without numpy or python-control, and
# each command imports what it needs when it runs.

__all__ = ["main", "EX_IOERR"]

#: Exit status of an I/O error (sysexits.h).
EX_IOERR = 74

# errno names of the system's I/O failures (not a missing or bad file,
# which is the user's input: status 2)
_IO_ERRNOS = ("ENOSPC", "EDQUOT", "EFBIG", "EACCES", "EPERM", "EROFS", "EIO")


class _Parser(argparse.ArgumentParser):
    def error(self, message):
        # one line, no usage dump: "avscctl: error: ..."
        self.exit(2, f"avscctl: error: {one_line(message)}\n")


class _Failure(Exception):
    """A one-line error and the exit status it means."""

    def __init__(self, message, status):
        super().__init__(message)
        self.status = status


def _overview(result, path):
    """The overview PNG of a run (`avscctl.plot`)."""
    from .plotting import plot
    sc = result.scenario
    fig = plot(result.response, title=f"{sc.name}: {sc.description}",
               figsize=(7, 8))
    figure_atomically(fig, path, dpi=110)


def _scenario(args):
    """The scenario of ``run``/``linearize``: a name or an experiment file,
    then ``--horizon`` and the ``--set`` overrides."""
    from .config import (ConfigError, apply_overrides, load_experiment,
                         parse_assignment)
    from .scenarios import scenario
    target = args.scenario
    if _is_file(target):
        sc = load_experiment(target)
    else:
        sc = scenario(target)
    overrides = dict(parse_assignment(a) for a in args.set)
    sc = apply_overrides(sc, overrides, source="--set")
    if getattr(args, "horizon", None) is not None:
        if "horizon" in overrides:
            raise ConfigError("give the horizon once: --horizon or --set "
                              "horizon=T")
        sc = apply_overrides(sc, {"horizon": args.horizon},
                             source="--horizon")
    return sc


def _is_file(target):
    return target.endswith(".toml") or os.sep in target


def _run(args):
    sc = _scenario(args)
    result = sc.run()
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    # outputs named after the experiment file, else the scenario
    stem = pathlib.Path(args.scenario).stem if _is_file(args.scenario) \
        else sc.name
    import pandas as pd
    metrics = pd.Series(result.metrics, name=sc.name)
    print(metrics.to_string())
    csv_atomically(metrics.to_frame().T, out / f"{stem}_metrics.csv",
                   index=False)
    csv_atomically(result.to_pandas(), out / f"{stem}_trajectory.csv")
    _overview(result, out / f"{stem}.png")
    print(f"wrote {out}/{stem}_metrics.csv, _trajectory.csv, .png")
    return 0


def _linearize(args):
    from .scenarios.linearization import linearize_scenario
    import pandas as pd
    lin = linearize_scenario(_scenario(args))
    table = lin.modes()
    where = (f"at t = {lin.time:g} s of the run" if lin.kind ==
             "steady rotation" else "with the reference held at its offset")
    print(f"{lin.scenario.name}: {lin.kind} {where}; "
          f"max |dx/dt| = {lin.residual:.3g}"
          + (f", end of settling run {lin.distance:.3g} away"
             if lin.kind == "equilibrium" else ""))
    with pd.option_context("display.width", 120, "display.max_rows", 200):
        print(lin.point().to_string())
        method = getattr(lin.linear, "method", "central")
        how = ("exact Jacobian of the compiled loop" if method == "exact"
               else f"{method} differences")
        print(f"\n{len(table)} eigenvalues ({how}), "
              f"{int((~table['stable']).sum())} not in the open left half "
              f"plane")
        print(table.to_string(float_format=lambda v: f"{v:.6g}"))
    if args.out:
        out = pathlib.Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        csv_atomically(table, out / f"{lin.scenario.name}_modes.csv",
                       index=False)
        csv_atomically(lin.point(),
                       out / f"{lin.scenario.name}_operating_point.csv")
        print(f"wrote {out}/{lin.scenario.name}_modes.csv, "
              f"_operating_point.csv")
    return 0


def _sweep(args):
    from .sweep import SweepInterrupted, load_sweep, plot_sweep, run_sweep
    spec = load_sweep(args.file)
    out = pathlib.Path(args.out or pathlib.Path("results") / spec.name)
    table = out / f"{spec.name}.csv"
    try:
        frame = run_sweep(spec, table, workers=args.workers,
                          scheduler=args.scheduler)
    except SweepInterrupted as err:
        raise _Failure(str(err), 130) from None
    counts = frame["status"].value_counts().to_dict()
    print(f"{spec.name}: {len(frame)} runs "
          f"({', '.join(f'{n} {s}' for s, n in counts.items())}); "
          f"wrote {table}")
    try:
        plot_sweep(frame, spec, out / f"{spec.name}.png")
        print(f"wrote {out / spec.name}.png")
    except Exception as err:           # the table is the result; say why
        print(f"avscctl: warning: no plot: {one_line(err)}", file=sys.stderr)
    import pandas as pd
    with pd.option_context("display.width", 120):
        print(frame.drop(columns="error").describe().T[
            ["mean", "min", "max"]].to_string(float_format="{:.4g}".format))
    return 0


def _export(args):
    from .export import export_controller
    sc = _scenario(args)
    if not args.dt > 0:
        raise ValueError(f"--dt must be > 0, got {args.dt}")
    name = sc.name
    out = pathlib.Path(args.out or pathlib.Path("results") / f"{name}_c")
    # the design as its loop runs it: the plant's signs applied, and an
    # output-feedback scenario's observer inside
    files = export_controller(sc.system.design, args.dt, out, name=name)
    print(f"{name}: controller sampled every {args.dt:g} s; inputs "
          f"{', '.join(files['inputs'])}")
    for key in ("header", "source", "generated_header", "generated"):
        print(f"wrote {files[key]}")
    return 0


def _tune(args):
    from .tune import TuneInterrupted, load_tune, run_tune
    spec = load_tune(args.file)            # every check before any write
    out = pathlib.Path(args.out or pathlib.Path("results") / spec.name)
    try:
        result = run_tune(spec, out, storage=args.storage,
                          workers=args.workers, scheduler=args.scheduler)
    except TuneInterrupted as err:
        raise _Failure(str(err), 130) from None
    frame = result.trials
    counts = frame["status"].value_counts().to_dict()
    print(f"{spec.name}: {len(frame)} trials "
          f"({', '.join(f'{n} {s}' for s, n in counts.items())}), "
          f"{len(result.front)} on the Pareto front")
    import pandas as pd
    with pd.option_context("display.width", 160, "display.max_columns", 30):
        print(result.summary.to_string(index=False,
                                       float_format="{:.5g}".format))
    for key in ("trials", "front", "summary", "figure"):
        print(f"wrote {result.files[key]}")
    print(f"wrote {len(result.files['experiments'])} experiment files in "
          f"{out / 'front'} (avscctl run FILE)")
    return 0


def _design(args):
    from .design_file import read_system, write_design_experiment
    from .rules import suggest
    system = read_system(args.file)
    options = {} if system["horizon"] is None else {
        "horizon": float(system["horizon"])}
    s = suggest(system["plant"], system["reference"], args.kind,
                integral=args.integral, x0=system["x0"], **options)
    src = pathlib.Path(args.file)
    out = pathlib.Path(args.out or src.with_name(
        f"{src.stem}_{args.kind}{'_integral' if args.integral else ''}"
        f".toml"))
    why = "\n".join([f"avscctl design {src.name} --kind {args.kind}"
                     + (" --integral" if args.integral else ""),
                     *s.reasons, f"checks: {s.checks}"])
    toml, module = write_design_experiment(src, s.design, out, comment=why,
                                           reference=s.reference)
    for line in s.reasons:
        print(line)
    print(f"checks: {s.checks} ({s.seconds:.2g} s)")
    print(f"wrote {toml}, {module} (avscctl run {toml})")
    return 0


def _reproduce(args):
    from .studies import reproduce
    # a failed study raises ReproduceError (a RuntimeError: status 1) once
    # the report, which shows each failure in full, is written
    reproduce(args.out, horizon=args.horizon)      # prints its progress
    return 0


def _list(args):
    for name, description in DESCRIPTIONS.items():
        print(f"{name:<26} {description}")
    return 0


def _parser():
    parser = _Parser(prog="avscctl", description=__doc__.splitlines()[0])
    parser.add_argument("--version", action="version",
                        version=f"avscctl {__version__}")
    parser.add_argument("-W", "--verbose", action="store_true",
                        help="show warnings in full, with where they were "
                             "raised (default: one line each)")
    sub = parser.add_subparsers(dest="command", required=True,
                                parser_class=_Parser)
    sub.add_parser("list", help="scenarios with one-line descriptions")
    for name, text in (("run", "run one scenario"),
                       ("linearize", "operating point and modes of a loop")):
        cmd = sub.add_parser(name, help=text)
        cmd.add_argument("scenario", help="a name from 'avscctl list' or an "
                         "experiment file (.toml)")
        cmd.add_argument("--set", action="append", default=[],
                         metavar="KEY=VALUE",
                         help="override a setting, e.g. design.k=3 "
                              "(repeatable; see avscctl.config)")
        cmd.add_argument("--out", default="results" if name == "run" else
                         None, help="output directory")
    sub.choices["run"].add_argument(
        "--horizon", type=float, default=None,
        help="simulated time in seconds (same as --set horizon=T)")
    sweep = sub.add_parser("sweep", help="grid or Monte Carlo sweep")
    sweep.add_argument("file", help="sweep file (.toml)")
    sweep.add_argument("--workers", type=int, default=None,
                       help="local worker processes (default: all cores)")
    sweep.add_argument("--scheduler", default=None, metavar="ADDRESS",
                       help="run on this dask.distributed scheduler")
    sweep.add_argument("--out", default=None,
                       help="output directory (default: results/<name>)")
    export = sub.add_parser("export", help="the sampled controller as C99 "
                            "code")
    export.add_argument("scenario", help="a name from 'avscctl list' or an "
                        "experiment file (.toml)")
    export.add_argument("--dt", type=float, required=True,
                        help="sample period in seconds")
    export.add_argument("--set", action="append", default=[],
                        metavar="KEY=VALUE", help="override a setting")
    export.add_argument("--out", default=None,
                        help="output directory (default: results/NAME_c)")
    tune = sub.add_parser("tune", help="Pareto front of a scenario's "
                          "metrics over its gains (Optuna)")
    tune.add_argument("file", help="tuning file (.toml) with a [tune] table")
    tune.add_argument("--workers", type=int, default=None,
                      help="local worker processes (default: all cores)")
    tune.add_argument("--scheduler", default=None, metavar="ADDRESS",
                      help="run on this dask.distributed scheduler")
    tune.add_argument("--out", default=None,
                      help="output directory (default: results/<name>)")
    tune.add_argument("--storage", default=None, metavar="URL",
                      help="Optuna storage (default: sqlite:///OUT/NAME.db)")
    design = sub.add_parser("design", help="a checked design derived from "
                            "the plant's equations (avscctl.rules)")
    design.add_argument("file", help="experiment file (.toml) that defines "
                        "its plant and reference; its [design], if any, is "
                        "replaced")
    design.add_argument("--kind", default="dsc",
                        choices=("dsc", "decoupled", "coupled"),
                        help="design kind (default dsc)")
    design.add_argument("--integral", action="store_true",
                        help="with integral action")
    design.add_argument("--out", default=None, metavar="OUT.toml",
                        help="experiment file to write (default: "
                             "FILE_KIND.toml beside FILE)")
    rep = sub.add_parser("reproduce", help="every thesis study and "
                         "report.html")
    rep.add_argument("--out", default="results",
                     help="output directory (default: results)")
    rep.add_argument("--horizon", type=float, default=None,
                     help="override every scenario's horizon (quick runs)")
    return parser


def main(argv=None):
    """Entry point of the ``avscctl`` console script.

    Parameters
    ----------
    argv : list of str, optional
        Arguments (default ``sys.argv[1:]``).

    Returns
    -------
    int
        Exit status: 0 on success, 1 if a simulation or operating-point
        search failed, 2 for bad arguments, files, keys or values,
        `EX_IOERR` (74) for an I/O error of the system (a full disk, a
        file-size limit, no permission), 130 for an interrupted sweep or
        study.
    """
    args = _parser().parse_args(argv)
    command = {"list": _list, "run": _run, "linearize": _linearize,
               "sweep": _sweep, "export": _export, "tune": _tune,
               "design": _design, "reproduce": _reproduce}[args.command]
    try:
        with warnings.catch_warnings():
            if not args.verbose:
                warnings.showwarning = show_warning
            return command(args)
    except _Failure as err:
        return _fail(err, err.status)
    except BrokenPipeError:
        # the reader (| head) left: stop quietly, as Unix tools do
        sys.stdout = open(os.devnull, "w")
        return 1
    except RuntimeError as err:
        # the work failed: SimulationError, OperatingPointError,
        # DesignCheckError, SweepError are RuntimeErrors (caught by base
        # class, so that the command's start imports none of them)
        return _fail(err, 1)
    except OSError as err:
        # "FILE: File too large", not "[Errno 27] File too large: 'FILE'"
        text = (f"{err.filename}: {err.strerror}" if err.filename and
                err.strerror else err)
        return _fail(text, _os_error_status(err))
    except (ValueError, TypeError) as err:
        return _fail(err, 2)             # ConfigError is a ValueError
    except ImportError as err:           # an optional dependency is missing
        return _fail(err, 2)
    except KeyboardInterrupt:
        return _fail("interrupted", 130)


def _os_error_status(err):
    """`EX_IOERR` for a failure of the system (`_IO_ERRNOS`), else 2."""
    import errno
    codes = {getattr(errno, name) for name in _IO_ERRNOS
             if hasattr(errno, name)}
    return EX_IOERR if err.errno in codes else 2


def _fail(err, status):
    print(f"avscctl: error: {one_line(err)}", file=sys.stderr)
    return status


if __name__ == "__main__":
    sys.exit(main())

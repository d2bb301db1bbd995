"""Command-line plumbing of the analysis scripts.

The studies themselves live in the package (`avscctl.studies`); this only
parses ``--out`` and ``--horizon`` and runs one study module.
"""

import argparse
import pathlib
import sys


def parse_args(description, argv=None, horizon=True, mkdir=True):
    """``--out DIR`` (created if `mkdir`) and, with `horizon`,
    ``--horizon T``."""
    parser = argparse.ArgumentParser(description=description)
    parser.add_argument("--out", type=pathlib.Path, default=pathlib.Path(
        "results"), help="output directory (default: results)")
    if horizon:
        parser.add_argument("--horizon", type=float, default=None,
                            help="override every scenario's horizon (quick "
                                 "runs)")
    args = parser.parse_args(argv)
    if mkdir:
        args.out.mkdir(parents=True, exist_ok=True)
    return args


def main(study, description, argv=None, horizon=True):
    """Run one module of `avscctl.studies` into ``--out``; exit with
    status 1 after listing its failures, if any."""
    args = parse_args(description, argv, horizon)
    section = study.run(args.out, horizon=getattr(args, "horizon", None),
                        progress=print)
    if section.failures:
        for failure in section.failures:
            print(f"FAILED {failure}", file=sys.stderr)
        raise SystemExit(1)
    print(f"\nwrote tables and figures to {args.out}/")
    return section

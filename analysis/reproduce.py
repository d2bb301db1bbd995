"""Reproduce every simulation study of the thesis chapters 2-5 (the main job).

Writes the figures (``fig_<chapter>_<n>.png`` under their thesis numbers),
one metrics CSV per chapter, the design comparison and ``report.html``
showing them all to ``--out``. Exits with status 1 if a study failed (the
report shows which).

The job is `avscctl.studies.reproduce` (also ``avscctl reproduce``).

Run: ``python analysis/reproduce.py [--out DIR] [--horizon T]``
"""

import sys

import studies

from avscctl.studies import ReproduceError, reproduce


def main(argv=None):
    # reproduce checks the horizon before it creates the directory
    args = studies.parse_args(__doc__.splitlines()[0], argv, mkdir=False)
    try:
        return reproduce(args.out, horizon=args.horizon, progress=print)
    except (ValueError, TypeError) as err:      # a bad --horizon
        raise SystemExit(f"reproduce.py: error: {err}") from None
    except ReproduceError as err:
        for failure in err.failures:
            print(f"FAILED {failure}", file=sys.stderr)
        print(f"report with the failures: {err.report}", file=sys.stderr)
        raise SystemExit(1) from None


if __name__ == "__main__":
    main()

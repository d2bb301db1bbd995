"""Thesis chapter 2: decoupled adaptive backstepping (figs. 2.2-2.9).

Run: ``python analysis/chapter2.py [--out DIR] [--horizon T]``
"""

import studies

SCENARIOS = ["third-order-decoupled", "cstr-decoupled"]


def main(argv=None):
    args = studies.parse_args(__doc__.splitlines()[0], argv)
    results = [studies.run(name, args.horizon) for name in SCENARIOS]
    for r in results:
        studies.draw(r, args.out)
    studies.report(studies.metrics_table(results),
                   args.out / "chapter2_metrics.csv")
    return results


if __name__ == "__main__":
    main()

"""Thesis chapter 3: coupled backstepping, large gains, integral action
(figs. 3.1-3.20).

Run: ``python analysis/chapter3.py [--out DIR] [--horizon T]``
"""

import studies

SCENARIOS = ["third-order-coupled", "cstr-coupled", "cstr-coupled-large-gains",
             "cstr-coupled-integral"]


def main(argv=None):
    args = studies.parse_args(__doc__.splitlines()[0], argv)
    results = {name: studies.run(name, args.horizon) for name in SCENARIOS}
    for name, r in results.items():
        # the large-gain figures compare the error with the normal-gain twin
        twin = results["cstr-coupled"] if "large" in name else None
        studies.draw(r, args.out, twin=twin)
    studies.report(studies.metrics_table(results.values()),
                   args.out / "chapter3_metrics.csv")
    return list(results.values())


if __name__ == "__main__":
    main()

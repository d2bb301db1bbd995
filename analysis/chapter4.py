"""Thesis chapter 4: dynamic surface control (figs. 4.1-4.16), and the
comparison of the three designs on both plants.

Run: ``python analysis/chapter4.py [--out DIR] [--horizon T]``
"""

import pandas as pd

import studies

SCENARIOS = ["third-order-dsc", "cstr-dsc", "cstr-dsc-integral"]
COMPARISON = [f"{plant}-{kind}" for plant in ("third-order", "cstr")
              for kind in ("decoupled", "coupled", "dsc")]


def main(argv=None, earlier=()):
    args = studies.parse_args(__doc__.splitlines()[0], argv)
    results = {name: studies.run(name, args.horizon) for name in SCENARIOS}
    for r in results.values():
        studies.draw(r, args.out)
    studies.report(studies.metrics_table(results.values()),
                   args.out / "chapter4_metrics.csv")
    # the three designs side by side: same error, different effort and cost
    done = {r.scenario.name: r for r in earlier} | results
    rows = [done.get(name) or studies.run(name, args.horizon)
            for name in COMPARISON]
    table = studies.metrics_table(rows)
    table.insert(1, "plant", [r.scenario.plant for r in rows])
    print("\nDesign comparison")
    studies.report(table, args.out / "design_comparison.csv")
    return list(results.values())


if __name__ == "__main__":
    main()

"""Thesis chapter 5: adaptive NN control of the marine shafting system
(figs. 5.1-5.12), baselines, robustness, scaling to N = 4, modal analysis.

The study is `avscctl.studies.chapter5`; this script runs it alone.

Run: ``python analysis/chapter5.py [--out DIR] [--horizon T]``
"""

import studies

from avscctl.studies import chapter5


def main(argv=None):
    return studies.main(chapter5, __doc__.splitlines()[0], argv)


if __name__ == "__main__":
    main()

"""Thesis chapter 3: coupled backstepping, large gains, integral action
(figs. 3.1-3.20).

The study is `avscctl.studies.chapter3`; this script runs it alone.

Run: ``python analysis/chapter3.py [--out DIR] [--horizon T]``
"""

import studies

from avscctl.studies import chapter3


def main(argv=None):
    return studies.main(chapter3, __doc__.splitlines()[0], argv)


if __name__ == "__main__":
    main()

"""Thesis chapter 2: decoupled adaptive backstepping (figs. 2.2-2.9).

The study is `avscctl.studies.chapter2`; this script runs it alone.

Run: ``python analysis/chapter2.py [--out DIR] [--horizon T]``
"""

import studies

from avscctl.studies import chapter2


def main(argv=None):
    return studies.main(chapter2, __doc__.splitlines()[0], argv)


if __name__ == "__main__":
    main()

"""Thesis chapter 4: dynamic surface control (figs. 4.1-4.16), the
comparison of the three designs on both plants and the DSC loop at the CSTR
saddle.

The study is `avscctl.studies.chapter4`; this script runs it alone.

Run: ``python analysis/chapter4.py [--out DIR] [--horizon T]``
"""

import studies

from avscctl.studies import chapter4


def main(argv=None):
    return studies.main(chapter4, __doc__.splitlines()[0], argv)


if __name__ == "__main__":
    main()

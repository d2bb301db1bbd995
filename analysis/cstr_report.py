"""CSTR operating points and linearisation report (the foundation's main job).

Finds the three open-loop steady states of the Uppal-Ray-Poore CSTR at u = 0
from three initial guesses, linearises about each (central differences),
classifies them, steps the input about the stable low-conversion state, and
lists the torsional natural frequencies of the default shafting chains.
Writes CSV tables and PNG figures to ``--out`` (default ``results/``).

The study is `avscctl.studies.operating_points`; this script runs it alone.

Run: ``python analysis/cstr_report.py [--out DIR]``
"""

import studies

from avscctl.studies import operating_points


def main(argv=None):
    return studies.main(operating_points, __doc__.splitlines()[0], argv,
                        horizon=False)


if __name__ == "__main__":
    main()

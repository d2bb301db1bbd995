"""Reproduce every simulation study of the thesis chapters 2-5 (the main job).

Writes the figures (``fig_<chapter>_<n>.png`` under their thesis numbers),
one metrics CSV per chapter and the design comparison to ``--out``.

Run: ``python analysis/reproduce.py [--out DIR] [--horizon T]``
"""

import sys

import chapter2
import chapter3
import chapter4
import chapter5
import cstr_report


def main(argv=None):
    argv = sys.argv[1:] if argv is None else list(argv)
    out = [a for i, a in enumerate(argv) if i and argv[i - 1] == "--out"]
    print("== Operating points and linearisation")
    cstr_report.main(["--out", out[0]] if out else [])
    print("\n== Chapter 2: decoupled backstepping")
    done = chapter2.main(argv)
    print("\n== Chapter 3: coupled backstepping")
    done += chapter3.main(argv)
    print("\n== Chapter 4: dynamic surface control")
    chapter4.main(argv, earlier=done)
    print("\n== Chapter 5: marine shafting")
    chapter5.main(argv)


if __name__ == "__main__":
    main()

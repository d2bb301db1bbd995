"""How long the ``avscctl`` command takes to start, beside a bare Python.

Each line is started as a new process, several times over, interleaved
(round-robin, so a busy moment of the machine falls on every line alike),
and the median wall time is kept:

- a bare Python start (``python -c pass``) and ``import control``: the two
  references;
- ``avscctl --help``, ``--version`` and ``list``: targets within 10x of
  the bare start (issue 30);
- each command's own start: the command with a file that does not exist,
  so it imports what it needs and stops at the read (status 2): targets no
  more than importing python-control.

    python benchmarks/bench_cli.py [--repeats 7]

Writes ``benchmarks/cli.csv``.
"""

import argparse
import csv
import pathlib
import statistics
import subprocess
import sys
import tempfile
import time

HERE = pathlib.Path(__file__).resolve().parent
AVSCCTL = [sys.executable, "-m", "avscctl.cli"]

#: (name, argv, expected status, reference, target ratio)
LINES = [
    ("python -c pass", [sys.executable, "-c", "pass"], 0, None, None),
    ("import control", [sys.executable, "-c", "import control"], 0, None,
     None),
    ("avscctl --help", AVSCCTL + ["--help"], 0, "python -c pass", 10.0),
    ("avscctl --version", AVSCCTL + ["--version"], 0, "python -c pass",
     10.0),
    ("avscctl list", AVSCCTL + ["list"], 0, "python -c pass", 10.0),
    ("avscctl run", AVSCCTL + ["run", "missing.toml"], 2, "import control",
     1.0),
    ("avscctl linearize", AVSCCTL + ["linearize", "missing.toml"], 2,
     "import control", 1.0),
    ("avscctl export", AVSCCTL + ["export", "missing.toml", "--dt", "0.001"],
     2, "import control", 1.0),
    ("avscctl sweep", AVSCCTL + ["sweep", "missing.toml"], 2,
     "import control", 1.0),
    ("avscctl tune", AVSCCTL + ["tune", "missing.toml"], 2, "import control",
     1.0),
    ("avscctl design", AVSCCTL + ["design", "missing.toml"], 2,
     "import control", 1.0),
]


def measure(repeats):
    """Median seconds of each line, by name."""
    times = {name: [] for name, *_ in LINES}
    with tempfile.TemporaryDirectory() as cwd:
        for _ in range(repeats):
            for name, argv, status, *_ in LINES:
                start = time.perf_counter()
                proc = subprocess.run(argv, cwd=cwd, capture_output=True,
                                      text=True)
                times[name].append(time.perf_counter() - start)
                if proc.returncode != status:
                    raise SystemExit(f"{name}: status {proc.returncode}, "
                                     f"expected {status}: {proc.stderr}")
    return {name: statistics.median(t) for name, t in times.items()}


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--out", default=str(HERE / "cli.csv"))
    args = parser.parse_args(argv)
    median = measure(args.repeats)
    rows = []
    for name, _, _, reference, target in LINES:
        ratio = median[name] / median[reference] if reference else None
        met = "" if target is None else ("met" if ratio <= target
                                         else "MISSED")
        rows.append(dict(line=name, seconds=round(median[name], 4),
                         reference=reference or "",
                         ratio="" if ratio is None else round(ratio, 2),
                         target="" if target is None else target, met=met))
        print(f"{name:22s} {median[name] * 1e3:8.1f} ms"
              + ("" if ratio is None else
                 f"  {ratio:5.2f}x {reference} (target <= {target:g}x: "
                 f"{met})"))
    with open(args.out, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()

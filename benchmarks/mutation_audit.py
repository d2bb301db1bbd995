"""Seed known bugs, one at a time, and see which tests catch them.

Each mutant is one textual change to one file of the package (a formula, a
check, a start). The project's last commit (``git archive HEAD``: work in
progress does not count) is copied to a temporary folder; for each mutant
a copy of it gets the change, and pytest runs there: first the quick tier
(``-m "not slow"``), then, if the mutant survived it, the rest. A mutant
is *killed* when a test fails; the table says by which tier and which test
first. A kill counts only in a tier the unmutated copy passes (it is run
once per tier, first).

    python benchmarks/mutation_audit.py                    # every mutant
    python benchmarks/mutation_audit.py --only rule-gain   # one
    python benchmarks/mutation_audit.py --tests tests/test_transcription.py

``--tests`` runs only those test paths (in one tier) and ``--commit``
audits another commit's tree, e.g. to compare two versions of one test
file on the same mutants. Writes ``benchmarks/mutation.csv`` (or
``--out``). The copy imports its own package: the project root comes
first on ``sys.path`` (``python -m pytest`` run in the copy), ahead of an
editable install of the original.
"""

import argparse
import csv
import os
import pathlib
import re
import shutil
import subprocess
import sys
import tempfile
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]

#: (name, file, text, mutated text): each text occurs exactly once.
MUTANTS = [
    # the eight (the last audit's)
    ("observer-coefficient", "avscctl/observers.py",
     "float(math.comb(n, i)) for i in range(1, n + 1)",
     "float(math.comb(n, i) + (i == 1)) for i in range(1, n + 1)"),
    ("observer-epsilon-power", "avscctl/observers.py",
     "ai / epsilon ** (i + 1)", "ai / epsilon ** i"),
    ("linear-slope", "avscctl/simulation/linear_backend.py",
     "slope = (U[:, k + 1] - U[:, k]) / h",
     "slope = (U[:, k + 1] - U[:, k]) / (2 * h)"),
    ("rule-gain", "avscctl/rules.py",
     "k = speeds / ((1 + share) * g_mid)", "k = speeds / g_mid"),
    ("envelope-margin", "avscctl/simulation/envelope.py",
     "lo, hi = lower - margin * reach, upper + margin * reach",
     "lo, hi = lower - margin * reach / 2, upper + margin * reach / 2"),
    ("table-crc", "avscctl/sweep/table.py",
     "if checked and not (_CRC.fullmatch(crc)",
     "if False and not (_CRC.fullmatch(crc)"),
    ("c-range-check", "avscctl/export.py",
     "|| inputs[i] > {prefix}_high[i]",
     "|| inputs[i] >= {prefix}_high[i]"),
    ("dsc-filter-start", "avscctl/controllers/blocks.py",
     "return [u[0]]                       # omega_i(0) = alpha_i(0)",
     "return [0.0]"),
    # the laws of methods.md, which the transcription tests check
    ("smooth-term-delta", "avscctl/smooth.py",
     "return -z * pb * pb / (abs(z) * pb + delta)",
     "return -z * pb * pb / (abs(z) * pb + 2 * delta)"),
    ("adaptation-sigma-sign", "avscctl/controllers/blocks.py",
     "dpsi = gamma * (abs(z) * beta - sigma * psi)",
     "dpsi = gamma * (abs(z) * beta + sigma * psi)"),
    ("coupled-cross-term", "avscctl/controllers/kinds.py",
     "return beta * (1 + m.sqrt(u[2] * u[2] + eps))",
     "return beta * (1 + m.sqrt(u[2] * u[2] + 2 * eps))"),
    ("dsc-bound-omega", "avscctl/controllers/kinds.py",
     "return beta + m.sqrt(u[2] * u[2] + eps)",
     "return beta + m.sqrt(u[1] * u[1] + eps)"),
    ("shaft-sigma-sign", "avscctl/controllers/shafting.py",
     "dW = Gamma * (S * z - sigma * W)", "dW = Gamma * (S * z + sigma * W)"),
    ("cstr-rate", "avscctl/plants/examples.py",
     "m.exp(x2 / (1 + x2 / p[\"gamma0\"]))",
     "m.exp(x2 / (1 + 2 * x2 / p[\"gamma0\"]))"),
    ("sinusoid-derivative", "avscctl/reference.py",
     "out = [A * w ** k * m.sin(arg + k * math.pi / 2)",
     "out = [A * w ** k * m.sin(arg - k * math.pi / 2)"),
    # one backend's namespace wrong, the others right
    ("casadi-fmax", "avscctl/namespaces.py",
     "\"casadi\", ca, ca, fmin=ca.fmin, fmax=ca.fmax,",
     "\"casadi\", ca, ca, fmin=ca.fmin, fmax=ca.fmin,"),
    ("numpy-sum", "avscctl/namespaces.py",
     "return _add_reduce(np.ascontiguousarray(np.moveaxis(v, 0, -1)), axis=-1)",
     "return _add_reduce(np.ascontiguousarray(np.moveaxis(v, 0, -1)), "
     "axis=-1) * (1 + 1e-6)"),
]


def _copy(tree, commit):
    tree.mkdir()
    archive = subprocess.run(["git", "-C", str(ROOT), "archive", commit],
                             capture_output=True, check=True).stdout
    subprocess.run(["tar", "-x", "-C", str(tree)], input=archive, check=True)


def _mutate(tree, name, path, text, mutated):
    file = tree / path
    source = file.read_text()
    if source.count(text) != 1:
        raise SystemExit(f"mutant {name}: {text!r} occurs "
                         f"{source.count(text)} times in {path}")
    file.write_text(source.replace(text, mutated))


def _pytest(tree, args, timeout):
    """(killed, first failing test or '', seconds) of pytest in `tree`."""
    start = time.perf_counter()
    cmd = [sys.executable, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider",
           *args]
    env = dict(os.environ, MPLBACKEND="Agg", PYTHONDONTWRITEBYTECODE="1")
    try:
        proc = subprocess.run(cmd, cwd=tree, env=env, capture_output=True,
                              text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return True, f"(timeout after {timeout} s)", time.perf_counter() - start
    seconds = time.perf_counter() - start
    if proc.returncode == 5:
        raise SystemExit(f"no tests ran: {' '.join(args)}")
    failed = re.findall(r"^(?:FAILED|ERROR) (\S+)", proc.stdout, re.M)
    return proc.returncode != 0, (failed[0] if failed else ""), seconds


def audit(mutants, tests=None, timeout=1800, commit="HEAD", workers=0):
    """Rows of the audit table, one per mutant, on `commit`'s tree."""
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        clean = pathlib.Path(tmp) / "clean"
        _copy(clean, commit)
        check = subprocess.run(
            [sys.executable, "-c", "import avscctl; print(avscctl.__file__)"],
            cwd=clean, capture_output=True, text=True)
        assert str(clean) in check.stdout, (
            f"the copy imports another avscctl: {check.stdout}{check.stderr}")
        tiers = ([("given", list(tests))] if tests else
                 [("quick", ["-m", "not slow"]), ("slow", ["-m", "slow"])])
        clean_tiers = set()         # tiers the unmutated tree passes

        def run(tree, tier, args):
            return _pytest(tree, ["-n", str(workers), *args], timeout)

        for name, path, text, mutated in mutants:
            tree = pathlib.Path(tmp) / name
            shutil.copytree(clean, tree)
            _mutate(tree, name, path, text, mutated)
            row = dict(mutant=name, file=path, killed=False, tier="",
                       test="", seconds=0.0)
            for tier, args in tiers:
                if tier not in clean_tiers:
                    # a kill only counts where the clean tree passes
                    failed, test, _ = run(clean, tier, args)
                    if failed:
                        raise SystemExit(f"the unmutated tree fails the "
                                         f"{tier} tier: {test}")
                    clean_tiers.add(tier)
                killed, test, seconds = run(tree, tier, args)
                row["seconds"] += seconds
                if killed:
                    row.update(killed=True, tier=tier, test=test)
                    break
            row["seconds"] = round(row["seconds"], 1)
            print(f"{name:24s} {'killed' if row['killed'] else 'SURVIVED':8s} "
                  f"{row['tier']:5s} {row['seconds']:7.1f} s  {row['test']}",
                  flush=True)
            rows.append(row)
            shutil.rmtree(tree)
    return rows


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--only", action="append", default=[],
                        help="a mutant's name (repeatable)")
    parser.add_argument("--tests", nargs="+", default=None,
                        help="test paths to run instead of the two tiers")
    parser.add_argument("--commit", default="HEAD",
                        help="the commit whose tree is audited")
    parser.add_argument("--workers", type=int, default=0,
                        help="pytest-xdist workers per run (default 0: "
                             "in one process)")
    parser.add_argument("--out", default=str(ROOT / "benchmarks" /
                                              "mutation.csv"))
    args = parser.parse_args(argv)
    known = {m[0] for m in MUTANTS}
    unknown = set(args.only) - known
    if unknown:
        parser.error(f"unknown mutants {sorted(unknown)}; known: "
                     f"{sorted(known)}")
    mutants = [m for m in MUTANTS if not args.only or m[0] in args.only]
    rows = audit(mutants, args.tests, commit=args.commit,
                 workers=args.workers)
    with open(args.out, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    print(f"{sum(r['killed'] for r in rows)} of {len(rows)} killed; "
          f"wrote {args.out}")


if __name__ == "__main__":
    main()

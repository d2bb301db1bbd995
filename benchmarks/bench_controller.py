"""Microseconds per step of the sampled controller: the generated C (timed
in C, -O2) beside the Python object (`design.controller(dt)`), for each
design exported.

Run from the project root: ``python benchmarks/bench_controller.py``;
writes ``benchmarks/controller.csv``. Needs a C compiler (``cc``).
"""

import pathlib
import shutil
import subprocess
import tempfile
import time

import pandas as pd

from avscctl.export import export_controller
from avscctl.scenarios import scenario

SCENARIOS = {"cstr-dsc": 1e-3, "shaft-dsc": 1e-3, "shaft4-dsc": 5e-4}
C_STEPS, PY_STEPS = 200_000, 2000

_MAIN = """#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <time.h>
#include "{p}_controller.h"
int main(void) {{
    {p}_state s; double in[{n}]; double acc = 0.0; int i, j;
    struct timespec a, b;
    {p}_init(&s);
    clock_gettime(CLOCK_MONOTONIC, &a);
    for (i = 0; i < {steps}; ++i) {{
        for (j = 0; j < {n}; ++j) in[j] = 0.3 + 1e-3 * ((i + j) % 17);
        acc += {p}_step(&s, in);
    }}
    clock_gettime(CLOCK_MONOTONIC, &b);
    printf("%.6f %g\\n", ((b.tv_sec - a.tv_sec) * 1e9
                         + (b.tv_nsec - a.tv_nsec)) / 1e3 / {steps}, acc);
    return 0;
}}
"""


def c_step_us(design, dt, name, work):
    files = export_controller(design, dt, work, name=name)
    p = name.replace("-", "_")
    main = work / f"{p}_bench.c"
    main.write_text(_MAIN.format(p=p, n=len(files["inputs"]), steps=C_STEPS))
    exe = work / f"{p}_bench"
    subprocess.run([shutil.which("cc"), "-std=c99", "-O2", "-o", str(exe),
                    str(main), str(files["source"]), str(files["generated"]),
                    "-lm"], check=True)
    out = subprocess.run([str(exe)], capture_output=True, text=True,
                         check=True).stdout.split()
    return float(out[0]), len(files["inputs"])


def python_step_us(design, dt):
    ctrl = design.controller(dt)
    refs = [s for s in ctrl.inputs if s.startswith("yd[")]
    meas = [s for s in ctrl.inputs if s not in refs]
    start = time.perf_counter()
    for i in range(PY_STEPS):
        v = 0.3 + 1e-3 * (i % 17)
        ctrl.step([v] * len(meas), [v] * len(refs))
    return (time.perf_counter() - start) / PY_STEPS * 1e6


def main():
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for name, dt in SCENARIOS.items():
            design = scenario(name).design
            c_us, n_in = c_step_us(design, dt, name, pathlib.Path(tmp))
            py_us = python_step_us(design, dt)
            rows.append(dict(scenario=name, dt=dt, inputs=n_in,
                             states=len(design.controller(dt).state_labels),
                             c_us_per_step=round(c_us, 3),
                             python_us_per_step=round(py_us, 1),
                             ratio=round(py_us / c_us, 1)))
    table = pd.DataFrame(rows)
    print(table.to_string(index=False))
    path = pathlib.Path(__file__).with_name("controller.csv")
    table.to_csv(path, index=False)
    print(f"wrote {path}")
    return table


if __name__ == "__main__":
    main()

"""The sampled controller as C: generated, compiled, stepped in the loop."""

import ctypes
import math
import subprocess
import warnings

import control as ct
import numpy as np
import pytest

import avscctl
from avscctl.export import UNBOUNDED, export_controller
from avscctl.scenarios import scenario
from avscctl.simulation import SampledBlock
from c_controller import CC, build

pytestmark = pytest.mark.skipif(CC is None, reason="no C compiler (cc) on "
                                "this machine to build the exported code")


def c_controller(lib, State, files, name, dt):
    """The C controller as a sampled block of a loop (its state in C)."""
    state = State()
    getattr(lib, f"{name}_init")(ctypes.byref(state))
    step = getattr(lib, f"{name}_step")
    n = len(files["inputs"])

    def sample(t, x, u, p):
        return [step(ctypes.byref(state), (ctypes.c_double * n)(*u))], []
    return SampledBlock(sample, dt=dt, inputs=files["inputs"],
                        outputs=["u"], name="controller")


@pytest.mark.parametrize("name, horizon", [("cstr-dsc", 10.0),
                                           ("shaft-dsc", 10.0),
                                           ("cstr-dsc-output", 10.0)])
@pytest.mark.slow
def test_the_c_controller_in_the_loop_gives_the_python_us(tmp_path, name,
                                                          horizon):
    # The C controller drives the plant over the scenario's whole run; at
    # every instant the Python controller, given the same measurements,
    # must give the same u (cstr-dsc-output: the observer inside, y alone
    # measured).
    dt = 1e-3
    sc = scenario(name).with_horizon(horizon)
    plant = sc.plant_factory(**sc.plant_params)
    ref = sc.reference_factory(**sc.reference_params)
    cname = name.replace("-", "_")
    design = sc.system.design        # (with its observer, if it has one)
    lib, State, files = build(design, dt, tmp_path, cname)
    block = c_controller(lib, State, files, cname, dt)
    signals = files["inputs"]
    loop = ct.interconnect(
        [ref, block, plant], outlist=["controller.u"] + [
            f"{plant.name if s in plant.output_labels else ref.name}.{s}"
            for s in signals], outputs=["u"] + signals, name="c-loop")
    X0 = np.zeros(loop.nstates)
    X0[[loop.state_index[f"{plant.name}_{s}"]
        for s in plant.state_labels]] = sc.x0
    T = np.arange(0, horizon + dt / 2, dt)          # the sample instants
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        resp = avscctl.simulate(loop, T, X0=X0, rtol=1e-8, atol=1e-10)
    got = resp.outputs[0]
    ctrl = design.controller(dt)
    measured = dict(zip(signals, resp.outputs[1:]))
    want = np.array([ctrl.step(
        {s: measured[s][k] for s in signals if not s.startswith("yd[")},
        {s: measured[s][k] for s in signals if s.startswith("yd[")})
        for k in range(T.size)])
    np.testing.assert_allclose(got, want, rtol=1e-9,
                               atol=1e-9 * np.max(np.abs(want)))
    # and it tracks: the loop runs on the C controller
    e = measured[signals[0]] if name.startswith("cstr") else None
    if e is not None:
        assert np.max(np.abs(e - measured["yd[0]"])[T > 5]) < 0.01


def test_the_header_names_the_signals_and_constants(tmp_path):
    files = export_controller(scenario("cstr-dsc").design, 0.002, tmp_path,
                              name="cstr-dsc")
    header = files["header"].read_text()
    assert "#define CSTR_DSC_DT 0.002" in header
    assert "inputs:  x[0], yd[0], yd[1], x[1]" in header
    assert "double cstr_dsc_step(cstr_dsc_state *s, const double *inputs)" \
        in header
    text = files["generated"].read_text() + files["source"].read_text()
    includes = set(line.split()[1] for line in text.splitlines()
                   if line.startswith("#include"))
    assert includes <= {"<math.h>", "<string.h>", "<stdlib.h>",
                        '"cstr_dsc_generated.h"',
                        '"cstr_dsc_controller.h"'}, includes


def test_avscctl_export_writes_the_files(tmp_path, capsys):
    from avscctl.cli import main
    assert main(["export", "cstr-dsc", "--dt", "0.001", "--out",
                 str(tmp_path)]) == 0
    assert (tmp_path / "cstr_dsc_controller.h").exists()
    assert "inputs x[0], yd[0], yd[1], x[1]" in capsys.readouterr().out
    assert main(["export", "cstr-dsc", "--dt", "0", "--out",
                 str(tmp_path / "no")]) == 2
    assert not (tmp_path / "no").exists()


def test_a_bad_sample_is_rejected_and_u_held(tmp_path):
    # the CSTR DSC stepped in C on fixed measurements: a NaN, an infinity
    # and a value far outside the design's compact set are rejected (state
    # kept, the last u returned, status and the input said); the samples
    # after them give what the controller gives without them
    dt = 1e-3
    design = scenario("cstr-dsc").design
    lib, State, files = build(design, dt, tmp_path, "cstr_dsc")
    step = lib.cstr_dsc_step
    names = files["inputs"]                     # x[0], yd[0], yd[1], x[1]
    good = {"x[0]": 0.3, "yd[0]": 0.45, "yd[1]": 0.01, "x[1]": 1.5}

    def run(samples):
        state = State()
        lib.cstr_dsc_init(ctypes.byref(state))
        us, flags = [], []
        for sample in samples:
            values = (ctypes.c_double * 4)(*[sample[n] for n in names])
            us.append(step(ctypes.byref(state), values))
            flags.append((state.status, state.bad_input))
        return us, flags, state

    bad = [dict(good, **{"x[1]": float("nan")}),
           dict(good, **{"x[0]": float("inf")}),
           dict(good, **{"x[1]": 1e20})]
    clean, _, _ = run([good] * 6)
    us, flags, state = run([good] * 3 + bad + [good] * 3)
    assert us[3:6] == [us[2]] * 3                      # u held
    assert flags[3:6] == [(1, 3), (1, 0), (2, 3)]      # why, and which
    assert flags[6] == (0, -1) and state.rejected == 3
    np.testing.assert_allclose(us[:3] + us[6:], clean, rtol=1e-15)
    # the ranges in the C file are the design's compact set
    lo, hi = files["ranges"][names.index("x[1]")]
    assert (lo, hi) == (-25.0, 30.0)                   # grid [0, 5], 10x
    # a bad sample before any good one returns u = 0 and sets nothing
    us, flags, state = run([bad[0], good])
    assert us[0] == 0.0 and flags[0] == (1, 3) and state.steps == 1
    assert us[1] == clean[0]


def test_the_step_counter_outlasts_two_to_the_32_samples(tmp_path):
    # (an int counter overflowed after 2^31 samples, 24.8 days at 1 kHz,
    # and at 2^32 ran the first sample's settling again)
    lib, State, files = build(scenario("cstr-dsc").design, 1e-3, tmp_path,
                              "cstr_dsc")
    step = lib.cstr_dsc_step
    values = (ctypes.c_double * 4)(0.3, 0.45, 0.01, 1.5)
    state = State()
    lib.cstr_dsc_init(ctypes.byref(state))
    step(ctypes.byref(state), values)
    step(ctypes.byref(state), values)
    saved = State.from_buffer_copy(state)
    third = step(ctypes.byref(state), values)       # the 3rd sample
    saved.steps = 2 ** 32 - 1                       # the same, much later
    later = step(ctypes.byref(saved), values)
    assert saved.steps == 2 ** 32 and saved.started == 1
    assert saved.t == pytest.approx((2 ** 32 - 1) * 1e-3)
    # (the law does not read t: the same step, not the first one's again)
    assert later == third


# --- the contract after a reset, and a counter past 2^32 (issue 22) -------

NAMES = ["x[0]", "yd[0]", "yd[1]", "x[1]"]


def good_sample(k):
    # a moving operating point inside the design's ranges
    return {"x[0]": 0.3 + 0.1 * math.sin(0.01 * k),
            "x[1]": 1.5 + 0.2 * math.cos(0.013 * k),
            "yd[0]": 0.4472 + 0.1 * math.sin(0.0005 * k),
            "yd[1]": 0.05 * math.cos(0.0005 * k)}


BAD = [{"x[1]": float("nan")}, {"x[0]": float("inf")},
       {"yd[0]": float("-inf")}, {"x[1]": 1e300}, {"x[0]": -1e20},
       {"yd[1]": 2 * UNBOUNDED}]

FIELDS = ("t", "steps", "started", "status", "bad_input", "rejected")


def snapshot(state):
    return (list(state.x), list(state.last),
            tuple(getattr(state, f) for f in FIELDS))


@pytest.fixture(scope="module")
def cstr_c(tmp_path_factory):
    out = tmp_path_factory.mktemp("cstr_c")
    lib, State, files = build(scenario("cstr-dsc").design, 1e-3, out,
                              "cstr_dsc")
    assert files["inputs"] == NAMES
    return lib, State, files, out


def stepper(lib, State):
    def run(state, samples):
        us, flags = [], []
        for sample in samples:
            values = (ctypes.c_double * 4)(*[sample[n] for n in NAMES])
            us.append(lib.cstr_dsc_step(ctypes.byref(state), values))
            flags.append((state.status, state.bad_input))
        return us, flags
    return run


def fresh(State, lib):
    state = State()
    lib.cstr_dsc_init(ctypes.byref(state))
    return state


def test_init_after_bad_samples_and_many_steps_gives_the_fresh_sequence(
        cstr_c):
    lib, State, files, _ = cstr_c
    run = stepper(lib, State)
    # what a fresh controller gives: a rejected sample first (u = 0, as
    # before any accepted one), then 40 good ones
    sequence = [dict(good_sample(0), **BAD[0])] + [good_sample(k)
                                                   for k in range(40)]
    want_state = fresh(State, lib)
    initial = snapshot(want_state)
    want_us, want_flags = run(want_state, sequence)
    assert want_us[0] == 0.0 and want_flags[0] == (1, 3)
    # a controller that ran 3000 samples with every kind of bad one among
    # them, and a rejected one last (status, bad_input, last u all set)
    used = fresh(State, lib)
    samples = []
    for k in range(3000):
        samples.append(good_sample(k))
        if k % 100 == 50:
            samples.append(dict(good_sample(k), **BAD[(k // 100) % 6]))
    samples.append(dict(good_sample(0), **BAD[3]))
    us, flags = run(used, samples)
    assert used.steps == 3000 and used.rejected == 31
    assert flags[-1] == (2, 3) and used.started == 1 and us[-1] != 0.0
    lib.cstr_dsc_init(ctypes.byref(used))
    assert snapshot(used) == initial            # every field, exactly
    again_us, again_flags = run(used, sequence)
    assert again_us == want_us and again_flags == want_flags
    assert snapshot(used) == snapshot(want_state)


def test_two_controllers_in_one_program_share_no_state(cstr_c):
    # the generated code keeps nothing outside the state struct: stepping
    # another controller (on other samples, with bad ones) in between
    # changes nothing of the first one's sequence
    lib, State, files, _ = cstr_c
    run = stepper(lib, State)
    samples = [good_sample(k) for k in range(30)]
    alone, _ = run(fresh(State, lib), samples)
    ctrl = scenario("cstr-dsc").design.controller(1e-3)
    python = [ctrl.step({n: s[n] for n in ("x[0]", "x[1]")},
                        {n: s[n] for n in ("yd[0]", "yd[1]")})
              for s in samples]
    np.testing.assert_allclose(alone, python, rtol=1e-12, atol=1e-12)
    a, b = fresh(State, lib), fresh(State, lib)
    mixed = []
    for k, sample in enumerate(samples):
        mixed += run(a, [sample])[0]
        run(b, [good_sample(1000 + 7 * k), dict(good_sample(k), **BAD[k % 6])])
    assert mixed == alone


@pytest.mark.parametrize("start", [2 ** 31 - 3, 2 ** 32 - 3, 2 ** 64 - 3],
                         ids=["2^31", "2^32", "2^64"])
def test_the_counter_crosses_two_to_the_31_32_and_64_without_settling_again(
        cstr_c, start):
    # 8 samples from a fresh controller; then the same 3 first samples, the
    # counter set so that samples 3..7 count start .. start + 4 (across the
    # boundary): the same u, and never the first sample's settling again
    # (an int or 32-bit counter settled, or overflowed, at the boundary)
    lib, State, files, _ = cstr_c
    run = stepper(lib, State)
    samples = [good_sample(100 * k) for k in range(8)]
    want, _ = run(fresh(State, lib), samples)
    state = fresh(State, lib)
    run(state, samples[:3])
    state.steps = start
    times = []
    us = []
    for sample in samples[3:]:
        us += run(state, [sample])[0]
        times.append(state.t)
        assert state.started == 1 and state.status == 0
    assert us == want[3:]
    assert state.steps == (start + 5) % 2 ** 64
    if start < 2 ** 63:
        # t of each accepted sample: its count times DT, no wrap
        assert times == [(start + i) * 1e-3 for i in range(5)]
    # the settling would have shown: the same state with the flag cleared
    # gives another u at the boundary sample
    state = fresh(State, lib)
    run(state, samples[:3])
    state.started = 0
    assert run(state, [samples[3]])[0][0] != want[3]


DRIVER = r"""
/* The contract of the exported controller, tested from C. */
#include <math.h>
#include <stdio.h>
#include <string.h>
#include "cstr_dsc_controller.h"

#define N 50

static int failures = 0;
#define CHECK(cond) do { if (!(cond)) { \
    printf("FAIL line %d: %s\n", __LINE__, #cond); failures++; } } while (0)

static void good(int k, double *in)
{
    in[0] = 0.3 + 0.1 * sin(0.01 * k);          /* x[0] */
    in[1] = 0.4472 + 0.1 * sin(0.0005 * k);     /* yd[0] */
    in[2] = 0.05 * cos(0.0005 * k);             /* yd[1] */
    in[3] = 1.5 + 0.2 * cos(0.013 * k);         /* x[1] */
}

int main(void)
{
    cstr_dsc_state s, kept;
    double in[CSTR_DSC_NIN], fresh[N], u;
    const double bad[] = {NAN, INFINITY, -INFINITY, 1e300, -1e20};
    int k, b, i;

    cstr_dsc_init(&s);
    for (k = 0; k < N; ++k) {
        good(k, in);
        fresh[k] = cstr_dsc_step(&s, in);
        CHECK(s.status == CSTR_DSC_OK && s.bad_input == -1);
        printf("%.17g\n", fresh[k]);
    }
    /* each bad value in each input: rejected, the state kept, u held */
    for (i = 0; i < CSTR_DSC_NIN; ++i) {
        for (b = 0; b < 5; ++b) {
            good(N, in);
            in[i] = bad[b];
            kept = s;
            u = cstr_dsc_step(&s, in);
            CHECK(u == fresh[N - 1]);
            CHECK(s.status == (isfinite(bad[b]) ? CSTR_DSC_OUT_OF_RANGE
                                                : CSTR_DSC_NOT_FINITE));
            CHECK(s.bad_input == i);
            CHECK(memcmp(s.x, kept.x, sizeof s.x) == 0);
            CHECK(memcmp(s.last, kept.last, sizeof s.last) == 0);
            CHECK(s.steps == kept.steps && s.t == kept.t);
        }
    }
    CHECK(s.rejected == 5 * CSTR_DSC_NIN);
    /* the ends of each range are accepted, the next double beyond not */
    for (i = 0; i < CSTR_DSC_NIN; ++i) {
        for (b = 0; b < 2; ++b) {
            double end = b ? cstr_dsc_high[i] : cstr_dsc_low[i];
            good(N, in);
            in[i] = end;
            kept = s;
            cstr_dsc_step(&kept, in);
            CHECK(kept.status == CSTR_DSC_OK && kept.steps == s.steps + 1);
            in[i] = nextafter(end, b ? INFINITY : -INFINITY);
            kept = s;
            cstr_dsc_step(&kept, in);
            CHECK(kept.status == CSTR_DSC_OUT_OF_RANGE
                  && kept.bad_input == i && kept.steps == s.steps);
        }
    }
    /* reset: a bad sample first returns 0 as before any accepted one,
     * then exactly the fresh sequence */
    cstr_dsc_init(&s);
    good(0, in);
    in[3] = NAN;
    CHECK(cstr_dsc_step(&s, in) == 0.0 && s.rejected == 1);
    cstr_dsc_init(&s);
    CHECK(s.steps == 0 && s.started == 0 && s.rejected == 0);
    CHECK(s.status == CSTR_DSC_OK && s.bad_input == -1 && s.t == 0.0);
    for (k = 0; k < N; ++k) {
        good(k, in);
        CHECK(cstr_dsc_step(&s, in) == fresh[k]);
    }
    /* the counter past 2^32 (and its unsigned wrap at 2^64): the samples
     * after the 3rd give the fresh u, and the settling never runs again */
    cstr_dsc_init(&s);
    for (k = 0; k < 3; ++k) { good(k, in); cstr_dsc_step(&s, in); }
    s.steps = 4294967296ULL - 2;                /* 2^32 - 2 */
    for (k = 3; k < 8; ++k) {
        good(k, in);
        CHECK(cstr_dsc_step(&s, in) == fresh[k]);
    }
    CHECK(s.steps == 4294967296ULL + 3);
    CHECK(s.t == (double)(4294967296ULL + 2) * CSTR_DSC_DT);
    s.steps = 18446744073709551615ULL;          /* 2^64 - 1 */
    for (k = 8; k < 12; ++k) {
        good(k, in);
        CHECK(cstr_dsc_step(&s, in) == fresh[k]);
    }
    CHECK(s.started == 1);
    printf("failures %d\n", failures);
    return failures != 0;
}
"""


def test_the_contract_holds_in_a_c_program(cstr_c):
    # a C program using the header as a user would, built with the
    # undefined-behaviour sanitizer (a signed counter's overflow, an
    # out-of-bounds index would stop it); its u are the Python controller's
    lib, State, files, out = cstr_c
    driver = out / "contract.c"
    driver.write_text(DRIVER)
    exe = out / "contract"
    sanitize = ["-fsanitize=undefined", "-fno-sanitize-recover=all"]
    probe = subprocess.run([CC, *sanitize, "-x", "c", "-o",
                            str(out / "probe"), "-"],
                           input="int main(void) { return 0; }\n",
                           capture_output=True, text=True)
    if probe.returncode != 0:                  # no libubsan: build without
        sanitize = []
    base = ["-std=c99", "-Wall", "-Werror", "-O1", *sanitize]
    objects = []
    # the driver and the wrapper pedantic C99; CasADi's code as exported
    for src, extra in ((driver, ["-pedantic", "-Wextra"]),
                       (files["source"], ["-pedantic", "-Wextra"]),
                       (files["generated"], [])):
        obj = out / f"{src.stem}.o"
        done = subprocess.run([CC, *base, *extra, "-I", str(out), "-c",
                               "-o", str(obj), str(src)],
                              capture_output=True, text=True)
        assert done.returncode == 0, done.stderr
        objects.append(str(obj))
    done = subprocess.run([CC, *sanitize, "-o", str(exe), *objects, "-lm"],
                          capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    ran = subprocess.run([str(exe)], capture_output=True, text=True,
                         timeout=30)
    lines = ran.stdout.splitlines()
    assert ran.returncode == 0 and lines[-1] == "failures 0", \
        ran.stdout + ran.stderr
    assert "runtime error" not in ran.stderr, ran.stderr
    got = [float(v) for v in lines[:50]]
    ctrl = scenario("cstr-dsc").design.controller(1e-3)
    want = []
    for k in range(50):
        sample = good_sample(k)
        want.append(ctrl.step({n: sample[n] for n in ("x[0]", "x[1]")},
                              {n: sample[n] for n in ("yd[0]", "yd[1]")}))
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12)

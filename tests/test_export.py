"""The sampled controller as C: generated, compiled, stepped in the loop."""

import ctypes
import shutil
import subprocess
import warnings

import control as ct
import numpy as np
import pytest

import avscctl
from avscctl.export import export_controller
from avscctl.scenarios import scenario
from avscctl.simulation import SampledBlock

CC = shutil.which("cc") or shutil.which("gcc")
pytestmark = pytest.mark.skipif(CC is None, reason="no C compiler (cc) on "
                                "this machine to build the exported code")


def build(design, dt, out, name):
    """Export, compile with the system compiler, load with ctypes."""
    files = export_controller(design, dt, out, name=name)
    lib_path = out / f"lib{name}.so"
    done = subprocess.run(
        [CC, "-std=c99", "-O2", "-Wall", "-Werror", "-shared", "-fPIC",
         "-o", str(lib_path), str(files["source"]), str(files["generated"]),
         "-lm"], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    lib = ctypes.CDLL(str(lib_path))
    nx = max(len(design.controller(dt).state_labels), 1)

    class State(ctypes.Structure):
        _fields_ = [("x", ctypes.c_double * nx),
                    ("last", ctypes.c_double * len(files["outputs"])),
                    ("t", ctypes.c_double), ("steps", ctypes.c_ulonglong),
                    ("started", ctypes.c_int), ("status", ctypes.c_int),
                    ("bad_input", ctypes.c_int),
                    ("rejected", ctypes.c_ulonglong)]
    getattr(lib, f"{name}_step").restype = ctypes.c_double
    return lib, State, files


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


@pytest.mark.parametrize("name, horizon", [("cstr-dsc", 50.0),
                                           ("shaft-dsc", 10.0)])
def test_the_c_controller_in_the_loop_gives_the_python_us(tmp_path, name,
                                                          horizon):
    # The C controller drives the plant over the scenario's whole run; at
    # every instant the Python controller, given the same measurements,
    # must give the same u.
    dt = 1e-3
    sc = scenario(name).with_horizon(horizon)
    plant = sc.plant_factory(**sc.plant_params)
    ref = sc.reference_factory(**sc.reference_params)
    cname = name.replace("-", "_")
    lib, State, files = build(sc.design, dt, tmp_path, cname)
    block = c_controller(lib, State, files, cname, dt)
    signals = files["inputs"]
    loop = ct.interconnect(
        [ref, block, plant], outlist=["controller.u"] + [
            f"{plant.name if s.startswith('x[') else ref.name}.{s}"
            for s in signals], outputs=["u"] + signals, name="c-loop")
    X0 = np.zeros(loop.nstates)
    X0[[loop.state_index[f"{plant.name}_{s}"]
        for s in plant.state_labels]] = sc.x0
    T = np.arange(0, horizon + dt / 2, dt)          # the sample instants
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        resp = avscctl.simulate(loop, T, X0=X0, rtol=1e-8, atol=1e-10)
    got = resp.outputs[0]
    ctrl = sc.design.controller(dt)
    measured = dict(zip(signals, resp.outputs[1:]))
    want = np.array([ctrl.step(
        {s: measured[s][k] for s in signals if not s.startswith("yd[")},
        {s: measured[s][k] for s in signals if s.startswith("yd[")})
        for k in range(T.size)])
    np.testing.assert_allclose(got, want, rtol=1e-9,
                               atol=1e-9 * np.max(np.abs(want)))
    # and it tracks: the loop runs on the C controller
    e = measured[signals[0]] if name == "cstr-dsc" else None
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

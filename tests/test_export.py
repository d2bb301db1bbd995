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
                    ("t", ctypes.c_double), ("steps", ctypes.c_int)]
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

"""A design written out as an experiment file, and ``avscctl design``."""

import textwrap

import pytest

from avscctl.cli import main
from avscctl.config import load_experiment
from avscctl.controllers import decoupled, dsc
from avscctl.design_file import design_source, read_system
from avscctl.rbf import RBFNetwork

PLANT = '''
from avscctl.plants import pure_feedback


def plant(a=0.2):
    return pure_feedback([lambda xb, x2, p: p["a"] * xb[0] + x2 + x2 ** 3 / 5,
                          lambda xb, u: xb[0] * xb[1] + u + u ** 3 / 7],
                         params={"a": a})
'''

EXPERIMENT = '''
name = "mine"
x0 = [0.0, 0.0]
horizon = 4.0
transient = 2.0
[plant]
factory = "mine.py:plant"
a = 0.3
[reference]
factory = "sinusoid"
amplitude = 0.5
frequency = 1.0
order = 1
'''


def _rebuilt(design):
    space = {}
    exec(design_source(design, comment="why\nand why"), space)
    return space["design"]()


def test_the_source_rebuilds_the_design_exactly():
    grid = RBFNetwork.grid([-1.5, -1.0], [1.5, 2.0], [5, 4], [1.0, 0.7])
    odd = RBFNetwork([[0.1, 0.2], [0.3, -0.4]], 0.5)     # not a grid
    d = dsc([grid, odd], k=[1 / 3, 2.5], gamma=[0.1, 0.2], sigma=0.05,
            delta=[0.05, 1e-7], tau=0.0123, psi0=[0.0, 0.25],
            integral_gain=0.7, epsilon=0.02, beta_form="norm",
            smooth="tanh", signs=[1, -1],
            nn_inputs=[["x[0]", "yd[1]"], ["x[0]", "x[1]"]])
    assert _rebuilt(d) == d
    b = decoupled([grid, RBFNetwork.grid([-2] * 4, [2] * 4, 2, 1.5)],
                  k=3.0, gamma=0.5, sigma=0.05, delta=0.05)
    assert _rebuilt(b) == b
    with pytest.raises(TypeError, match="must be an AVSCDesign"):
        design_source(object())


def test_design_writes_an_experiment_that_runs(tmp_path, capsys):
    (tmp_path / "mine.py").write_text(textwrap.dedent(PLANT))
    src = tmp_path / "mine.toml"
    src.write_text(EXPERIMENT)
    system = read_system(src)
    assert system["x0"] == (0.0, 0.0) and system["horizon"] == 4.0
    assert system["plant"].params["plant_a"] == 0.3
    out = tmp_path / "elsewhere" / "mine_dsc.toml"
    assert main(["design", str(src), "--kind", "dsc", "--out",
                 str(out)]) == 0
    printed = capsys.readouterr().out
    assert "Lambda_1" in printed and "checks:" in printed
    module = out.with_name("mine_dsc_design.py")
    assert out.exists() and module.exists()
    # the reference the rule suggests: the file's, started at the rest
    assert "def reference():" in module.read_text()
    assert "amplitude=0.5" in module.read_text()
    # the plant factory is found from the new folder; the run holds
    sc = load_experiment(out)
    assert sc.design.kind == "dsc" and sc.plant_params == {"a": 0.3}
    assert main(["run", str(out), "--out", str(tmp_path / "run")]) == 0
    assert "max_abs_error" in capsys.readouterr().out


@pytest.mark.parametrize("text, message", [
    ('scenario = "cstr-dsc"\n', "defines its system"),
    ('[plant]\nfactory = "nowhere.py:plant"\n[reference]\n'
     'factory = "sinusoid"\n', "plant.factory 'nowhere.py:plant'"),
])
def test_design_needs_a_file_that_defines_its_system(tmp_path, capsys, text,
                                                     message):
    src = tmp_path / "bad.toml"
    src.write_text(text)
    assert main(["design", str(src)]) == 2
    assert message in capsys.readouterr().err

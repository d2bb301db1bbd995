"""Fuzzing the TOML and command-line parsers: random and malformed input
gives a clean one-line error (status 2) or a normal run -- never a
traceback, never output files from a run that failed."""

import contextlib
import io
import string

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from avscctl.cli import main
from avscctl.config import ConfigError, experiment_keys, load_experiment
from avscctl.scenarios import scenario
from avscctl.sweep import load_sweep

FUZZ = settings(max_examples=60, deadline=None, derandomize=True,
                suppress_health_check=[HealthCheck.function_scoped_fixture])

# A short valid experiment; mutations never add digits, so a mutated file
# cannot ask for a long horizon (deleting a digit of "0.2" or "51" makes it
# invalid TOML or a value the checks refuse).
EXPERIMENT = """scenario = "cstr-dsc"
horizon = 0.2
transient = 0.1
n_points = 51
x0 = [0.3, 1.5]
[design]
k = [2.0, 2.0]
smooth = "tanh"
[design.networks.0]
width = 0.5
[reference]
amplitude = 0.1
"""

SWEEP = EXPERIMENT + """[sweep]
metrics = ["max_abs_error"]
[sweep.monte_carlo]
runs = 2
seed = 1
vary."plant.Da" = {distribution = "uniform", relative = 0.3}
"""

_ALPHABET = string.ascii_letters + "[]{}=\"'.,_-# \n\t\\" + "\u00e9\u2028\x00"


@st.composite
def mutated(draw, text):
    """`text` with a few characters deleted, replaced or inserted."""
    chars = list(text)
    for _ in range(draw(st.integers(1, 4))):
        i = draw(st.integers(0, len(chars) - 1))
        op = draw(st.sampled_from(["delete", "replace", "insert"]))
        c = draw(st.sampled_from(_ALPHABET))
        if op == "delete":
            del chars[i]
        elif op == "replace":
            chars[i] = c
        else:
            chars.insert(i, c)
    return "".join(chars)


def _cli(argv):
    """Run the command in this process; return (status, stderr lines)."""
    err = io.StringIO()
    with contextlib.redirect_stderr(err), \
            contextlib.redirect_stdout(io.StringIO()):
        try:
            status = main(argv)
        except SystemExit as exit_:             # argparse on bad usage
            status = exit_.code
    return status, err.getvalue().strip().splitlines()


def _check_clean(status, lines, out):
    assert status in (0, 1, 2), status
    if status:
        assert len(lines) == 1 and lines[0].startswith("avscctl: error: ")
        assert not out.exists() or not any(out.iterdir())


@FUZZ
@given(text=st.one_of(mutated(EXPERIMENT), st.text(max_size=200)))
@pytest.mark.slow
def test_fuzzed_experiment_files_fail_cleanly(tmp_path, text):
    path = tmp_path / "exp.toml"
    path.write_text(text, encoding="utf-8", errors="surrogatepass")
    out = tmp_path / "out"
    status, lines = _cli(["run", str(path), "--out", str(out)])
    _check_clean(status, lines, out)
    if status == 0:                  # a mutation that is still valid runs
        load_experiment(path)
    else:
        with pytest.raises(ConfigError):
            load_experiment(path)
    for f in tmp_path.iterdir():
        if f.is_dir():
            for g in f.iterdir():
                g.unlink()
            f.rmdir()


@FUZZ
@given(text=mutated(SWEEP), data=st.binary(max_size=64))
def test_fuzzed_sweep_files_fail_cleanly_or_load(tmp_path, text, data):
    for content in (text.encode("utf-8", "surrogatepass"), data):
        path = tmp_path / "sweep.toml"
        path.write_bytes(content)
        try:
            load_sweep(path)
        except ConfigError as err:
            assert str(err).startswith(str(path))
            assert "\n" not in str(err)


_KEYS = [k for k in experiment_keys(scenario("cstr-dsc"))
         if k not in ("horizon", "transient", "n_points")]
_VALUES = st.one_of(
    st.sampled_from(["-1", "0", "nan", "inf", "1e400", "[]", "[1, 2, 3]",
                     '"x"', "{a = 1}", "[[1]]", "true", "", "[", "1.5"]),
    st.text(alphabet=_ALPHABET + "0123456789", max_size=12))


@FUZZ
@given(key=st.one_of(st.sampled_from(_KEYS), st.text(max_size=15)),
       value=_VALUES)
@pytest.mark.slow
def test_fuzzed_set_assignments_fail_cleanly(tmp_path, key, value):
    out = tmp_path / "out"
    if key in ("horizon", "transient", "n_points"):
        key = "design." + key          # keep the run short
    status, lines = _cli(["run", "cstr-dsc", "--set", "horizon=0.2",
                          "--set", f"{key}={value}", "--out", str(out)])
    _check_clean(status, lines, out)
    if out.exists():
        for g in out.iterdir():
            g.unlink()
        out.rmdir()


@FUZZ
@given(argv=st.lists(st.one_of(
    st.sampled_from(["list", "sweep", "--workers", "-1", "0", "--out",
                     "--scheduler", "--set", "--horizon", "x=1", "--help",
                     "-h", "linearize"]),
    st.text(max_size=10)), max_size=5))
def test_fuzzed_command_lines_fail_cleanly(tmp_path, argv, monkeypatch):
    monkeypatch.chdir(tmp_path)
    # commands that would start real work are kept out of reach: a random
    # word never names a scenario or an existing file here
    status, lines = _cli(argv)
    assert status in (0, 1, 2)
    if status:
        assert len(lines) == 1 and "avscctl: error: " in lines[0]

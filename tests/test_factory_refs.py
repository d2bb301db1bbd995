"""Factories named by strings (avscctl.factory_refs)."""

import contextlib
import os
import sys
import time

import pytest

from avscctl.factory_refs import FactoryError, resolve


@pytest.fixture
def helper_name(tmp_path):
    # a helper module name no other test imports; forgotten afterwards
    name = f"issue21_helper_{tmp_path.name.replace('-', '_')}"
    yield name
    sys.modules.pop(name, None)


def test_a_factory_file_imports_a_module_beside_it(tmp_path, helper_name):
    (tmp_path / f"{helper_name}.py").write_text("GAIN = 2.5\n")
    (tmp_path / "plant.py").write_text(
        f"import {helper_name} as helper\n\n\n"
        "def gain():\n    return helper.GAIN\n")
    path_before = list(sys.path)
    factory = resolve(f"{tmp_path / 'plant.py'}:gain", {}, "plant")
    assert factory() == 2.5
    # the folder was on sys.path while the file loaded, and is no longer
    assert sys.path == path_before
    assert sys.modules[helper_name].__file__ == str(
        tmp_path / f"{helper_name}.py")


def test_a_failed_import_beside_the_file_is_named_and_sys_path_restored(
        tmp_path, helper_name):
    (tmp_path / "plant.py").write_text(f"import {helper_name}\n")
    path_before = list(sys.path)
    with pytest.raises(FactoryError, match=f"plant .*plant.py:gain.*: "
                       f"importing .*plant.py failed: ModuleNotFoundError: "
                       f"No module named '{helper_name}'"):
        resolve(f"{tmp_path / 'plant.py'}:gain", {}, "plant")
    assert sys.path == path_before


def test_a_file_that_changes_sys_path_keeps_its_own_entries(tmp_path):
    extra = str(tmp_path / "lib")
    (tmp_path / "plant.py").write_text(
        f"import sys\nsys.path.append({extra!r})\n\n\n"
        "def gain():\n    return 1.0\n")
    path_before = list(sys.path)
    try:
        resolve(f"{tmp_path / 'plant.py'}:gain", {}, "plant")
        # only the folder avscctl put first is removed
        assert sys.path == path_before + [extra]
    finally:
        sys.path[:] = path_before


UNSAFE = '''
name = "unsafe"
x0 = [0.0, 0.0]
horizon = 1.0
[plant]
factory = "{factory}"
command = "touch ran"
[reference]
factory = "sinusoid"
[design]
factory = "avscctl.plants:cstr"
'''


@pytest.mark.parametrize("factory", ["os:system", "subprocess:getoutput",
                                     "builtins:input", "sys:exit"])
def test_a_data_file_cannot_name_any_module(tmp_path, monkeypatch, factory):
    from avscctl.config import ConfigError, load_experiment
    monkeypatch.chdir(tmp_path)
    path = tmp_path / "unsafe.toml"
    path.write_text(UNSAFE.format(factory=factory))
    with pytest.raises(ConfigError, match=r"AVSCCTL_FACTORY_MODULES="):
        load_experiment(path)
    assert not (tmp_path / "ran").exists()          # nothing ran


def test_modules_allowed_by_the_environment(tmp_path, monkeypatch):
    from avscctl.config import ConfigError, load_experiment
    from avscctl.factory_refs import check_allowed
    check_allowed("avscctl.plants:cstr")      # built in
    check_allowed("mine.py:plant")            # a file
    with pytest.raises(ValueError, match="'lab.plants' is none"):
        check_allowed("lab.plants:pendulum")
    monkeypatch.setenv("AVSCCTL_FACTORY_MODULES", "lab, math")
    check_allowed("lab.plants:pendulum")      # submodule
    with pytest.raises(ValueError):
        check_allowed("laboratory:pendulum")  # not lab.*
    path = tmp_path / "math.toml"
    path.write_text(UNSAFE.format(factory="math:sqrt"))
    with pytest.raises(ConfigError) as info:
        load_experiment(path)                    # allowed: fails later
    assert "AVSCCTL_FACTORY_MODULES" not in str(info.value)


# --- hostile experiment files, through every entry point (issue 22) -------

SYSTEM = '''
name = "hostile"
x0 = [0.3, 1.5]
horizon = 1.0
[plant]
factory = "{plant}"
{command}
[reference]
factory = "sinusoid"
[design]
factory = "{design}"
'''

# the tables each command needs beside the system, so that the same file
# with trusted factories is a valid one (test_trusted_files_of_...)
TABLES = {
    "sweep": '''
[sweep]
metrics = ["max_abs_error"]
[sweep.grid]
"design.k" = [1.0, 2.0]
''',
    "tune": '''
[tune]
objectives = ["max_abs_error", "control_energy"]
trials = 2
seed = 1
[tune.settings]
"design.k" = {low = 0.5, high = 8.0}
'''}

# trusted factories: built-ins, and a file.py the experiment file names
TRUSTED = dict(plant="cstr", design="design.py:design")
HOSTILE = dict(plant="os:system", design="sys:exit")
DESIGN_PY = '''
def design():
    from avscctl.scenarios import scenario
    return scenario("cstr-dsc").design
'''


def _system(tmp_path, command, hostile):
    """An experiment file for `command` whose factories in `hostile` are
    the hostile ones; os:system gets a command that writes a marker."""
    marker = tmp_path / "MARKER"
    (tmp_path / "design.py").write_text(DESIGN_PY)
    names = {k: HOSTILE[k] if k in hostile else TRUSTED[k]
             for k in ("plant", "design")}
    text = SYSTEM.format(
        command=f'command = "touch {marker}"' if "plant" in hostile
        else "", **names) + TABLES.get(command, "")
    path = tmp_path / "hostile.toml"
    path.write_text(text)
    return path, marker


@pytest.fixture(scope="module")
def dask_scheduler():
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1,
                                  processes=True,
                                  dashboard_address=None) as cluster:
        yield cluster.scheduler_address


ENTRY_POINTS = {
    "run": lambda f, out, dask: ["run", f, "--out", out],
    "linearize": lambda f, out, dask: ["linearize", f, "--out", out],
    "export": lambda f, out, dask: ["export", f, "--dt", "0.001", "--out",
                                    out],
    "design": lambda f, out, dask: ["design", f, "--out", f"{out}.toml"],
    "sweep-pool": lambda f, out, dask: ["sweep", f, "--workers", "2",
                                        "--out", out],
    "sweep-dask": lambda f, out, dask: ["sweep", f, "--scheduler", dask,
                                        "--out", out],
    "tune-pool": lambda f, out, dask: ["tune", f, "--workers", "2", "--out",
                                       out],
    "tune-dask": lambda f, out, dask: ["tune", f, "--scheduler", dask,
                                       "--out", out],
}
HOSTILITIES = [("plant", "design"), ("plant",), ("design",)]


def _cases():
    for entry in ENTRY_POINTS:
        for hostile in HOSTILITIES:
            # `avscctl design` replaces the file's [design] unread
            if not (entry == "design" and hostile == ("design",)):
                yield pytest.param(entry, hostile,
                                   id=f"{entry}-{'+'.join(hostile)}")


def _files(root):
    return sorted(str(p.relative_to(root)) for p in root.rglob("*"))


@pytest.mark.parametrize("entry, hostile", list(_cases()))
@pytest.mark.slow
def test_a_hostile_file_is_refused_before_any_side_effect(
        tmp_path, monkeypatch, capsys, request, entry, hostile):
    from avscctl.cli import main
    from avscctl.factory_refs import ALLOW_ENV
    monkeypatch.delenv(ALLOW_ENV, raising=False)
    monkeypatch.chdir(tmp_path)                  # default outputs land here
    dask = request.getfixturevalue("dask_scheduler") \
        if entry.endswith("-dask") else None
    path, marker = _system(tmp_path, entry.partition("-")[0], hostile)
    before = _files(tmp_path)
    argv = ENTRY_POINTS[entry](str(path), str(tmp_path / "out"), dask)
    raised = None
    try:
        status = main(argv)
    except SystemExit as exc:                    # design.factory sys:exit
        status, raised = None, f"SystemExit({exc.code})"
    except Exception as exc:                     # what os:system returned
        status, raised = None, f"{type(exc).__name__}: {exc}"
    out, err = capsys.readouterr()
    assert not marker.exists(), "plant.factory os:system ran its command"
    assert raised is None, f"a factory of the file ran: {raised}"
    assert status == 2, err
    assert out == ""
    # one line, naming the file, the key and how to allow the module
    key, module = ("plant.factory", "os") if "plant" in hostile else \
        ("design.factory", "sys")
    assert err.endswith("\n") and err.count("\n") == 1, err
    assert err.startswith(f"avscctl: error: {path}: {key}: "), err
    assert f"run with {ALLOW_ENV}={module})" in err, err
    # nothing was written
    assert _files(tmp_path) == before


@pytest.mark.parametrize("command", ["run", "sweep", "tune", "design"])
def test_trusted_files_of_the_hostile_tests_load(tmp_path, monkeypatch,
                                                 command):
    # the files above, with trusted factories, are valid files for their
    # command: what refuses them is the factory alone
    from avscctl.config import load_experiment
    from avscctl.design_file import read_system
    from avscctl.sweep import load_sweep
    from avscctl.tune import load_tune
    monkeypatch.chdir(tmp_path)
    path, _ = _system(tmp_path, command, ())
    load = dict(run=load_experiment, sweep=load_sweep, tune=load_tune,
                design=read_system)[command]
    assert load(path) is not None


def test_the_hostile_factories_would_run_if_allowed(tmp_path, monkeypatch):
    # the marker and the exit are what the tests above would see, were the
    # modules not refused
    from avscctl.config import load_experiment
    from avscctl.factory_refs import ALLOW_ENV
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv(ALLOW_ENV, "os")
    path, marker = _system(tmp_path, "run", ("plant",))
    # (os.system returns an int, not a plant: what fails after it is
    # beside the point here)
    with contextlib.suppress(Exception):
        load_experiment(path)
    assert marker.exists()
    monkeypatch.setenv(ALLOW_ENV, "sys")
    path, _ = _system(tmp_path, "run", ("design",))
    with pytest.raises(SystemExit):
        load_experiment(path)


# --- references inside references (issue 31, item 3) ----------------------

# an allowed factory of avscctl that resolves a reference it is given: the
# one check must hold there too (`this` prints when imported)
NESTED = {
    "kind_of": '[plant]\nfactory = "avscctl.controllers.kinds:kind_of"\n'
               'value = "this:s"\n',
    "resolve": '[plant]\nfactory = "avscctl.factory_refs:resolve"\n'
               'ref = "this:s"\nwhat = "plant"\nregistry = [1]\n',
}
NESTED_SYSTEM = '''
name = "nested"
x0 = [0.3, 1.5]
horizon = 1.0
{plant}
[reference]
factory = "sinusoid"
[design]
factory = "design.py:design"
'''


def _nested(tmp_path, command, via):
    (tmp_path / "design.py").write_text(DESIGN_PY)
    path = tmp_path / "nested.toml"
    path.write_text(NESTED_SYSTEM.format(plant=NESTED[via])
                    + TABLES.get(command, ""))
    return path


@pytest.mark.parametrize("via", sorted(NESTED))
@pytest.mark.parametrize("entry", sorted(ENTRY_POINTS))
def test_a_reference_given_to_an_allowed_factory_is_checked(
        tmp_path, monkeypatch, capsys, request, entry, via):
    from avscctl.cli import main
    from avscctl.factory_refs import ALLOW_ENV
    monkeypatch.delenv(ALLOW_ENV, raising=False)
    monkeypatch.chdir(tmp_path)
    sys.modules.pop("this", None)
    dask = request.getfixturevalue("dask_scheduler") \
        if entry.endswith("-dask") else None
    path = _nested(tmp_path, entry.partition("-")[0], via)
    before = _files(tmp_path)
    started = time.perf_counter()
    status = main(ENTRY_POINTS[entry](str(path), str(tmp_path / "out"),
                                      dask))
    seconds = time.perf_counter() - started
    out, err = capsys.readouterr()
    assert "this" not in sys.modules
    assert out == ""                          # the Zen of Python: not printed
    assert status == 2, err
    assert err.count("\n") == 1 and err.startswith(
        f"avscctl: error: {path}: plant."), err
    assert "'this' is none of these" in err
    assert f"run with {ALLOW_ENV}=this)" in err
    assert _files(tmp_path) == before
    assert seconds < 20, seconds


@pytest.mark.slow
def test_the_nested_reference_in_a_fresh_process_imports_nothing(tmp_path):
    # a process of its own: `this` cannot have been imported before
    import subprocess
    path = _nested(tmp_path, "run", "kind_of")
    env = {k: v for k, v in os.environ.items()
           if k != "AVSCCTL_FACTORY_MODULES"}
    proc = subprocess.run(
        [sys.executable, "-c", "import sys; from avscctl.cli import main; "
         "code = main(sys.argv[1:]); print('this' in sys.modules); "
         "sys.exit(code)", "run", str(path), "--out", str(tmp_path / "out")],
        capture_output=True, text=True, env=env, timeout=120)
    assert proc.returncode == 2
    assert proc.stdout == "False\n"
    assert proc.stderr.count("\n") == 1 and "this:s" in proc.stderr


def test_python_callers_resolve_through_the_same_check(monkeypatch):
    from avscctl.factory_refs import ALLOW_ENV
    monkeypatch.delenv(ALLOW_ENV, raising=False)
    sys.modules.pop("this", None)
    with pytest.raises(FactoryError, match=r"plant 'this:s': .*'this' is "
                       r"none of these"):
        resolve("this:s", {}, "plant")
    from avscctl.controllers.kinds import kind_of
    with pytest.raises(FactoryError, match="design kind 'this:s'"):
        kind_of("this:s")
    assert "this" not in sys.modules
    # what avscctl imported from elsewhere is not avscctl's
    with pytest.raises(FactoryError, match=r"is dataclasses\.dataclass, "
                       r"imported into avscctl\.tune"):
        resolve("avscctl.tune:dataclass", {}, "plant")
    # nor are its private names
    with pytest.raises(FactoryError, match="private name"):
        resolve("avscctl._pycontrol:swap_input_output_response", {}, "x")
    with pytest.raises(FactoryError, match="private name"):
        resolve("avscctl.factory_refs:_load", {}, "x")
    # allowed by the environment: resolved (and trusted with what it has)
    monkeypatch.setenv(ALLOW_ENV, "os")
    assert resolve("os:getcwd", {}, "x") is os.getcwd

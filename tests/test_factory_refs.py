"""Factories named by strings (avscctl.factory_refs)."""

import sys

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

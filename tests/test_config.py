"""Experiment overrides and TOML experiment files (avscctl.config)."""

import numpy as np
import pytest

from avscctl.config import (ConfigError, apply_overrides, experiment_keys,
                            get_value, load_experiment, parse_assignment)
from avscctl.scenarios import scenario


@pytest.mark.parametrize("text, expected", [
    ("design.k=3", ("design.k", 3)),
    ("x0 = [0.3, 1.5]", ("x0", [0.3, 1.5])),
    ("design.smooth=tanh", ("design.smooth", "tanh")),
    ('design.smooth="tanh"', ("design.smooth", "tanh")),
    ("plant.Da=7.2e-2", ("plant.Da", 0.072)),
    ("design.integral_gain=", ("design.integral_gain", "")),
])
def test_assignments_read_values_as_toml(text, expected):
    assert parse_assignment(text) == expected


@pytest.mark.parametrize("text", ["design.k", "=3", "", " = 1"])
def test_assignment_without_key_or_equals_is_an_error(text):
    with pytest.raises(ConfigError, match="expected key=value"):
        parse_assignment(text)


def test_overrides_reach_the_closed_loop():
    sc = apply_overrides(scenario("cstr-dsc"), {
        "design.k": [3, 4], "design.tau": 0.01, "plant.Da": 0.08,
        "reference.amplitude": 0.05, "design.networks.0.width": 0.7,
        "horizon": 10})
    assert [s.k for s in sc.design.steps] == [3.0, 4.0]
    assert sc.design.tau == (0.01,)
    assert sc.horizon == 10.0 and sc.transient == 5.0   # 20 no longer fits
    np.testing.assert_array_equal(sc.design.steps[0].network.width,
                                  [0.7, 0.7])
    # the plant block is built with the new Damkoehler number
    assert sc.system.params["plant_Da"] == 0.08
    ref = sc.system.reference
    # y_d = 0.4472 + A sin(0.5 t): at t = pi, 0.4472 + A and slope 0
    assert ref.output(np.pi, [], []) == pytest.approx([0.4972, 0.0],
                                                      abs=1e-12)
    # the original scenario is untouched
    assert scenario("cstr-dsc").design.steps[0].k == 2.0


def test_network_grid_override_keeps_the_other_grid_settings():
    base = scenario("cstr-dsc")
    assert get_value(base, "design.networks.1.nodes") == [5, 5]
    sc = apply_overrides(base, {"design.networks.1.nodes": 3})
    net, old = sc.design.steps[1].network, base.design.steps[1].network
    assert net.n_nodes == 9
    # same box and width: corners of the grid are the old corners
    np.testing.assert_allclose(net.centers.min(0), old.centers.min(0))
    np.testing.assert_allclose(net.centers.max(0), old.centers.max(0))
    np.testing.assert_array_equal(net.width, old.width)


def test_get_value_reads_resolved_plant_defaults():
    assert get_value(scenario("shaft-dsc"), "plant.inertias") == [0.5, 1.0]
    assert get_value(scenario("cstr-dsc"), "plant.Da") == 0.072
    assert get_value(scenario("shaft-dsc"), "design.c") == [2, 0.2, 40, 200]
    assert get_value(scenario("third-order-dsc"), "x0") == [0.2, 0.0, 0.0]


def test_every_listed_key_can_be_read():
    for name in ("cstr-dsc", "shaft-dsc", "shaft-pi", "third-order-coupled"):
        sc = scenario(name)
        for key in experiment_keys(sc):
            get_value(sc, key)


@pytest.mark.parametrize("overrides, message", [
    ({"design.k": -1}, "design.k: k must be > 0"),
    ({"design.k": [1, -2]}, r"design.k\[1\]: k must be > 0"),
    ({"design.k": [1, 2, 3]}, "needs one value per step \\(2\\)"),
    ({"design.kk": 1}, "design.kk: unknown key for scenario 'cstr-dsc'"),
    ({"plant.Da": "x"}, "plant.Da: Da must be a real number"),
    ({"plant.speed": 1}, "plant.speed: unknown key"),
    ({"x0": [1]}, "x0: .*length 2"),
    ({"horizon": -1}, "horizon: horizon must be > 0"),
    ({"horizon": 5, "transient": 6}, "transient .* must be below"),
    ({"design.networks.5.width": 1}, "no network '5'"),
    ({"design.networks.0.radius": 1}, "a network grid has lower"),
    ({"design.networks.0.nodes": [2, 2, 2]}, "design.networks.0.nodes"),
    ({"design.kind": "coupled"}, "design.kind: tau is only used by DSC"),
    ({"design.smooth": "sign"}, "smooth must be one of"),
    ({"design.tau": [0.1, 0.2]}, "tau must have length 1"),
    ({"design": {"k": 1}}, "design: unknown key"),
    ({"design.k": {"a": 1}}, "must be a value, got a table"),
    ({"": 1}, "keys must be non-empty strings"),
])
def test_bad_overrides_name_the_key_and_the_source(overrides, message):
    with pytest.raises(ConfigError, match=message) as info:
        apply_overrides(scenario("cstr-dsc"), overrides, source="exp.toml")
    assert str(info.value).startswith("exp.toml: ")


def test_experiment_file_with_tables_and_dotted_keys(tmp_path):
    path = tmp_path / "exp.toml"
    path.write_text('scenario = "shaft-dsc"\nhorizon = 2.0\n'
                    '"plant.stiffness" = 40.0\n'
                    '[design]\nc = [2, 0.2, 40, 200]\n'
                    '[design.networks.1]\nwidth = 2.5\n')
    sc = load_experiment(path)
    assert sc.horizon == 2.0
    assert list(sc.system.plant.stiffness) == [40.0]
    assert sc.design.steps[1].network.width.tolist() == [2.5]


@pytest.mark.parametrize("text, message", [
    ('scenario = "cstr-dsc"\nhorizon = \n', "not valid TOML"),
    ("horizon = 1.0\n", "scenario: missing"),
    ('scenario = "cstr-pid"\n', "unknown scenario 'cstr-pid'"),
    ("scenario = 3\n", "scenario: must be a string"),
    ('scenario = "cstr-dsc"\n[design]\nk = "big"\n',
     "design.k: k must be a real number"),
    ('scenario = "cstr-dsc"\nfoo = 1\n', "foo: unknown key"),
])
def test_bad_experiment_files_name_the_file_and_key(tmp_path, text, message):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(ConfigError, match=message) as info:
        load_experiment(path)
    assert str(path) in str(info.value)


def test_missing_and_binary_files_are_config_errors(tmp_path):
    with pytest.raises(ConfigError, match="cannot read"):
        load_experiment(tmp_path / "none.toml")
    path = tmp_path / "bin.toml"
    path.write_bytes(b"\xff\xfe\x00")
    with pytest.raises(ConfigError, match="cannot read"):
        load_experiment(path)


@pytest.mark.parametrize("overrides, message", [
    ({"x0": ["0.3", "1.5"]}, "x0 must be a number or a 1-D sequence"),
    ({"design.tau": True}, "tau must be a number or a 1-D sequence"),
    ({"design.networks.0.width": True}, "width must be a number"),
    ({"reference.order": 0}, "reference.order: .*yd\\[1\\]"),
])
def test_no_silent_coercion_and_reference_checked_with_the_loop(overrides,
                                                                 message):
    with pytest.raises(ConfigError, match=message):
        apply_overrides(scenario("cstr-dsc"), overrides)


def test_short_horizon_caps_the_transient_like_the_studies():
    sc = apply_overrides(scenario("cstr-dsc"), {"horizon": 30})
    assert sc.transient == 15.0 == scenario("cstr-dsc").with_horizon(
        30).transient


# --- issue 21: one key grammar, messages that point at the mistake --------

def test_an_element_key_sets_one_element_and_keeps_the_others():
    base = scenario("cstr-dsc")
    assert [s.k for s in base.design.steps] == [2.0, 2.0]
    key, value = parse_assignment("design.k[0]=3.5")     # avscctl run --set
    sc = apply_overrides(base, {key: value}, source="--set")
    assert [s.k for s in sc.design.steps] == [3.5, 2.0]
    assert get_value(sc, "design.k[0]") == 3.5
    assert get_value(sc, "design.k[1]") == 2.0
    # the whole key is set first, whatever the order given
    both = apply_overrides(base, {"design.k[1]": 5.0, "design.k": 3.0})
    assert [s.k for s in both.design.steps] == [3.0, 5.0]
    # a plant vector and x0 alike
    shaft = apply_overrides(scenario("shaft-dsc"), {"plant.inertias[1]": 2.0,
                                                    "x0[1]": 0.5})
    assert shaft.plant_params["inertias"] == [0.5, 2.0]
    assert list(shaft.x0) == [0.0, 0.5, 0.0, 0.0]


def test_an_element_key_in_an_experiment_file(tmp_path):
    path = tmp_path / "exp.toml"
    path.write_text('scenario = "cstr-dsc"\n[design]\n"delta[1]" = 0.2\n')
    sc = load_experiment(path)
    assert [s.delta for s in sc.design.steps] == [0.05, 0.2]


@pytest.mark.parametrize("overrides, message", [
    ({"design.k[2]": 1.0}, r"design.k\[2\]: design.k has 2 elements "
     r"\(0 to 1\)"),
    ({"design.k[0]": -1.0}, r"design.k\[0\]: k must be > 0"),
    ({"design.epsilon[0]": 1.0}, r"design.epsilon\[0\]: design.epsilon is "
     r"not a vector .*: set it without \[0\]"),
    ({"design.kk[0]": 1.0}, r"design.kk\[0\]: unknown key .*did you mean "
     r"'design.k'\?"),
    ({"design.networks.0.width[1]": -1.0},
     r"design.networks.0.width\[1\]: every element of width must be > 0"),
])
def test_bad_element_keys_name_the_key(overrides, message):
    with pytest.raises(ConfigError, match=message):
        apply_overrides(scenario("cstr-dsc"), overrides, source="--set")


@pytest.mark.parametrize("text, message", [
    # a user's system: no scenario to check the keys against
    ("x0 = [0.2, 0.0]\nhorizn = 2.0\n[plant]\nfactory = \"cstr\"\n",
     "horizn: unknown key; did you mean 'horizon'\\? known keys: scenario, "
     "name, description, horizon"),
    ('scenaro = "cstr-dsc"\n', "scenaro: unknown key; did you mean "
     "'scenario'\\?"),
    ('scenario = "cstr-dsc"\nhorizn = 2.0\n', "horizn: unknown key for "
     "scenario 'cstr-dsc'; did you mean 'horizon'\\? known keys: horizon"),
])
def test_unknown_top_level_keys_say_the_closest_known_key(tmp_path, text,
                                                          message):
    path = tmp_path / "exp.toml"
    path.write_text(text)
    with pytest.raises(ConfigError, match=message) as info:
        load_experiment(path)
    assert str(info.value).startswith(f"{path}: ")


X0_MESSAGE = (r"x0: has the wrong length: the plant has {n} states "
              r"\({labels}\), so x0 needs length {n}, one value per state, "
              r"got length {got}")
THIRD = dict(n=3, labels=r"x\[0\], x\[1\], x\[2\]", got=1)
CSTR = dict(n=2, labels=r"x\[0\], x\[1\]", got=1)


@pytest.mark.parametrize("text, expected", [
    ('scenario = "third-order-dsc"\nx0 = [0.1]\n', THIRD),
    # a plant setting changed too: x0 is named, not plant.Da
    ('scenario = "cstr-dsc"\nx0 = [0.1]\n[plant]\nDa = 0.08\n', CSTR),
])
def test_a_short_x0_in_a_file_names_x0_and_the_plants_order(tmp_path, text,
                                                             expected):
    path = tmp_path / "exp.toml"
    path.write_text(text)
    with pytest.raises(ConfigError, match=X0_MESSAGE.format(
            **expected)) as info:
        load_experiment(path)
    assert "plant.Da" not in str(info.value)


def test_a_short_x0_of_a_users_system_is_not_blamed_on_other_keys(tmp_path):
    # its [plant] and [reference] keys were named for a short x0 before
    (tmp_path / "user.py").write_text(
        "from avscctl.scenarios import scenario\n\n\n"
        "def design():\n    return scenario('cstr-dsc').design\n")
    path = tmp_path / "user.toml"
    path.write_text('x0 = [0.2]\nhorizon = 2.0\n[plant]\nfactory = "cstr"\n'
                    'Da = 0.08\n[reference]\nfactory = "sinusoid"\n'
                    'order = 1\n[design]\nfactory = "user.py:design"\n')
    with pytest.raises(ConfigError, match=X0_MESSAGE.format(
            **CSTR)) as info:
        load_experiment(path)
    assert "plant.Da" not in str(info.value)
    assert "reference.order" not in str(info.value)
    # without any override too (it failed at run time, naming no key)
    path.write_text(path.read_text().replace("Da = 0.08\n", "").replace(
        "order = 1\n", ""))
    with pytest.raises(ConfigError, match=X0_MESSAGE.format(**CSTR)):
        load_experiment(path)


def test_a_short_x0_given_with_set_names_x0():
    with pytest.raises(ConfigError, match=X0_MESSAGE.format(
            n=4, labels=r"x\[0\], x\[1\], x\[2\], x\[3\]", got=1)):
        apply_overrides(scenario("shaft-dsc"), {"x0": [0.1]}, source="--set")


def test_a_plant_factory_that_returns_no_system_is_one_line(tmp_path,
                                                           capsys):
    # (it ended in an AttributeError traceback from the x0 check)
    from avscctl.cli import main
    import pathlib
    example = pathlib.Path(__file__).parents[1] / "examples" / "user_system"
    (tmp_path / "plants.py").write_text(
        (example / "pendulum.py").read_text()
        + "\n\ndef three(**kw):\n    return 3\n")
    (tmp_path / "exp.toml").write_text(
        'name = "bad"\nx0 = [0.2, 0.0]\nhorizon = 1.0\n'
        '[plant]\nfactory = "plants.py:three"\n'
        '[reference]\nfactory = "sinusoid"\norder = 1\n'
        '[design]\nfactory = "plants.py:design"\n')
    code = main(["run", str(tmp_path / "exp.toml"), "--out",
                 str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert code == 2 and len(err.strip().splitlines()) == 1
    assert "must return a python-control system, got int 3" in err


def test_a_design_kind_as_a_users_design_factory_says_to_name_a_function(
        tmp_path, capsys):
    # (it said "design must be one of () or a factory ..."; the registry of
    # a user's system is empty)
    from avscctl.cli import main
    import pathlib
    example = pathlib.Path(__file__).parents[1] / "examples" / "user_system"
    (tmp_path / "pendulum.py").write_text(
        (example / "pendulum.py").read_text())
    (tmp_path / "exp.toml").write_text(
        'name = "p"\nx0 = [0.2, 0.0]\nhorizon = 1.0\n'
        '[plant]\nfactory = "pendulum.py:pendulum"\n'
        '[reference]\nfactory = "sinusoid"\norder = 1\n'
        '[design]\nfactory = "dsc"\n')
    code = main(["run", str(tmp_path / "exp.toml"), "--out",
                 str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert code == 2 and len(err.strip().splitlines()) == 1
    assert "one of ()" not in err
    assert "'dsc' is a design kind" in err and "pendulum.py:design" in err


@pytest.mark.slow
def test_a_perturbation_table_of_an_experiment_file(tmp_path):
    # [perturbations.noise] wraps the plant as a Perturbation does in
    # Python: the same run, the same numbers
    import warnings

    from avscctl.config import load_experiment
    from avscctl.plants.perturbations import Perturbation
    path = tmp_path / "noisy.toml"
    path.write_text('scenario = "cstr-dsc-output"\nhorizon = 25.0\n'
                    '[perturbations.noise]\nkind = "measurement_noise"\n'
                    'std = [0.0025, 0.0025, 0.015]\nseed = 3\n')
    sc = load_experiment(path)
    assert sc.perturbations == (Perturbation(
        "measurement_noise", {"std": [0.0025, 0.0025, 0.015], "seed": 3},
        "noise"),)
    assert get_value(sc, "perturbations.noise.seed") == 3
    assert get_value(sc, "perturbations.noise.bandwidth") == 50.0
    assert get_value(sc, "perturbations.noise.std[2]") == 0.015
    assert "perturbations.noise.std" in experiment_keys(sc)
    by_hand = scenario("cstr-dsc-output").with_horizon(25.0).replace(
        perturbations=(Perturbation("measurement_noise", {
            "std": [0.0025, 0.0025, 0.015], "seed": 3}),))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        got, want = sc.run().metrics, by_hand.run().metrics
        clean = scenario("cstr-dsc-output").with_horizon(25.0).run().metrics
    assert got["max_abs_error"] == want["max_abs_error"]
    assert got["max_abs_error"] != clean["max_abs_error"]
    # a named perturbation is changed field by field (--set)
    other = apply_overrides(sc, {"perturbations.noise.seed": 4,
                                 "perturbations.cap.kind": "input_saturation",
                                 "perturbations.cap.limit": 50.0})
    assert [p.name for p in other.perturbations] == ["noise", "cap"]
    assert other.perturbations[0].options == {
        "std": [0.0025, 0.0025, 0.015], "seed": 4}


@pytest.mark.parametrize("overrides, match", [
    ({"perturbations.noise.std": [0.1, 0.1, 0.1]},
     r"perturbations.noise.std: perturbation 'noise' needs its kind"),
    ({"perturbations.noise.kind": "measurement_noise",
      "perturbations.noise.limit": 1.0}, "unknown option.*'limit'"),
    ({"perturbations.noise.kind": "wind"}, "kind must be one of"),
    ({"perturbations.noise": 1.0}, r"write perturbations.<name>.<field>"),
    ({"perturbations.noise.gain": 1.0}, r"write perturbations.<name>"),
    ({"perturbations.noise.kind": "measurement_noise",
      "perturbations.noise.std": [0.1, 0.1]}, "std must have length 3"),
    ({"perturbations.noise.kind": "measurement_noise"}, "needs std"),
])
def test_bad_perturbation_keys_are_named(overrides, match):
    with pytest.raises(ConfigError, match=match):
        apply_overrides(scenario("cstr-dsc"), overrides)
    with pytest.raises(ConfigError, match="no perturbation named 'noise'"):
        get_value(scenario("cstr-dsc"), "perturbations.noise.std")

"""Grid coverage of the networks: measured, warned about, suggested."""

import pathlib
import warnings

import numpy as np
import pytest

from avscctl.config import apply_overrides, load_experiment
from avscctl.coverage import (GridCoverageWarning, check_coverage,
                              grid_coverage, suggest_networks)
from avscctl.rbf import RBFNetwork
from avscctl.scenarios import scenario

PENDULUM = (pathlib.Path(__file__).parents[1] / "examples" / "user_system"
            / "pendulum_dsc.toml")
FAR = {"design.networks.0.lower": [5.0, 5.0],
       "design.networks.0.upper": [6.0, 6.0],
       "design.networks.1.lower": [5.0, 5.0],
       "design.networks.1.upper": [6.0, 6.0]}


def _quiet_run(sc):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", GridCoverageWarning)
        return sc.run()


def test_coverage_of_the_cstr_reference_derivative_is_its_positive_half():
    sc = scenario("cstr-dsc").with_horizon(20.0)
    result = _quiet_run(sc)
    table = grid_coverage(result.response, sc.system)
    assert list(table["signal"]) == ["x[0]", "yd[1]", "x[0]", "x[1]"]
    row = table.iloc[1]
    # yd' = 0.05 cos(0.5 t) on the grid's [0, 1]: inside when cos >= 0
    t = sc.timepts
    expected = np.mean(0.05 * np.cos(0.5 * t) >= 0)
    assert row["inside"] == pytest.approx(expected, abs=1e-12)
    assert row["min"] == pytest.approx(-0.05, abs=1e-6)
    assert (row["lower"], row["upper"]) == (0.0, 1.0)
    assert result.metrics["grid_coverage"] == table["inside"].min()


def test_check_coverage_warns_naming_step_and_signal():
    sc = scenario("cstr-dsc").with_horizon(20.0)
    result = _quiet_run(sc)
    with pytest.warns(GridCoverageWarning,
                      match=r"step 1: network input yd\[1\] was outside its "
                            r"grid \[0, 1\] for 53 % of the run") as record:
        check_coverage(result.response, sc.system)
    assert len(record) == 1
    with warnings.catch_warnings():
        warnings.simplefilter("error", GridCoverageWarning)
        check_coverage(result.response, sc.system, limit=0.6)
    with pytest.raises(ValueError, match="limit must be a fraction"):
        check_coverage(result.response, sc.system, limit=1.5)


def test_a_grid_away_from_the_trajectory_warns_and_suggestions_fix_it():
    pend = load_experiment(PENDULUM)
    with warnings.catch_warnings():
        warnings.simplefilter("error", GridCoverageWarning)
        good = pend.run().metrics                  # no warning
    assert good["grid_coverage"] == 1.0
    far = apply_overrides(pend, FAR)
    with pytest.warns(GridCoverageWarning, match="step 2: network input "
                      r"x\[1\] was outside"):
        bad = far.run()
    assert bad.metrics["grid_coverage"] == 0.0
    assert bad.metrics["max_abs_error"] > 2 * good["max_abs_error"]
    nets = suggest_networks(bad.response, far.system)
    assert [n.n_nodes for n in nets] == [25, 25]
    # each axis spans the trial run's range plus 20 % on both sides
    table = grid_coverage(bad.response, far.system)
    for net, (_, row) in zip([nets[0], nets[0], nets[1], nets[1]],
                             table.iterrows()):
        d = 0 if row["signal"] in ("x[0]",) else 1
        span = row["max"] - row["min"]
        assert net.centers[:, d].min() == pytest.approx(
            row["min"] - 0.2 * span)
        assert net.centers[:, d].max() == pytest.approx(
            row["max"] + 0.2 * span)
    fixed = far.replace(design=far.design.with_networks(nets))
    with warnings.catch_warnings():
        warnings.simplefilter("error", GridCoverageWarning)
        again = fixed.run().metrics
    assert again["grid_coverage"] > 0.95
    assert again["max_abs_error"] < good["max_abs_error"]


def test_suggestions_keep_the_width_to_spacing_ratio():
    sc = scenario("cstr-dsc").with_horizon(10.0)
    result = _quiet_run(sc)
    old = sc.design.steps[1].network           # 5 x 5 on [0, 5], width 1.5
    new = suggest_networks(result.response, sc.system, margin=0.0)[1]
    spacing = np.ptp(new.centers, axis=0) / 4
    np.testing.assert_allclose(new.width, 1.5 / 1.25 * spacing)
    assert new.n_nodes == old.n_nodes


def test_with_networks_checks_count_and_inputs():
    design = scenario("cstr-dsc").design
    net = RBFNetwork.grid([0, 0], [1, 1], 3, 0.5)
    with pytest.raises(ValueError, match="must hold 2 networks"):
        design.with_networks([net])
    with pytest.raises(ValueError, match="step 2 has 2 input"):
        design.with_networks([net, RBFNetwork.grid(0, 1, 3, 0.5)])
    assert design.with_networks([net, net]).steps[0].network is net

"""The noise study of `avscctl reproduce` (avscctl.studies.noise)."""

import numpy as np
import pandas as pd
import pytest

import avscctl
from avscctl.studies import noise


def test_the_noise_is_the_robustness_studys_scaled_by_the_level():
    # 0.5 % of the CSTR's ranges (0.5, 0.5, 3) is the robustness study's
    # noise; a shaft's speeds 0.05, its angles (x[0], x[2], ..) 1 mrad
    assert noise.noise_std("cstr", 3) == pytest.approx([0.0025, 0.0025,
                                                        0.015])
    assert noise.noise_std("cstr", 3, 1.0) == pytest.approx(
        2 * noise.noise_std("cstr", 3))
    shaft = noise.noise_std("shafting", 7)
    assert shaft[0::2] == pytest.approx([0.05] * 4)
    assert shaft[1::2] == pytest.approx([0.001] * 3)
    assert noise.noise_std("third_order", 4, 0.0) == pytest.approx([0] * 4)
    with pytest.raises(ValueError, match="plant must be one of"):
        noise.noise_std("pendulum", 2)
    with pytest.raises(ValueError, match="n_outputs must be at most 3"):
        noise.noise_std("cstr", 4)


def test_no_noise_is_the_scenarios_own_run():
    name, p, err, peak = noise.noise_error(("cstr-dsc", 0.0, 10.0))
    sc = avscctl.studies.runs.shorten(avscctl.scenario("cstr-dsc"), 10.0)
    own = sc.run().metrics
    assert (name, p) == ("cstr-dsc", 0.0)
    assert err == pytest.approx(own["max_abs_error"], rel=1e-9)
    assert peak == pytest.approx(own["max_abs_u"], rel=1e-9)


@pytest.mark.slow
def test_the_table_has_a_column_per_level_and_the_floor(tmp_path):
    table = noise.noise_table(["cstr-dsc", "cstr-dsc-output"], (0.0, 1.0),
                              horizon=10.0, workers=1)
    assert list(table["scenario"]) == ["cstr-dsc", "cstr-dsc-output"]
    assert list(table["measured"]) == ["state", "y"]
    # more noise, more error; at 0 both are within the tolerance
    assert (table["1%"] > table["0%"]).all()
    assert (table["max_level_within_tol"] >= 0).all()
    # a diverging run is NaN, not an error: the study goes on
    bad = noise.noise_error(("cstr-dsc", 30.0, 10.0))
    assert np.isnan(bad[2]) and np.isnan(bad[3])


@pytest.mark.slow
def test_the_study_writes_its_table_and_figure(tmp_path, monkeypatch):
    monkeypatch.setattr(noise, "DESIGNS", ("cstr-dsc-output",
                                           "third-order-dsc", "no-such"))
    monkeypatch.setattr(noise, "LEVELS", (0.0, 0.5))
    sec = noise.run(tmp_path, horizon=4.0)
    frame = pd.read_csv(tmp_path / "noise_floor.csv")
    assert list(frame["scenario"]) == ["cstr-dsc-output", "third-order-dsc"]
    assert (tmp_path / "noise_floor.png").stat().st_size > 1000
    assert not sec.failures


def test_an_error_that_is_no_divergence_is_raised(monkeypatch):
    # (a ValueError was taken for a diverged loop, NaN in the table)
    def broken(*args, **kwargs):
        raise ValueError("std must have length 3, got length 2")
    monkeypatch.setattr(noise, "noise_std", broken)
    with pytest.raises(ValueError, match="std must have length"):
        noise.noise_error(("cstr-dsc", 0.5, 10.0))


def test_the_level_within_tolerance_stops_at_the_first_failure(
        monkeypatch):
    # within 0.01 at 0 and 1 % but not at 0.5 %: within up to 0 only
    errors = {0.0: 0.005, 0.5: 0.02, 1.0: 0.008}
    monkeypatch.setattr(noise, "noise_error", lambda task: (
        task[0], task[1], errors[task[1]], 1.0))
    table = noise.noise_table(["cstr-dsc"], (0.0, 0.5, 1.0), workers=1)
    assert table.loc[0, "max_level_within_tol"] == 0.0
    assert list(table.loc[0, ["0%", "0.5%", "1%"]]) == [0.005, 0.02, 0.008]

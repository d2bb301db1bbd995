"""Perturbed plants for robustness studies."""

import numpy as np
import pytest

import avscctl
from avscctl.plants import cstr, shafting
from avscctl.plants.perturbations import (Noise, input_saturation,
                                          measurement_noise)


def test_saturation_clips_the_input_only():
    plant = cstr()
    sat = input_saturation(plant, 2.0)
    x = [0.3, 1.5]
    np.testing.assert_allclose(sat.dynamics(0, x, [50.0]),
                               plant.dynamics(0, x, [2.0]))
    np.testing.assert_allclose(sat.dynamics(0, x, [-1.0]),
                               plant.dynamics(0, x, [-1.0]))
    assert sat.order == 2 and sat.params == plant.params
    with pytest.raises(ValueError, match="limit must be > 0"):
        input_saturation(plant, 0.0)


@pytest.mark.slow
def test_noise_has_its_std_and_is_reproducible():
    n = Noise(1.0, 50.0, 2, seed=3)
    t = np.linspace(0, 200, 40001)
    v = np.array([n(s) for s in t])
    np.testing.assert_allclose(v.std(axis=0), 1.0, rtol=0.05)
    np.testing.assert_array_equal(Noise(1.0, 50.0, 2, seed=3)(1.7), n(1.7))


def test_noisy_plant_keeps_signals_and_attributes():
    plant = shafting()
    noisy = measurement_noise(plant, 0.01, seed=1)
    assert noisy.output_labels == plant.output_labels
    assert noisy.n_masses == 2 and np.array_equal(noisy.inertias,
                                                  plant.inertias)
    x = np.array([0.0, 5.0, 0.3, 5.0])
    diff = noisy.output(0.4, x, [0.0]) - plant.output(0.4, x, [0.0])
    assert 0 < np.max(np.abs(diff)) < 0.1
    np.testing.assert_array_equal(noisy.dynamics(0, x, [1.0]),
                                  plant.dynamics(0, x, [1.0]))
    # and it closes a loop like the plant
    loop = avscctl.closed_loop(noisy, avscctl.scenario("shaft-dsc").design,
                               avscctl.reference.smooth_ramp(integral=True,
                                                             order=1))
    assert loop.nstates == avscctl.scenario("shaft-dsc").system.nstates
    with pytest.raises(ValueError, match="std must have length 5"):
        measurement_noise(plant, [0.1, 0.1])

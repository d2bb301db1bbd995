"""Plants from the literature that no scenario here was tuned on."""

import numpy as np
import pytest

from avscctl.plants.literature import flexible_joint


def test_flexible_joint_is_spongs_model():
    # I q1'' + MgL sin q1 + k (q1 - q2) = 0, J q2'' - k (q1 - q2) = u,
    # written out at a point
    MgL, I, J, k = 2.0, 0.5, 0.25, 30.0
    plant = flexible_joint(MgL=MgL, I=I, J=J, k=k)
    q1, dq1, q2, dq2, u = 0.3, -0.2, 0.1, 0.7, 1.5
    dx = plant.dynamics(0.0, [q1, dq1, q2, dq2], [u])
    ddq1 = -(MgL * np.sin(q1) + k * (q1 - q2)) / I
    ddq2 = (k * (q1 - q2) + u) / J
    np.testing.assert_allclose(dx, [dq1, ddq1, dq2, ddq2], rtol=1e-14)
    assert plant.order == 4 and plant.output_labels[0] == "y"


def test_flexible_joint_hidden_gains_are_stiffness_over_inertia():
    plant = flexible_joint()
    x, u, h = np.array([0.2, 0.1, -0.3, 0.4]), 0.5, 1e-6
    gains = []
    for i in range(4):
        xp = x.copy()
        if i < 3:
            xp[i + 1] += h
            gains.append((plant.dynamics(0, xp, [u])[i]
                          - plant.dynamics(0, x, [u])[i]) / h)
        else:
            gains.append((plant.dynamics(0, x, [u + h])[i]
                          - plant.dynamics(0, x, [u])[i]) / h)
    np.testing.assert_allclose(gains, [1.0, 40.0, 1.0, 1.0], rtol=1e-6)


@pytest.mark.parametrize("kwargs, match", [
    (dict(k=0), "k must be > 0"), (dict(I=-1), "I must be > 0"),
    (dict(MgL=-1), "MgL must be >= 0")])
def test_flexible_joint_refuses_bad_constants(kwargs, match):
    with pytest.raises(ValueError, match=match):
        flexible_joint(**kwargs)

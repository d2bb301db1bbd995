"""Plants from the literature that no scenario here was tuned on."""

import numpy as np
import pytest

from avscctl.plants.literature import flexible_joint


def test_flexible_joint_is_spongs_model():
    # I q1'' + MgL sin q1 + k (q1 - q2) = 0, J q2'' - k (q1 - q2) = u,
    # written out at a point
    MgL, I, J, k = 2.0, 0.5, 0.25, 30.0  # noqa: E741 (Spong's names)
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


from avscctl.plants.literature import (dc_motor_link,  # noqa: E402
                                       fifth_order_chain,
                                       magnetic_levitation, three_tank)
from avscctl.rules import hidden_gains  # noqa: E402


def test_magnetic_levitation_is_khalils_model():
    m, k, g, a, L0, L1, R = 0.2, 0.01, 9.8, 0.04, 0.02, 0.03, 2.0
    plant = magnetic_levitation(m=m, k=k, grav=g, a=a, L0=L0, L1=L1, R=R)
    y, dy, i, v = 0.03, -0.1, 5.0, 4.0
    dx = plant.dynamics(0.0, [y, dy, i], [v])
    # m y'' = -k y' + m g + F, F = -L0 i^2 / (2 a (1 + y/a)^2);
    # d/dt (L(y) i) = -R i + v, L(y) = L1 + L0 / (1 + y/a)
    force = -L0 * i ** 2 / (2 * a * (1 + y / a) ** 2)
    Ly = L1 + L0 / (1 + y / a)
    dLdy = -L0 / (a * (1 + y / a) ** 2)
    di = (-R * i + v - dLdy * dy * i) / Ly
    np.testing.assert_allclose(dx, [dy, (-k * dy + m * g + force) / m, di],
                               rtol=1e-12)
    assert plant.signs == (1, -1, 1)
    gains = hidden_gains(plant, [[y, dy, i]], [v])[0]
    assert gains[1] == pytest.approx(-L0 * i / (a * m * (1 + y / a) ** 2))


def test_three_tank_is_torricelli_cascade():
    A, a, kp, g = 20.0, 0.1, 3.0, 981.0
    plant = three_tank(A=A, a1=a, a2=2 * a, a3=3 * a, kp=kp, grav=g)
    h, u = np.array([4.0, 9.0, 16.0]), 2.0
    q = [a * np.sqrt(2 * g * h[0]), 2 * a * np.sqrt(2 * g * h[1]),
         3 * a * np.sqrt(2 * g * h[2])]
    np.testing.assert_allclose(plant.dynamics(0.0, h, [u]),
                               [(q[1] - q[0]) / A, (q[2] - q[1]) / A,
                                (kp * u - q[2]) / A], rtol=1e-12)


def test_dc_motor_link_is_dawsons_model():
    M, B, N, L, R, KB = 2.0, 0.5, 3.0, 0.2, 1.5, 0.3
    plant = dc_motor_link(M=M, B=B, N=N, L=L, R=R, KB=KB)
    q, dq, cur, v = 0.4, -0.3, 1.2, 2.0
    np.testing.assert_allclose(
        plant.dynamics(0.0, [q, dq, cur], [v]),
        [dq, (cur - B * dq - N * np.sin(q)) / M, (v - R * cur - KB * dq) / L],
        rtol=1e-12)


def test_fifth_order_chain_gains_span_0_1_to_50():
    plant = fifth_order_chain()
    x, u = np.array([0.1, -0.2, 0.3, 0.4, -0.5]), 0.2
    nxt = np.append(x[1:], u)
    c = np.array([0.1, 1.0, 5.0, 20.0, 50.0])
    drift = 0.5 * np.sin(np.cumsum(x))
    np.testing.assert_allclose(plant.dynamics(0.0, x, [u]),
                               c * (nxt + nxt ** 3 / 10) + drift, rtol=1e-12)
    np.testing.assert_allclose(hidden_gains(plant, [x], [u])[0],
                               c * (1 + 3 * nxt ** 2 / 10), rtol=1e-12)


@pytest.mark.parametrize("factory, kwargs, match", [
    (magnetic_levitation, dict(m=0), "m must be > 0"),
    (magnetic_levitation, dict(k=-1), "k must be >= 0"),
    (three_tank, dict(A=-1), "A must be > 0"),
    (dc_motor_link, dict(L=0), "L must be > 0"),
    (fifth_order_chain, dict(gains=(1, 1, 1, 1, 0)), "gains")])
def test_literature_plants_refuse_bad_constants(factory, kwargs, match):
    with pytest.raises(ValueError, match=match):
        factory(**kwargs)


def test_three_tanks_rest_at_equal_levels():
    # equal outlets: equal levels are a rest, with kp u = a3 sqrt(2 g h)
    from avscctl.rules import _plant_rest_input
    plant = three_tank()
    u = _plant_rest_input(plant, [10.0, 10.0, 10.0])
    assert u == pytest.approx(0.071 * np.sqrt(2 * 981.0 * 10.0) / 3.33,
                              rel=1e-9)
    np.testing.assert_allclose(plant.dynamics(0.0, [10.0] * 3, [u]), 0.0,
                               atol=1e-12)
    # unequal levels with these outlets are not a rest
    assert _plant_rest_input(plant, [10.0, 12.0, 10.0]) is None


def test_magnetic_levitation_rests_at_its_current():
    from avscctl.rules import _plant_rest_input
    # i* = sqrt(2 m g (a + y)^2 / (L0 a)) = 6.2642 A at 0.05 m; v* = R i*
    assert _plant_rest_input(magnetic_levitation(),
                             [0.05, 0.0, 6.2642]) == pytest.approx(6.2642,
                                                                   rel=1e-6)

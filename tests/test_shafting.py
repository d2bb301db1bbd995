"""Marine shafting (thesis chapter 5, methods.md sections 5-7)."""

import control as ct
import numpy as np
import pytest

import avscctl
from avscctl.analysis import steady_rotation
from avscctl.controllers import (ConstantTorque, PIGovernor, ShaftStep,
                                 shaft_decoupled, shaft_dsc, tune_pi)
from avscctl.controllers.shafting import twist_frame
from avscctl.metrics import signal
from avscctl.plants import LoadDrop, shafting
from avscctl.rbf import RBFNetwork
from avscctl.scenarios import scenario

W_BAR = 10.0                              # omega_d -> 10 rad/s (methods.md 5)
ADAPTIVE = ["shaft-decoupled", "shaft-decoupled-avsc", "shaft-dsc",
            "shaft-dsc-avsc"]


@pytest.fixture(scope="module")
def results():
    return {name: scenario(name).run()
            for name in ["shaft-open-loop", "shaft-pi", *ADAPTIVE]}


def test_steady_rotation_torque_matches_power_balance():
    # both masses at w: u = kQ w^2 + 2 (Fc tanh(w/ws) + b w) + (c1 + c2) w
    x, u = steady_rotation(shafting(), W_BAR)
    expected = 0.25 * 100 + 2 * (0.5 * np.tanh(100) + 0.2) + 0.1 * 10
    assert u[0] == pytest.approx(expected, rel=1e-10)
    np.testing.assert_allclose(x[1::2], W_BAR)
    # twist carries the propeller's torque: k phi = Q + F + c w at mass 1
    assert 50 * x[2] == pytest.approx(25 + 0.5 * np.tanh(100) + 0.2 + 0.5)


def test_pi_governor_meets_its_margins_on_the_linear_model():
    # second method: python-control's stability margins of C(s) P(s)
    plant = shafting()
    kp, ki = tune_pi(plant, crossover=2.0, phase_margin=60.0)
    lin = avscctl.linearize(plant, steady_rotation(plant, W_BAR))
    loop = ct.tf([kp, ki], [1, 0]) * ct.ss2tf(lin[0, 0])
    gm, pm, wpc, wgc = ct.margin(loop)
    assert wgc == pytest.approx(2.0, rel=1e-3)
    assert pm == pytest.approx(60.0, abs=0.1)
    with pytest.raises(ValueError, match="no PI controller gives"):
        tune_pi(plant, crossover=2.0, phase_margin=10.0)


@pytest.mark.parametrize("name", ADAPTIVE)
def test_adaptive_designs_track_with_bounded_effort_and_less_twist(results,
                                                                   name):
    m, open_loop = results[name].metrics, results["shaft-open-loop"].metrics
    resp = results[name].response
    assert np.all(np.isfinite(resp.outputs))
    assert m["max_abs_error"] < 0.02 * W_BAR         # after t = 5 s
    assert m["max_abs_u"] < 2 * 30.0                 # 2x open-loop torque
    assert m["peak_twist_2s"] < open_loop["peak_twist_2s"]
    if "avsc" in name:
        assert m["min_psi"] >= 0


def test_pi_baseline_is_reported_and_tracks_slower(results):
    pi, dsc = results["shaft-pi"].metrics, results["shaft-dsc"].metrics
    assert pi["max_abs_error"] < 0.1 * W_BAR
    assert dsc["max_abs_error"] < pi["max_abs_error"]


def drawdown(x):
    """Largest fall of `x` below its running maximum: 0 for a monotone rise."""
    return float(np.max(np.maximum.accumulate(x) - x))


def test_open_loop_start_up_oscillates_and_the_controlled_shaft_does_not(
        results):
    # methods.md 5: u = 30 reaches about 10 rad/s and shows the start-up
    # torsional oscillation (thesis fig. 5.5)
    r = scenario("shaft-open-loop").replace(horizon=30.0, transient=20.0).run()
    assert 9.5 < signal(r.response, "y")[-1] < 11
    t = r.response.time
    assert drawdown(signal(r.response, "phi[0]")[t < 2]) > 0.1
    dsc = results["shaft-dsc"].response
    assert drawdown(signal(dsc, "phi[0]")[dsc.time < 2]) < 0.01


@pytest.mark.parametrize("form", ["full", "avsc"])
def test_dsc_uses_half_the_networks_with_fewer_inputs(form):
    sfx = "" if form == "full" else "-avsc"
    d, b = (scenario(f"shaft-dsc{sfx}").design,
            scenario(f"shaft-decoupled{sfx}").design)
    assert 2 * d.n_networks <= b.n_networks
    dsc_inputs = [s.network.n_inputs for s in d.steps if s.network]
    bs_inputs = [s.network.n_inputs for s in b.steps if s.network]
    assert max(dsc_inputs) < max(bs_inputs)
    assert d.n_nodes < b.n_nodes


@pytest.mark.parametrize("name", ["shaft-decoupled", "shaft-dsc"])
@pytest.mark.parametrize("change", [dict(load_factor=LoadDrop(4.0, 0.7)),
                                    dict(stiffness=40.0)])
def test_load_drop_and_stiffness_loss_are_survived(name, change):
    # the controller keeps its design; the plant loses 30 % of its propeller
    # load at t = 4 s, or 20 % of its stiffness (wear)
    sc = scenario(name)
    r = sc.replace(plant_params=change).run()
    t, e = r.response.time, signal(r.response, "e")
    assert np.all(np.isfinite(r.response.outputs))
    assert np.max(np.abs(e[t > 8])) < 0.02 * W_BAR


def test_twist_frame_block():
    frame = twist_frame(3)
    x = np.array([0.1, 5.0, 0.4, 6.0, 0.2, 7.0])
    out = frame.output(0, [], np.concatenate((x, [4.5])))
    np.testing.assert_allclose(out, [0.3, -0.2, 0.5])
    assert frame.output_labels == ["phi[0]", "phi[1]", "e"]


def test_dsc_step_laws_match_equations():
    d = scenario("shaft-dsc").design
    frame, s1, f1, s2, f2, s3, f3, s4 = d.blocks()
    assert [b.name for b in d.blocks()][1:] == [
        "step1", "filter1", "step2", "filter2", "step3", "filter3", "step4"]
    # step 1: alpha = -c1 z + omega_d
    assert s1.output(0, [], [0.3, 0.5, 2.0]).tolist() == pytest.approx(
        [-0.2, 0.4 + 2.0])
    # step 3: z = phi_1 - q_2, alpha = -c3 z + omega_1 + q_2'
    out = s3.output(0, [], [0.5, 0.4, 9.0, 1.5])
    assert out.tolist() == pytest.approx([0.1, -40 * 0.1 + 9.0 + 1.5])
    # step 4 (full weights): u = -c4 z - W^T S(Z), W' = Gamma (S z - sigma W)
    net = d.steps[3].network
    W = np.linspace(-1, 1, net.n_nodes)
    u_in = [8.0, 7.5, 0.3]                       # omega_2, q_3, phi_1
    S = net.basis([0.3, 8.0])
    z, u, wn = s4.output(0, W, u_in)
    assert z == pytest.approx(0.5)
    assert u == pytest.approx(-200 * 0.5 - W @ S)
    assert wn == pytest.approx(np.linalg.norm(W))
    np.testing.assert_allclose(s4.dynamics(0, W, u_in),
                               50 * (S * 0.5 - 0.01 * W))


def test_decoupled_network_inputs_follow_the_twist_frame():
    d = scenario("shaft-decoupled").design
    assert [s.nn_inputs for s in d.steps] == [
        ("yd[1]",), ("z[0]", "x[1]", "yd[1]"),
        ("z[0]", "x[1]", "phi[0]", "yd[1]"),
        ("z[0]", "x[1]", "phi[0]", "x[3]", "yd[1]")]
    avsc = scenario("shaft-decoupled-avsc").design
    assert avsc.steps[3].nn_inputs[-3:] == ("psi[0]", "psi[1]", "psi[2]")


def test_bad_shaft_designs():
    net = RBFNetwork.grid(-2, 14, 9, 2.0)
    net2 = RBFNetwork.grid([-0.5, -2], [1, 14], [6, 9], [0.3, 2.0])
    good = dict(c=(2, 0.2, 40, 200), tau=(0.01, 0.003, 0.001),
                networks=[net, net2], gain=(1, 50), sigma=0.01)
    shaft_dsc(2, **good)
    with pytest.raises(ValueError, match="step 2: c must be > 0"):
        shaft_dsc(2, **{**good, "c": (2, 0, 40, 200)})
    with pytest.raises(ValueError, match="tau must have length 3"):
        shaft_dsc(2, **{**good, "tau": (0.01, 0.003)})
    with pytest.raises(ValueError, match="networks must hold 2 networks"):
        shaft_dsc(2, **{**good, "networks": [net]})
    with pytest.raises(ValueError, match="step 4: network has 1 input"):
        shaft_dsc(2, **{**good, "networks": [net, net]})
    with pytest.raises(ValueError, match="form must be one of"):
        shaft_dsc(2, **good, form="half")
    with pytest.raises(ValueError, match="n_masses must be >= 2"):
        shaft_decoupled(1, c=1, networks=[net], gain=1, sigma=1)
    with pytest.raises(ValueError, match="nn_inputs .* without a network"):
        ShaftStep(1.0, None, ("x[0]",))
    with pytest.raises(ValueError, match="has order 6 but the dsc design "
                                         "is for order 4"):
        avscctl.closed_loop(shafting(3), shaft_dsc(2, **good),
                            avscctl.reference.smooth_ramp(integral=True,
                                                          order=1))
    with pytest.raises(ValueError, match="kp must be > 0"):
        PIGovernor(0.0, 1.0)
    with pytest.raises(ValueError, match="torque must be finite"):
        ConstantTorque(np.nan)


def test_four_mass_dsc_tracks_without_start_up_spike():
    # methods.md 7 records a ~1e4 N m spike in the first 50 ms for N = 4;
    # the fixed design (gain ordering by doubling, Gamma scaled by the hidden
    # gain k/J) must keep peak |u| below 5x the steady torque
    sc = scenario("shaft4-dsc")
    r = sc.run()
    plant = shafting(**sc.plant_params)
    _, u_steady = steady_rotation(plant, W_BAR)
    assert np.all(np.isfinite(r.response.outputs))
    assert r.metrics["max_abs_error"] < 0.02 * W_BAR
    assert r.metrics["max_abs_u"] < 5 * u_steady[0]
    assert r.metrics["peak_twist_2s"] < scenario("shaft4-open-loop").run(
    ).metrics["peak_twist_2s"]


def test_open_loop_twist_spectrum_peaks_at_the_natural_frequencies():
    # second method for the modal analysis: the start-up of the undamped-ish
    # N = 4 chain rings at its 2nd and 3rd torsional modes (17.3, 28.0 rad/s)
    r = scenario("shaft4-open-loop").run()
    t = r.response.time
    rate = np.gradient(signal(r.response, "phi[0]"), t)
    spectrum = np.abs(np.fft.rfft(rate * np.hanning(rate.size)))
    w = 2 * np.pi * np.fft.rfftfreq(rate.size, t[1] - t[0])
    freqs = avscctl.natural_frequencies(shafting(**scenario(
        "shaft4-open-loop").plant_params))
    for mode in freqs[1:]:
        band = (w > 0.8 * mode) & (w < 1.2 * mode)
        peak = w[band][np.argmax(spectrum[band])]
        assert peak == pytest.approx(mode, abs=2 * np.pi / t[-1])

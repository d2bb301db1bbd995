"""The thesis studies of chapters 2-4: the CSTR and the third-order plant
under decoupled, coupled and dynamic surface control (methods.md 7-8)."""

from ..controllers import avsc_design
from ..controllers.kinds import kind_named
from ..rbf import RBFNetwork
from .base import Scenario

_CSTR_GAINS = dict(k=2.0, gamma=0.5, sigma=0.05, delta=0.05)
_CSTR_LARGE_GAINS = dict(k=5.0, gamma=2.0, sigma=0.01, delta=0.01)


def _cstr_z1(integral):
    if integral:
        # Z_1 = [x1, y_d', e]: one centre at e = 0 keeps beta's scale
        return RBFNetwork.grid([0, 0, 0], [1, 1, 0], [5, 5, 1], 0.5)
    return RBFNetwork.grid([0, 0], [1, 1], 5, 0.5)


def _cstr_design(kind, gains=_CSTR_GAINS, integral=False):
    z1 = _cstr_z1(integral)
    kI = 1.0 if integral else None
    if kind_named(kind).filtered:                       # Z_2 = [x1, x2]
        z2 = RBFNetwork.grid([0, 0], [5, 5], 5, 1.5)
        return avsc_design(kind, [z1, z2], tau=0.02, integral_gain=kI,
                           **gains)
    z2 = RBFNetwork.grid([-1] * 4, [3] * 4, 3, 1.5)     # [x1, x2, psi_1, y_d]
    return avsc_design(kind, [z1, z2], integral_gain=kI, **gains)


def _cstr_output_design(kind="dsc", integral=False):
    # the design for the chain y, y' (only y = x_1 measured): Z_1 as the
    # full-state design's, Z_2 on the chain's box (y in [0.2, 0.7], |y'| <=
    # 0.3; [y, y', psi_1, y_d] without filters); step 2 drives y'' through
    # a small dF/du (about 0.1): a larger k_2. (k_1 = 1, k_2 = 20 track as
    # well without noise, 0.0029, but under the robustness study's 0.5 %
    # noise on y give 0.021 with eps = 0.02; these give 0.0088-0.0092 over
    # noise seeds 0-4, docs/observers.md)
    z1 = _cstr_z1(integral)
    if kind_named(kind).filtered:
        z2 = RBFNetwork.grid([0.2, -0.3], [0.7, 0.3], 5, 0.15)
        extra = dict(tau=0.02)
    else:
        z2 = RBFNetwork.grid([0.2, -0.3, 0, 0.3], [0.7, 0.3, 1, 0.6], 3,
                             0.3)
        extra = {}
    return avsc_design(kind, [z1, z2], k=[2.0, 30.0], gamma=0.05,
                       sigma=0.05, delta=0.05,
                       integral_gain=1.0 if integral else None, **extra)


#: The high-gain observer of y and y' for the CSTR (its peaking saturated
#: at 1 and 0.3, beyond y in [0.3, 0.6] and |y'| < 0.1 on the reference).
#: Fast (eps = 0.004, error poles at -250 rad/s, five times the noise's
#: band): a slower one lags the unknown y'' inside step 2 (with k = (1, 20)
#: and eps = 0.02 u peaks at 117 under noise against 21-24 here, and eps >=
#: 0.03 diverges; with these gains 0.03 gives 0.039, 0.05 diverges)
_CSTR_OBSERVER = {"type": "high_gain", "n": 2, "epsilon": 0.004,
                  "bounds": [1.0, 0.3]}


def _third_order_design(kind):
    gains = dict(k=3.0, gamma=0.5, sigma=0.05, delta=0.05)
    z1 = RBFNetwork.grid([-1.5] * 2, [1.5] * 2, 5, 1.0)
    if kind_named(kind).filtered:          # Z_i = [x_1..x_i]
        nets = [z1, RBFNetwork.grid([-2] * 2, [2] * 2, 5, 1.5),
                RBFNetwork.grid([-3] * 3, [3] * 3, 4, 2.0)]
        # tau_2 = 0.01 cannot follow alpha_2: u chatters (methods.md 7)
        return avsc_design(kind, nets, tau=(0.01, 0.001), **gains)
    nets = [z1, RBFNetwork.grid([-2] * 4, [2] * 4, 3, 1.5),
            RBFNetwork.grid([-3] * 6, [3] * 6, 2, 2.0)]   # 3^6 costs 8x
    return avsc_design(kind, nets, **gains)


def _third_order_output_design(kind):
    # the design for the chain y, y', y'' (only y = x_1 measured), on the
    # chain's box [-1, 1] (y, y', y'' of 0.5 sin t are within 0.5). The
    # unknown F = y^(3) grows with u as (1 + 3 x_2^2/5)(1 + 3 x_3^2/7)(1 + 3
    # u^2/7), and the start-up peaking of the observer (its y'' estimate
    # at its bound) drives u: a small k_3, and psi_3 adapted slowly (gamma_3
    # 0.01, sigma_3 0.2); step 1 carries the feedforward of yd', step 2 is
    # all but linear (gamma_2 0.001). Searched by hand over kinds, gains,
    # epsilon and the start (issue 25)
    gains = dict(k=[2.0, 2.5, 1.6], gamma=[0.15, 0.001, 0.01],
                 sigma=[0.05, 0.2, 0.2], delta=[0.07, 0.5, 0.2])
    z1 = RBFNetwork.grid([-1, -1], [1, 1], 5, 0.5)           # [y, yd']
    if kind_named(kind).filtered:                           # [xi_1..xi_i]
        nets = [z1, RBFNetwork.grid([-1, -1], [1, 1], 5, 0.5),
                RBFNetwork.grid([-1] * 3, [1] * 3, 4, 2 / 3)]
        return avsc_design(kind, nets, tau=(0.003, 0.001), **gains)
    # [xi_1, xi_2, psi_1, y_d] and [xi_1, xi_2, xi_3, psi_1, psi_2, y_d]
    nets = [z1, RBFNetwork.grid([-1, -1, 0, -1], [1, 1, 1, 1], 3, 1.0),
            RBFNetwork.grid([-1, -1, -1, 0, 0, -1], [1] * 6, 2, 2.0)]
    return avsc_design(kind, nets, **gains)


def _third_order_observer(epsilon):
    # the high-gain observer of y, y', y'' (saturated at 1, 2 and 2.5: the
    # chain's transient reaches y'' ~ 4.5 and recovers). DSC takes epsilon
    # from 0.0025 to 0.015 (0.02 diverges), backstepping without filters
    # 0.0025 to 0.0065
    return {"type": "high_gain", "n": 3, "epsilon": epsilon,
            "bounds": [1.0, 2.0, 2.5]}


def _cstr(name, description, design, figures, rtol=1e-8, observer=None):
    return Scenario(
        name=name, description=description, plant="cstr", design=design,
        reference="sinusoid",
        reference_params=dict(amplitude=0.1, frequency=0.5, offset=0.4472,
                              order=1),
        x0=(0.3, 1.5), horizon=50.0, transient=20.0, figures=figures,
        rtol=rtol, observer=observer,
        measured=None if observer is None else ("y",))


def _third_order(name, description, design, figures, observer=None):
    return Scenario(
        name=name, description=description, plant="third_order",
        design=design, reference="sinusoid",
        reference_params=dict(amplitude=0.5, frequency=1.0, order=1),
        x0=(0.2, 0.0, 0.0), horizon=30.0, transient=10.0, figures=figures,
        observer=observer, measured=None if observer is None else ("y",))


def scenarios():
    """The chapter 2-4 scenarios, in thesis order.

    Returns
    -------
    list of Scenario
    """
    return [
        _third_order("third-order-decoupled",
                     "third-order plant, decoupled backstepping (ch. 2)",
                     _third_order_design("decoupled"), "2.2-2.4"),
        _cstr("cstr-decoupled", "CSTR, decoupled backstepping (ch. 2)",
              _cstr_design("decoupled"), "2.5-2.9"),
        _third_order("third-order-coupled",
                     "third-order plant, coupled backstepping (ch. 3)",
                     _third_order_design("coupled"), "3.1-3.4"),
        _cstr("cstr-coupled", "CSTR, coupled backstepping (ch. 3)",
              _cstr_design("coupled"), "3.5-3.9"),
        _cstr("cstr-coupled-large-gains",
              "CSTR, coupled backstepping with large gains (ch. 3)",
              _cstr_design("coupled", _CSTR_LARGE_GAINS), "3.10-3.15",
              # u chatters at the solver's scale: CVODES stops at 1e-8,
              # its energy converges at 1e-10 (277040; 277037 by LSODA
              # at 1e-9)
              rtol=1e-10),
        _cstr("cstr-coupled-integral",
              "CSTR, coupled backstepping with integral action (ch. 3)",
              _cstr_design("coupled", integral=True), "3.16-3.20"),
        _third_order("third-order-dsc",
                     "third-order plant, dynamic surface control (ch. 4)",
                     _third_order_design("dsc"), "4.1-4.5"),
        _cstr("cstr-dsc", "CSTR, dynamic surface control (ch. 4)",
              _cstr_design("dsc"), "4.6-4.11"),
        _cstr("cstr-dsc-integral",
              "CSTR, dynamic surface control with integral action (ch. 4)",
              _cstr_design("dsc", integral=True), "4.12-4.16"),
        _cstr("cstr-dsc-output",
              "CSTR, DSC from y alone through a high-gain observer",
              _cstr_output_design(), "", observer=_CSTR_OBSERVER),
        _cstr("cstr-decoupled-output",
              "CSTR, decoupled backstepping from y alone (observer)",
              _cstr_output_design("decoupled"), "", observer=_CSTR_OBSERVER),
        _cstr("cstr-coupled-output",
              "CSTR, coupled backstepping from y alone (observer)",
              _cstr_output_design("coupled"), "", observer=_CSTR_OBSERVER),
        _third_order("third-order-dsc-output",
                     "third-order plant, DSC from y alone (observer)",
                     _third_order_output_design("dsc"), "",
                     observer=_third_order_observer(0.01)),
        _third_order("third-order-decoupled-output",
                     "third-order plant, decoupled backstepping from y "
                     "alone (observer)",
                     _third_order_output_design("decoupled"), "",
                     observer=_third_order_observer(0.005)),
        _third_order("third-order-coupled-output",
                     "third-order plant, coupled backstepping from y alone "
                     "(observer)",
                     _third_order_output_design("coupled"), "",
                     observer=_third_order_observer(0.005)),
        _cstr("cstr-dsc-integral-output",
              "CSTR, DSC with integral action from y alone (observer)",
              _cstr_output_design("dsc", integral=True), "",
              observer=_CSTR_OBSERVER),
    ]

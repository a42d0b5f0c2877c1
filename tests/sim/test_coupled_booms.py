"""End-to-end checks of the boom-root strains of the coupled simulator (hexfdi.sim.simulate).

Every expected value comes from an independent reference, not from the simulator itself:
Euler–Bernoulli cantilever statics (tip force, tip moment, own weight; physics-reference §3.4),
the quasi-steady trim (hexfdi.sim.trim, a separate solver from the time loop), and the paper's
Fig. 5 / Fig. 8 statements. Sensor noise is off unless a test needs it, so the tolerances are
set by the physics (the documented Ritz offset of 0.49 µε, settling) and not by noise.

Strain tare (sim.sensors.tare, default true; hexfdi/sim/simulate.py): the gauges are zeroed on
level ground with the booms carrying their own and the tip weight, so a tared record reads the
rotor-load strain alone, −T·L·(a/2)/EI in hover, and ≈ 0 on a failed rotor's boom (Fig. 8).
The untared physics (weight relief 26 / 45 / 63 µε) is pinned by one run with tare = false.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from hexfdi.config import compose, sim_params
from hexfdi.sim.boom import (
    BoomParams,
    boom_generalised_forces,
    initial_state,
    pack_boom,
    root_strain,
)
from hexfdi.sim.simulate import simulate

G = 9.81
UE = 1e-6  # one microstrain
NOISE_OFF = ["sim.sensors.strain_noise=0", "sim.sensors.accel_noise=0", "sim.sensors.gyro_noise=0",
             "sim.sensors.tip_accel_noise=0"]
STRAIN = [f"strain_out_{i}" for i in range(1, 7)]
THRUST = [f"thrust_{i}" for i in range(1, 7)]
OMEGA = [f"omega_{i}" for i in range(1, 7)]
_SIM = sim_params(compose())  # the default configuration: paper Table 5 + our tip mass
BOOM = BoomParams.from_config(_SIM.boom, _SIM.vehicle)
KAPPA = BOOM.outer / 2.0 / BOOM.EI  # root strain per N m of root bending moment, (a/2)/EI


def run(*overrides: str):
    return simulate(compose(list(overrides) + NOISE_OFF))


# ------------------------------------------------------------------------------------------------
# independent reference: exact Euler–Bernoulli statics of one cantilever boom
# ------------------------------------------------------------------------------------------------


def cantilever_root_strain(thrust, tip_moment_w=0.0, f_z=-G, boom=BOOM):
    """Out-of-plane root strain ε = (a/2)·M_root/EI of a clamped boom (exact, statics).

    Root moment about the bending axis: tip force (−T + M_t·(−f_z))·L, tip moment, and the
    boom's own distributed weight −m′ f_z over L (lever L/2); f_z is the body-z specific force
    (−g in level flight), so weight acts along +z (down) and relieves the thrust strain.
    """
    tip_force = -np.asarray(thrust, float) - boom.tip_mass * f_z
    m_root = (tip_force * boom.length + tip_moment_w
              - boom.mass_per_length * f_z * boom.length**2 / 2.0)
    return m_root * KAPPA


def ritz_offset(f_z=-G, boom=BOOM):
    """The Ritz basis (ξ², ξ³) resolves a uniform load's root curvature as 5/12 qL² instead of
    1/2 qL² (hexfdi/sim/boom.py docstring): an offset of +(1/12) m′ f_z L²·(a/2)/EI."""
    return (1.0 / 12.0) * boom.mass_per_length * f_z * boom.length**2 * KAPPA


RITZ_OFFSET = ritz_offset()
# ground tare: the strain of the boom at rest on level ground, gravity only (Ritz model)
TARE = float(cantilever_root_strain(0.0)) + RITZ_OFFSET


def tared_strain(thrust, tip_moment_w=0.0, f_z=-G):
    """Root strain of the (Ritz) boom in flight, minus the ground tare (simulate.py)."""
    return cantilever_root_strain(thrust, tip_moment_w, f_z) + ritz_offset(f_z) - TARE


def test_ritz_offset_is_the_documented_half_microstrain():
    assert RITZ_OFFSET == pytest.approx(-0.49 * UE, abs=0.01 * UE)


def tip_moment_w(rotor_loads: np.ndarray) -> np.ndarray:
    """Hub moment component that bends boom b out of plane: −M·e_v, e_v = (−sin β, cos β, 0)."""
    beta = np.arange(6) * np.pi / 3.0
    return -(-np.sin(beta) * rotor_loads[:, 3] + np.cos(beta) * rotor_loads[:, 4])


# ------------------------------------------------------------------------------------------------
# shared simulations (module scope: each scenario is flown once)
# ------------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def hover():
    """Healthy hover in calm air at 2, 3, 4 kg (speed 0 is a schedule point), tared gauges."""
    return {w: run(f"sim.flight.weight={w}", "sim.flight.speed=0", "sim.duration=4",
                   "sim.sensors.tare=true") for w in (2.0, 3.0, 4.0)}


@pytest.fixture(scope="module")
def hover_untared():
    return run("sim.flight.weight=2", "sim.flight.speed=0", "sim.duration=4",
               "sim.sensors.tare=false")


@pytest.fixture(scope="module")
def forward_all():
    """Healthy calm-air level flight at the paper's Fig. 5 states (4, 8) m/s × (2, 4) kg, the
    booms loaded by every hub load (sim.boom.tip_loads = all)."""
    return {(V, w): run(f"sim.flight.weight={w}", f"sim.flight.speed={V}", "sim.duration=4",
                        "sim.boom.tip_loads=all")
            for V in (4.0, 8.0) for w in (2.0, 4.0)}


@pytest.fixture(scope="module")
def forward_thrust():
    """The same flights, the booms loaded by the thrust alone (the default, tip_loads = thrust)."""
    return {(V, w): run(f"sim.flight.weight={w}", f"sim.flight.speed={V}", "sim.duration=4")
            for V in (4.0, 8.0) for w in (2.0, 4.0)}


@pytest.fixture(params=["all", "thrust"])
def forward(request, forward_all, forward_thrust):
    """Both boom loadings; the tests that need one of them take its fixture."""
    return forward_all if request.param == "all" else forward_thrust


# ------------------------------------------------------------------------------------------------
# (1) hover: ε = −T·L·(a/2)/EI, net of the boom and tip weight when untared
# ------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("weight,table_ue", [(2.0, 37.0), (3.0, 56.0), (4.0, 75.0)])
def test_hover_tared_root_strain_is_minus_thrust_times_L_a_over_2EI(hover, weight, table_ue):
    df = hover[weight]
    eps = df[STRAIN].mean().to_numpy()
    T = df[THRUST].mean().to_numpy()
    # hover thrust carries the weight: 6 T = m g (momentum balance of the steady record)
    assert T.sum() == pytest.approx(weight * G, rel=1e-4)
    # level hover feels the same gravity as the ground tare, so only the tip thrust is left,
    # for which the Ritz basis holds the exact cantilever solution (3ξ² − ξ³)
    assert np.allclose(eps, -T * BOOM.length * KAPPA, atol=0.02 * UE)
    assert np.allclose(eps, tared_strain(T), atol=0.02 * UE)
    # physics-reference §3.4: thrust alone 37 / 56 / 75 µε
    assert np.allclose(-eps / UE, table_ue, atol=1.0)
    # calm hover is steady: the 10 Hz record does not drift or ring
    assert df[STRAIN].std().max() < 0.01 * UE


def test_hover_untared_strain_is_net_of_the_boom_and_tip_weight(hover_untared, hover):
    df = hover_untared
    eps = df[STRAIN].mean().to_numpy()
    exact = cantilever_root_strain(df[THRUST].mean().to_numpy())
    # exact Euler–Bernoulli within the documented Ritz offset, and equal to it once corrected
    assert np.allclose(eps, exact, atol=0.6 * UE)
    assert np.allclose(eps, exact + RITZ_OFFSET, atol=0.02 * UE)
    # physics-reference §3.4 table, net of the tip and boom weight: 26 µε at 2 kg
    assert np.allclose(-eps / UE, 26.0, atol=1.0)
    # the tare is the weight-only strain of the boom module, +10.8 µε, on every gauge
    shift = eps - hover[2.0][STRAIN].mean().to_numpy()
    assert np.allclose(shift, weight_only_strain_from_boom_module(), atol=1e-3 * UE)
    assert np.allclose(shift, TARE, atol=1e-3 * UE)


# ------------------------------------------------------------------------------------------------
# (2) forward flight: paper Fig. 5 pattern and cantilever statics of the trim loads
# ------------------------------------------------------------------------------------------------


def test_forward_flight_mean_level_is_set_by_the_weight(forward):
    for V in (4.0, 8.0):
        light = forward[(V, 2.0)][STRAIN].mean().mean()
        heavy = forward[(V, 4.0)][STRAIN].mean().mean()
        assert heavy < light < 0.0  # more weight ⇒ more thrust ⇒ more negative (paper Fig. 5)
        # the six-boom mean is the hover value of that weight to within the hub-moment share:
        # Σ T ≈ m g / cos θ, and the hub moments nearly cancel in the mean
        for w, mean in ((2.0, light), (4.0, heavy)):
            assert mean == pytest.approx(tared_strain(w * G / 6), rel=0.02)


def test_forward_flight_spread_between_booms_grows_with_speed_when_hub_moments_bend_them(
        forward_all):
    """The skewed wake's hub moments grow with speed; with them on the booms the spread of the
    six strains grows by more than 30 % from 4 to 8 m/s (the thrust alone: see the statics test
    below, which pins both loadings)."""
    for w in (2.0, 4.0):
        spread = {V: np.ptp(forward_all[(V, w)][STRAIN].mean().to_numpy()) for V in (4.0, 8.0)}
        assert spread[8.0] > 1.3 * spread[4.0] > 0.0


def test_forward_flight_rear_booms_strain_more_when_the_trim_runs_rear_rotors_faster(forward):
    for (V, w), df in forward.items():
        omega = df[OMEGA].mean().to_numpy()
        eps = df[STRAIN].mean().to_numpy()
        front, rear = [0, 1, 5], [2, 3, 4]  # booms 1, 2, 6 and 3, 4, 5
        assert omega[rear].mean() > omega[front].mean(), (V, w)  # physics-ref §5: ΩP < 0
        assert eps[rear].mean() < eps[front].mean(), (V, w)


@pytest.mark.parametrize("tip_loads", ["all", "thrust"])
def test_forward_flight_strain_is_cantilever_statics_of_the_trim_rotor_loads(
        tip_loads, forward_all, forward_thrust):
    """Each boom: thrust, hub moment (tip_loads = all; none with thrust) and weight of the
    quasi-steady trim, through exact statics.

    The trim comes from the steady-inflow solver (hexfdi.sim.trim), not from the time loop; the
    hub moments (skewed wake) are what makes booms 3 and 5 differ although T_3 = T_5.
    """
    from hexfdi.sim.quasi_steady import QuasiSteadyVehicle
    from hexfdi.sim.trim import solve_trim

    flights = forward_all if tip_loads == "all" else forward_thrust
    for (V, w), df in flights.items():
        sim = sim_params(compose([f"sim.flight.weight={w}", f"sim.flight.speed={V}"]))
        trim = solve_trim(QuasiSteadyVehicle(sim, w), V)
        loads = trim.loads.rotor_loads
        f_z = -G * math.cos(trim.phi) * math.cos(trim.theta)
        m_w = tip_moment_w(loads) if tip_loads == "all" else 0.0
        ref = tared_strain(loads[:, 6], m_w, f_z)
        eps = df[STRAIN].mean().to_numpy()
        assert np.allclose(df[THRUST].mean().to_numpy(), loads[:, 6], rtol=1e-4), (V, w)
        assert np.allclose(eps, ref, atol=0.05 * UE), (V, w, eps / UE, ref / UE)


# ------------------------------------------------------------------------------------------------
# (3) complete failure of rotor 1: boom 1 carries only its own and the tip weight (Fig. 8)
# ------------------------------------------------------------------------------------------------


def weight_only_strain_from_boom_module() -> float:
    """Static root strain of a boom with no rotor load in level flight, from hexfdi.sim.boom."""
    pk = pack_boom(BOOM, 1e-3)
    Q = np.zeros(24)
    boom_generalised_forces(np.zeros((6, 8)), np.array([0.0, 0.0, -G]), np.zeros(3), np.zeros(3),
                            pk.geom, pk.modal, Q)
    eo, ei = np.zeros(6), np.zeros(6)
    root_strain(initial_state(Q, pk.modal), pk.modal, eo, ei)
    return float(eo[0])


@pytest.fixture(scope="module")
def rotor1_failed():
    # 2 kg, 6 m/s (3 kg is flown in test_disturbance_response.py; the Fig. 8 state in the slow
    # test below)
    return run("sim.flight.weight=2", "sim.flight.speed=6", "sim.duration=8", "sim/fault=rotor",
               "sim.fault.rotor=1", "sim.fault.degradation=1.0", "sim.fault.onset=2")


def test_failed_rotor_boom_strain_falls_to_zero_within_the_weight_residual(rotor1_failed):
    df = rotor1_failed
    # with T = 0 the boom carries its weight only: exact (M_t g L + m′ g L²/2)(a/2)/EI
    # = +11.3 µε, Ritz +10.8 µε — which the ground tare removes. What remains is the change of
    # the weight load in flight, (f_z/(−g) − 1)·tare, from the attitude and heave accelerations
    ritz = weight_only_strain_from_boom_module()
    assert ritz == pytest.approx(float(cantilever_root_strain(0.0)) + RITZ_OFFSET, abs=1e-12)
    assert ritz == pytest.approx(TARE, abs=1e-12)
    post = df[df.t > 4.0]
    assert np.all(post["thrust_1"] == 0.0) and np.all(post["omega_1"] < 1.0)
    eps1 = post["strain_out_1"].to_numpy()
    fz_dev = np.abs(post["acc_z"].to_numpy() / -G - 1.0).max()
    assert np.all(np.abs(eps1) <= (fz_dev + 0.05) * ritz + 0.1 * UE)
    # the step is the thrust share removed: +T_1·L·(a/2)/EI (plus rotor 1's small hub moment)
    pre = df[df.t < 2.0]
    step = eps1.mean() - pre["strain_out_1"].mean()
    assert step == pytest.approx(pre["thrust_1"].mean() * BOOM.length * KAPPA, rel=0.1)


@pytest.mark.slow
def test_rotor2_complete_failure_at_fig8_state_keeps_flying_and_boom2_unloads():
    """Paper Fig. 8 bottom: 100 % degradation of rotor 2 at 7 m/s, 4 kg."""
    df = run("sim.flight.weight=4", "sim.flight.speed=7", "sim.duration=10", "sim/fault=rotor",
             "sim.fault.rotor=2", "sim.fault.degradation=1.0", "sim.fault.onset=2")
    assert np.abs(df[["phi", "theta"]].to_numpy()).max() < 0.5
    assert np.abs(df["psi"].to_numpy()).max() < 1.5
    post = df[df.t > 6.0]["strain_out_2"].to_numpy()
    assert np.allclose(post, 0.0, atol=0.1 * weight_only_strain_from_boom_module())


# ------------------------------------------------------------------------------------------------
# (4) integrator: half the step changes the 10 Hz strain by < 1 % of the signal
# ------------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def step_pair():
    """A deterministic transient (abrupt 50 % rotor-2 fault and a side gust), noise off."""
    common = ("sim.flight.weight=3", "sim.flight.speed=6", "sim.duration=4", "sim/fault=rotor",
              "sim.fault.rotor=2", "sim.fault.degradation=0.5", "sim.fault.onset=1",
              "sim/gust=one_minus_cosine", "sim.gust.magnitude=5", "sim.gust.direction=[1,1,0]",
              "sim.gust.start=0.5", "sim.gust.rise=1", "sim.gust.hold=1", "sim.gust.fall=1")
    return (run(*common, "sim.integrator.dt=0.002"), run(*common, "sim.integrator.dt=0.001"))


def test_half_step_run_changes_root_strain_by_less_than_one_percent(step_pair):
    coarse, fine = step_pair
    assert np.array_equal(coarse["t"], fine["t"])
    signal = np.abs(fine[STRAIN].to_numpy()).mean()
    diff = np.abs(coarse[STRAIN].to_numpy() - fine[STRAIN].to_numpy())
    # the transient is real: the faulted boom moves by many times the tolerance
    assert np.ptp(fine["strain_out_2"]) > 10 * 0.01 * signal
    assert diff.max() < 0.01 * signal


# ------------------------------------------------------------------------------------------------
# (5) sign: more thrust ⇒ more negative strain
# ------------------------------------------------------------------------------------------------


def test_more_thrust_gives_more_negative_strain(hover, step_pair):
    # across weights (hover): strain strictly decreasing in thrust
    T = np.array([hover[w][THRUST].mean().mean() for w in (2.0, 3.0, 4.0)])
    e = np.array([hover[w][STRAIN].mean().mean() for w in (2.0, 3.0, 4.0)])
    assert np.all(np.diff(T) > 0) and np.all(np.diff(e) < 0) and np.all(e < 0)
    # slope dε/dT = −L·(a/2)/EI exactly (the weight terms do not depend on T)
    slope = np.polyfit(T, e, 1)[0]
    assert slope == pytest.approx(-BOOM.length * KAPPA, rel=1e-6)
    # in time, on every boom, through a fault and a gust: thrust up ⇔ strain down. (Across booms
    # of one record the hub moments reorder the strains, see the trim-statics test above.)
    _, fine = step_pair
    for k in range(1, 7):
        assert np.corrcoef(fine[f"thrust_{k}"], fine[f"strain_out_{k}"])[0, 1] < -0.95, k

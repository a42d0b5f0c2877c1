"""End-to-end response of the coupled simulator to gusts, rotor faults and Dryden turbulence.

References are independent of the time loop: the quasi-steady trim (hexfdi.sim.trim) at the
airspeed the gust imposes, the trim of the *faulted* vehicle (same trim solver, mixer rows scaled
by 1 − d), the closed-loop modes of the controller design model, and Galilean invariance (a
steady wind W on a vehicle holding ground speed V is still air at airspeed V − W).

Gust sign convention (hexfdi.sim.atmosphere, physics-reference §2.1): ``sim.gust.direction`` is
the direction the *air moves* in earth axes; the hub airspeed is v_b − C_be·v_gust. So
direction [−1, 0, 0] is a headwind for a vehicle flying north (+X): airspeed 5.5 + 10 m/s.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pandas as pd
import pytest

from hexfdi.config import compose, sim_params
from hexfdi.sim.simulate import SimulationDiverged, simulate

G = 9.81
UE = 1e-6
NOISE_OFF = ["sim.sensors.strain_noise=0", "sim.sensors.accel_noise=0", "sim.sensors.gyro_noise=0",
             "sim.sensors.tip_accel_noise=0"]
STRAIN = [f"strain_out_{i}" for i in range(1, 7)]
OMEGA = [f"omega_{i}" for i in range(1, 7)]
GUST = ["sim/gust=one_minus_cosine", "sim.gust.magnitude=10"]
V_GUST, W_GUST = 5.5, 3.0  # Appendix B: commanded 5.5 m/s; 3 kg chosen


def run(*overrides: str, noise: bool = False):
    return simulate(compose(list(overrides) + ([] if noise else NOISE_OFF)))


def window(df, t0: float, t1: float) -> pd.DataFrame:
    return df[(df.t > t0 + 1e-9) & (df.t <= t1 + 1e-9)]


def quasi_steady(weight: float):
    from hexfdi.sim.quasi_steady import QuasiSteadyVehicle

    sim = sim_params(compose([f"sim.flight.weight={weight}"]))
    return sim, QuasiSteadyVehicle(sim, weight)


def trim_theta(weight: float, airspeed: float) -> float:
    """Still-air trim pitch at this airspeed (continuation from hover up to it)."""
    from hexfdi.sim.trim import solve_trim_sweep

    _, qs = quasi_steady(weight)
    speeds = sorted({*np.arange(0.0, airspeed, 2.0), airspeed})
    return solve_trim_sweep(qs, speeds)[-1].theta


def u_loop_bandwidth(weight: float, speed: float) -> tuple[float, float]:
    """|λ| and −Re λ of the slowest closed-loop mode dominated by u or ∫e_u (design model)."""
    from hexfdi.sim.controller import augment, design_schedule, mode_table

    sim, _ = quasi_steady(weight)
    s = design_schedule(sim)
    i = int(np.argmin(np.abs(s.speeds - speed)))
    b = int(np.argmin(np.abs(s.weights - weight)))
    Aa, Ba = augment(s.A[i, b], s.B[i, b], sim.rotor.tau_motor)
    modes = [e for e, name in mode_table(Aa - Ba @ s.K[i, b]) if name in ("u", "int_u")]
    slow = min(modes, key=abs)
    return abs(slow), -slow.real


# ------------------------------------------------------------------------------------------------
# (6) 1-cosine gusts at 5.5 m/s, 3 kg, calm air (paper Appendix B, Figs. 6, 15, 16)
# ------------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def head_on():
    return run(f"sim.flight.speed={V_GUST}", f"sim.flight.weight={W_GUST}", "sim.duration=12",
               *GUST, "sim.gust.direction=[-1,0,0]")


@pytest.fixture(scope="module")
def tail_gust():
    return run(f"sim.flight.speed={V_GUST}", f"sim.flight.weight={W_GUST}", "sim.duration=10",
               *GUST, "sim.gust.direction=[1,0,0]")


@pytest.fixture(scope="module")
def side_gust():
    return run(f"sim.flight.speed={V_GUST}", f"sim.flight.weight={W_GUST}", "sim.duration=10",
               *GUST, "sim.gust.direction=[0,1,0]")


def test_head_on_gust_pitch_tends_to_the_trim_at_the_gust_airspeed(head_on):
    """Hold phase (4–6 s): the vehicle holds 5.5 m/s over ground in a 10 m/s headwind, i.e. flies
    at 15.5 m/s airspeed, so θ approaches the still-air trim at 15.5 m/s — *more* nose-down."""
    theta_cmd = trim_theta(W_GUST, V_GUST)
    theta_air = trim_theta(W_GUST, V_GUST + 10.0)
    pre = window(head_on, 1.0, 2.0)["theta"].mean()
    hold = window(head_on, 4.5, 6.0)["theta"].mean()
    assert pre == pytest.approx(theta_cmd, abs=2e-4)
    assert hold < pre  # more nose-down
    assert hold == pytest.approx(theta_air, abs=0.25 * abs(theta_air - theta_cmd))
    assert window(head_on, 10.0, 12.0)["theta"].mean() == pytest.approx(pre, abs=0.01)


def test_head_on_gust_speed_error_is_bounded_by_the_drag_step_over_the_u_bandwidth(head_on):
    # disturbance: the extra horizontal force of the trim at 15.5 m/s airspeed, per unit mass
    da = G * (math.tan(-trim_theta(W_GUST, V_GUST + 10.0)) - math.tan(-trim_theta(W_GUST, V_GUST)))
    omega_u, sigma_u = u_loop_bandwidth(W_GUST, V_GUST)
    err = head_on["u"].to_numpy() - V_GUST
    assert 0.05 < np.abs(err).max() < da / omega_u  # it is disturbed, and held
    # after the gust the error decays with the u-loop: within 0.2 m/s 3 s after it ends
    assert np.abs(window(head_on, 11.0, 12.0)["u"] - V_GUST).max() < 0.2
    assert sigma_u > 0.3


def test_gust_along_the_flight_reproduces_the_papers_fig15_description(tail_gust, head_on):
    """Paper App. B: the gust "effectively increases the flight speed", the controller *reduces*
    the nose-down pitch, rotor 1 speeds up and rotor 4 slows down. With a ground-speed-holding
    controller that is the response to air moving *with* the flight ([+1, 0, 0]); the headwind
    [−1, 0, 0] gives the opposite (test above). See the report: the paper's "10(−î)" label and
    this description agree only if its gust vector is the wind's origin or its controller holds
    airspeed."""
    pre = window(tail_gust, 1.0, 2.0)
    hold = window(tail_gust, 4.5, 6.0)
    assert hold["theta"].mean() > pre["theta"].mean() + 0.03  # nose-down pitch decreases
    assert hold["omega_1"].mean() > pre["omega_1"].mean()
    assert hold["omega_4"].mean() < pre["omega_4"].mean()
    # and the headwind does the mirror image on rotors 1 and 4 relative to each other
    pre_h, hold_h = window(head_on, 1.0, 2.0), window(head_on, 4.5, 6.0)
    d1 = hold_h["omega_1"].mean() - pre_h["omega_1"].mean()
    d4 = hold_h["omega_4"].mean() - pre_h["omega_4"].mean()
    assert d1 < d4


def test_side_gust_rolls_the_vehicle_into_the_wind_by_the_trim_tilt_of_the_airspeed(side_gust):
    """Air moving +Y (from the left) at 10 m/s: airspeed (5.5, −10) m/s in body axes. Thrust
    tilts towards where the air comes from (front-left): φ < 0. A hexacopter's trim tilt hardly
    depends on the direction of flight, so the tilt magnitude ≈ |θ_trim(|V_air|)|."""
    pre = window(side_gust, 1.0, 2.0)
    hold = window(side_gust, 4.5, 6.0)
    v_air = math.hypot(V_GUST, 10.0)
    tilt_ref = abs(trim_theta(W_GUST, v_air))
    dphi = hold["phi"].mean() - pre["phi"].mean()
    assert dphi < -0.5 * tilt_ref * 10.0 / v_air  # rolls left, into the wind
    tilt = math.hypot(hold["phi"].mean(), hold["theta"].mean())
    assert tilt == pytest.approx(tilt_ref, rel=0.3)
    assert abs(window(side_gust, 9.0, 10.0)["phi"].mean() - pre["phi"].mean()) < 0.03
    assert np.abs(side_gust["v"]).max() < 1.0  # lateral speed held


@pytest.mark.parametrize("case", ["tail_gust", "side_gust"])
def test_gust_shifts_the_mean_strains_only_while_it_lasts(case, request):
    """Paper Fig. 6: a clear change of the window means during the steady gust (4–6 s), back to
    the pre-gust level after it (contrary to a fault, which stays). (A head-on gust at this
    state changes the collective only, −0.5 µε on every boom with thrust-only booms.)"""
    df = request.getfixturevalue(case)
    t_end = df.t.iloc[-1]
    pre = window(df, 1.0, 2.0)[STRAIN].mean().to_numpy()
    hold = window(df, 4.0, 6.0)[STRAIN].mean().to_numpy()
    after = window(df, t_end - 1.0, t_end)[STRAIN].mean().to_numpy()
    shift = np.abs(hold - pre).max()
    assert shift > 2.0 * UE  # ≫ the 0.5 µε gauge noise
    assert np.abs(after - pre).max() < 0.15 * shift


def test_fig11b_gust_changes_each_boom_strain_as_its_rotor_speed_changes(tail_gust):
    """Paper Appendix B on Fig. 15's gust: "the speed of rotor 1 increases, and that of rotor 4
    decreases, indicated by the change in the mean value of strain evident in Fig. 11b". With the
    thrust alone on the booms (the default, conf/fidelity/decisions.md H5) every boom's strain
    change has the sign of −Δω (more thrust, more negative strain) and the extremes are booms 1
    and 4. Measured (this fixture, 5.5 m/s, 3 kg, µε): −7.22, −3.54, +3.83, +7.53, +3.83, −3.54
    for Δω = +42, +23, −14, −33, −14, +23 rad/s; with every hub load on the booms (tip_loads =
    all) −3.22, −4.42, +4.71, +3.46, −1.10, +1.35: boom 2, not 1, would show the largest rise."""
    pre, hold = window(tail_gust, 1.0, 2.0), window(tail_gust, 4.0, 6.0)
    d_eps = (hold[STRAIN].mean() - pre[STRAIN].mean()).to_numpy()
    d_om = (hold[OMEGA].mean() - pre[OMEGA].mean()).to_numpy()
    assert d_om[0] > 10.0 and d_om[3] < -10.0  # rotor 1 faster, rotor 4 slower
    assert np.all(np.sign(d_eps) == -np.sign(d_om))
    assert int(np.argmin(d_eps)) == 0 and int(np.argmax(d_eps)) == 3
    assert np.abs(d_eps).max() > 2.0 * UE


# ------------------------------------------------------------------------------------------------
# (7) vertical 10 m/s gusts: vortex-ring / windmill-brake inflow territory
# ------------------------------------------------------------------------------------------------


def heave_bandwidth(weight: float, speed: float) -> float:
    """|λ| of the heave pair (w- or Z-dominated, the faster of the two, below the attitude
    modes) of the controller design model, rad/s: 3.2 at 2 kg, 2.7 at 4 kg."""
    from hexfdi.sim.controller import augment, design_schedule, mode_table

    sim, _ = quasi_steady(weight)
    s = design_schedule(sim)
    i = int(np.argmin(np.abs(s.speeds - speed)))
    b = int(np.argmin(np.abs(s.weights - weight)))
    Aa, Ba = augment(s.A[i, b], s.B[i, b], sim.rotor.tau_motor)
    modes = mode_table(Aa - Ba @ s.K[i, b])
    return max(abs(e) for e, name in modes if name in ("w", "Z") and abs(e) < 10.0)


def vertical_gust_accel(weight: float, speed: float, z: float) -> float:
    """Heave disturbance of the full gust: change of the vertical specific force at the trim
    rotor speeds when the air moves 10 m/s along earth ±z (quasi-steady inflow), m/s²."""
    from hexfdi.sim.trim import solve_trim

    _, qs = quasi_steady(weight)
    tr = solve_trim(qs, speed)
    x = tr.x12.copy()
    x[8] -= 10.0 * z  # hub airspeed v_b − v_gust, body ≈ earth z at the trim's 2–5° pitch
    return (qs.loads(x, tr.omega).force_b[2] - tr.loads.force_b[2]) / weight


VERTICAL = [(w, z) for w in (2.0, 4.0) for z in (1.0, -1.0)]


@pytest.fixture(scope="module")
def vertical_gusts():
    # compressed 1-cosine (rise 1 s, hold 2 s, fall 1 s from 1 s) to keep the suite short; the
    # full paper timing runs in the slow test below
    out = {}
    for w, z in VERTICAL:
        try:
            out[(w, z)] = run("sim.flight.speed=6", f"sim.flight.weight={w}", "sim.duration=6",
                              *GUST, f"sim.gust.direction=[0,0,{z}]", "sim.gust.start=1",
                              "sim.gust.rise=1", "sim.gust.hold=2", "sim.gust.fall=1")
        except SimulationDiverged as e:
            out[(w, z)] = e
    return out


@pytest.mark.parametrize("weight,z", VERTICAL)
def test_vertical_gust_does_not_diverge_and_altitude_stays_bounded(vertical_gusts, weight, z):
    df = vertical_gusts[(weight, z)]
    assert not isinstance(df, Exception), str(df)
    num = df.drop(columns=["fault_active"]).to_numpy()
    assert np.all(np.isfinite(num))
    # quasi-static heave error of the loop for the full-gust force: Δa/ω_w², doubled for the
    # dynamic overshoot of the heave pair and its integral mode (+k: 9.3 / 5.8 m/s² of lift lost
    # at 2 / 4 kg, −k: 4.0 / 1.8 m/s² gained; ω_w = 3.2 / 2.7 rad/s)
    da = vertical_gust_accel(weight, 6.0, z)
    assert np.sign(da) == z  # +k unloads the rotors (climb-like inflow), −k loads them
    bound = 2.0 * abs(da) / heave_bandwidth(weight, 6.0) ** 2
    dz = np.abs(df["Z"].to_numpy() + 5.0).max()
    assert 0.1 * bound < dz < bound
    assert np.abs(df[["phi", "theta"]].to_numpy()).max() < 0.3
    assert np.all((df[OMEGA].to_numpy() >= 0.0) & (df[OMEGA].to_numpy() <= 940.0 + 1e-9))


@pytest.mark.slow
@pytest.mark.parametrize("weight,z", VERTICAL)
def test_vertical_gust_paper_timing_stays_bounded(weight, z):
    df = run("sim.flight.speed=6", f"sim.flight.weight={weight}", "sim.duration=10", *GUST,
             f"sim.gust.direction=[0,0,{z}]", "sim/turbulence=severe", noise=True)
    assert np.all(np.isfinite(df.drop(columns=["fault_active"]).to_numpy()))
    bound = 2.0 * abs(vertical_gust_accel(weight, 6.0, z)) / heave_bandwidth(weight, 6.0) ** 2
    assert np.abs(df["Z"].to_numpy() + 5.0).max() < bound


# ------------------------------------------------------------------------------------------------
# (8) rotor 1 faults at 6 m/s, 3 kg (paper Fig. 7)
# ------------------------------------------------------------------------------------------------


class FaultedVehicle:
    """The quasi-steady vehicle as the time loop flies it after a fault: the mixer's commands are
    saturated, then multiplied by (1 − d_i) (fault.py), Ω_i = (1 − d_i)·min(Ω_i,cmd, ω_max).
    The trim solver's own bound check sees the commands, which may exceed ω_max on the faulty
    rotor, so it is lifted here; the saturation itself stays in ``actual``."""

    def __init__(self, base, scale):
        from hexfdi.sim.airframe import AP_OMEGA_MAX

        self.base = base
        self.scale = np.asarray(scale, float)
        self.omega_max = float(base.airframe.params[AP_OMEGA_MAX])
        params = base.airframe.params.copy()
        params[AP_OMEGA_MAX] = 1e9
        self.airframe = dataclasses.replace(base.airframe, params=params)

    def actual(self, omega_cmd):
        return self.scale * np.minimum(omega_cmd, self.omega_max)

    def loads(self, x12, omega_cmd):
        return self.base.loads(x12, self.actual(omega_cmd))


def faulted_trim(weight: float, speed: float, rotor: int, d: float):
    """(trim, actual rotor speeds) of the faulted vehicle at this speed, by the trim solver."""
    from hexfdi.sim.trim import solve_trim

    _, qs = quasi_steady(weight)
    healthy = solve_trim(qs, speed)
    scale = np.ones(6)
    scale[rotor - 1] = 1.0 - d
    fv = FaultedVehicle(qs, scale)
    guess = np.concatenate([healthy.controls, [healthy.phi, healthy.theta]])
    ft = solve_trim(fv, speed, guess=guess)
    return ft, fv.actual(ft.omega)


DEGRADATIONS = (0.1, 0.3, 0.5, 0.7)


@pytest.fixture(scope="module")
def rotor1_faults():
    return {d: run("sim.flight.speed=6", "sim.flight.weight=3", "sim.duration=9",
                   "sim/fault=rotor", "sim.fault.rotor=1", f"sim.fault.degradation={d}",
                   "sim.fault.onset=2") for d in DEGRADATIONS}


def test_rotor1_fault_unloads_boom1_and_slows_the_opposite_rotor4(rotor1_faults):
    df = rotor1_faults[0.5]
    pre, post = window(df, 1.0, 2.0), window(df, 8.0, 9.0)
    assert abs(post["strain_out_1"].mean()) < 0.6 * abs(pre["strain_out_1"].mean())
    assert post["omega_4"].mean() < pre["omega_4"].mean() - 50.0  # yaw and pitch balance
    assert np.all(df["fault_active"] == (df.t >= 2.0))


@pytest.mark.parametrize("d", DEGRADATIONS)
def test_post_fault_rotor_speeds_settle_on_the_faulted_trim(rotor1_faults, d):
    """The controller knows nothing of the fault, yet its integrators must find the one steady
    state of the faulted vehicle — which the trim solver computes independently."""
    _, omega = faulted_trim(3.0, 6.0, 1, d)
    post = window(rotor1_faults[d], 8.0, 9.0)  # 6 s after onset: settled to < 0.2 rad/s
    assert np.allclose(post[OMEGA].mean().to_numpy(), omega, rtol=0.01, atol=2.0)


def test_post_fault_boom1_strain_is_monotone_in_the_degradation(rotor1_faults):
    eps1 = np.array([window(rotor1_faults[d], 8.0, 9.0)["strain_out_1"].mean()
                     for d in DEGRADATIONS])
    assert np.all(np.diff(eps1) > 0.5 * UE)  # less negative with every step of d
    assert np.all(eps1 < 0)


def test_post_fault_strains_are_cantilever_statics_of_the_faulted_trim_loads(rotor1_faults):
    """The settled fault levels the regression learns from: boom statics (tip thrust and own
    weight; physics-reference §3.4) of the faulted trim's rotor loads, minus the tare. The booms
    carry the thrust alone (sim.boom.tip_loads = thrust, the default); the hub moments' share
    of the strain is pinned in tests/sim/test_fidelity.py (H5)."""
    from hexfdi.sim.boom import BoomParams

    sim = sim_params(compose())
    bp = BoomParams.from_config(sim.boom, sim.vehicle)
    kappa = bp.outer / 2.0 / bp.EI

    def ritz_strain(thrust, m_tip, f_z):
        # exact root moment; the Ritz (ξ², ξ³) basis takes 5/12 instead of 1/2 of the uniform
        # weight's q L² (boom.py docstring)
        m_root = ((-thrust - bp.tip_mass * f_z) * bp.length + m_tip
                  - (5.0 / 12.0) * bp.mass_per_length * f_z * bp.length**2)
        return m_root * kappa

    tare = ritz_strain(0.0, 0.0, -G)  # gauges zeroed on level ground (sim.sensors.tare)
    for d in (0.1, 0.5):
        ft, _ = faulted_trim(3.0, 6.0, 1, d)
        ld = ft.loads.rotor_loads
        f_z = -G * math.cos(ft.phi) * math.cos(ft.theta)
        ref = ritz_strain(ld[:, 6], 0.0, f_z) - tare
        eps = window(rotor1_faults[d], 8.0, 9.0)[STRAIN].mean().to_numpy()
        assert np.allclose(eps, ref, atol=0.3 * UE), (d, eps / UE, ref / UE)


# Paper Fig. 7 (bottom): 90 % rotor 1 degradation at 6 m/s, 3 kg is part of the training grid
# (d = 0.9 at every state), and mission.md §1 requires flight after complete failure. The faulty
# rotor's command saturates here (the trim needs 1064 rad/s > ω_max), so ω_1 = 0.1·ω_max.


def test_controller_holds_the_vehicle_after_90_percent_rotor1_degradation_at_3kg():
    df = run("sim.flight.speed=6", "sim.flight.weight=3", "sim.duration=9", "sim/fault=rotor",
             "sim.fault.rotor=1", "sim.fault.degradation=0.9", "sim.fault.onset=2")
    assert np.abs(df[["phi", "theta"]].to_numpy()).max() < 0.5
    assert np.abs(df["psi"].to_numpy()).max() < 1.0
    _, omega = faulted_trim(3.0, 6.0, 1, 0.9)
    assert omega[0] == pytest.approx(94.0)  # saturated command × (1 − d)
    assert np.allclose(window(df, 8.0, 9.0)[OMEGA].mean().to_numpy(), omega, rtol=0.01, atol=2.0)


@pytest.mark.slow
def test_post_fault_strain_monotone_over_the_full_degradation_sweep():
    out = []
    for d in (0.1, 0.3, 0.5, 0.7, 0.9):
        df = run("sim.flight.speed=6", "sim.flight.weight=3", "sim.duration=10",
                 "sim/fault=rotor", "sim.fault.rotor=1", f"sim.fault.degradation={d}",
                 "sim.fault.onset=2", "sim/turbulence=severe", noise=True)
        out.append(window(df, 5.0, 10.0)["strain_out_1"].mean())
    assert np.all(np.diff(out) > 0)


# ------------------------------------------------------------------------------------------------
# (9) Dryden turbulence in the loop
# ------------------------------------------------------------------------------------------------

TURB = ("sim.flight.speed=6", "sim.flight.weight=3", "sim.duration=4")


@pytest.fixture(scope="module")
def turbulent():
    return {
        "severe_a": run(*TURB, "sim/turbulence=severe", "sim.seed=7", noise=True),
        "severe_b": run(*TURB, "sim/turbulence=severe", "sim.seed=7", noise=True),
        "severe_other_seed": run(*TURB, "sim/turbulence=severe", "sim.seed=8", noise=True),
        "light": run(*TURB, "sim/turbulence=light", "sim.seed=7", noise=True),
    }


def test_same_seed_reproduces_the_whole_record_bit_for_bit(turbulent):
    pd.testing.assert_frame_equal(turbulent["severe_a"], turbulent["severe_b"], check_exact=True)


def test_different_seed_gives_different_turbulence(turbulent):
    a, b = turbulent["severe_a"], turbulent["severe_other_seed"]
    for c in ("wind_u", "wind_v", "wind_w"):
        assert np.abs(a[c] - b[c]).max() > 0.1 * a[c].std()


def test_severe_turbulence_strains_the_booms_more_than_light(turbulent):
    sev, light = turbulent["severe_a"], turbulent["light"]
    # same seed ⇒ same unit-noise stream; the filters scale with σ ∝ W20 (45 vs 15 kt) and
    # differ only through the airspeed they are evaluated at
    ratio = sev["wind_w"].std() / light["wind_w"].std()
    assert ratio == pytest.approx(3.0, rel=0.15)
    assert np.all(sev[STRAIN].std().to_numpy() > 1.5 * light[STRAIN].std().to_numpy())

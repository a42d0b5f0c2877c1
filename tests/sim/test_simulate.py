"""simulate(): record layout, determinism, divergence and bad-input errors, the CLI stage."""

import numpy as np
import pandas as pd
import pytest

from hexfdi.config import ConfigError, compose
from hexfdi.sim.simulate import SimulationDiverged, simulate
from hexfdi.sim.state import output_columns


@pytest.fixture(scope="module")
def short():
    return simulate(compose(["sim.duration=2", "sim/turbulence=light"]), "test-a")


def test_record_has_the_architecture_columns_at_fs(short):
    assert list(short.columns) == ["t", *output_columns(6)]
    assert np.allclose(short.t, np.arange(1, 21) / 10.0)
    assert short.fault_active.dtype == bool
    # healthy hover-class strain: negative, tens of µε (physics-reference §3.4)
    assert (short.filter(like="strain_out").mean() < -2e-5).all()
    assert np.isfinite(short.drop(columns="fault_active").to_numpy()).all()


def test_same_seed_and_id_reproduce_bit_for_bit(short):
    again = simulate(compose(["sim.duration=2", "sim/turbulence=light"]), "test-a")
    pd.testing.assert_frame_equal(short, again)
    other = simulate(compose(["sim.duration=2", "sim/turbulence=light"]), "test-b")
    assert not np.allclose(short.wind_u, other.wind_u)


def test_divergence_names_time_and_state():
    with pytest.raises(SimulationDiverged, match=r"t = 0\.0040 s: state omega_1"):  # 1st step
        simulate(compose(["sim.duration=1", "sim.integrator.divergence_limit=100"]))


def test_controller_rate_must_divide_the_step():
    with pytest.raises(ConfigError, match="sim.controller.rate"):
        simulate(compose(["sim.duration=1", "sim.controller.rate=300"]))


def test_fault_flag_and_zero_thrust_after_complete_loss():
    df = simulate(compose(["sim.duration=3", "sim/fault=rotor", "sim.fault.rotor=2",
                           "sim.fault.degradation=1.0", "sim.fault.onset=2.0"]))
    assert not df.fault_active[df.t < 2.0].any() and df.fault_active[df.t > 2.0].all()
    assert (df.thrust_2[df.t >= 2.1] == 0.0).all()


def test_run_writes_one_parquet(tmp_path):
    from hexfdi.io import read_scenario_meta
    from hexfdi.stages.simulate import run

    out = tmp_path / "rec.parquet"
    assert run(compose(["sim.duration=1", f"paths.output={out}"])) == 0
    df = pd.read_parquet(out)
    assert len(df) == 10 and df.strain_out_1.dtype == np.float32
    assert read_scenario_meta(out)["speed"] == 6.0


def _boom_constants():
    from hexfdi.config import BoomConfig, VehicleConfig
    from hexfdi.sim.boom import BoomParams

    bp = BoomParams.from_config(BoomConfig(), VehicleConfig())
    return bp, bp.length, bp.outer / 2.0, bp.EI


def test_ground_tare_is_the_static_weight_strain():
    """Closed form (boom.py docstring): tip weight M_t g L exact, the boom's own weight
    m′gL²/2 at the Ritz 5/6 of the exact root moment; times (a/2)/EI. Level: no in-plane part."""
    from hexfdi.config import sim_params
    from hexfdi.sim import pack
    from hexfdi.sim.simulate import ground_tare_strain

    bp, L, half_a, EI = _boom_constants()
    g = 9.81
    expected = (bp.tip_mass * g * L + (5.0 / 6.0) * bp.mass_per_length * g * L**2 / 2.0) \
        * half_a / EI
    eps_out, eps_in = ground_tare_strain(pack.pack_model(sim_params(compose(["sim.duration=1"]))))
    assert np.allclose(eps_out, expected, rtol=2e-3)  # +10.84 µε
    assert np.allclose(eps_in, 0.0, atol=1e-12)


def test_tared_hover_strain_is_the_thrust_strain_alone():
    """Hover, calm, noise-free: ε = −T·L·(a/2)/EI (tip force, exact in the Ritz model) within
    2 %; the remainder is the rotor hub moments."""
    df = simulate(compose(["sim.duration=2", "sim.flight.speed=0", "sim.flight.weight=2",
                           "sim/turbulence=none", "sim.sensors.strain_noise=0"]))
    _, L, half_a, EI = _boom_constants()
    for i in range(1, 7):
        T = df[f"thrust_{i}"].mean()
        expected = -T * L * half_a / EI
        assert df[f"strain_out_{i}"].mean() == pytest.approx(expected, rel=0.02)


def test_tare_false_reproduces_the_untared_strains():
    from hexfdi.config import sim_params
    from hexfdi.sim import pack
    from hexfdi.sim.simulate import ground_tare_strain

    over = ["sim.duration=1", "sim/turbulence=light"]
    tared = simulate(compose(over), "tare")
    raw = simulate(compose([*over, "sim.sensors.tare=false"]), "tare")
    eps_out, eps_in = ground_tare_strain(pack.pack_model(sim_params(compose(over))))
    for i in range(6):
        assert np.allclose(raw[f"strain_out_{i + 1}"] - tared[f"strain_out_{i + 1}"],
                           eps_out[i], rtol=0, atol=1e-15)
        assert np.allclose(raw[f"strain_in_{i + 1}"] - tared[f"strain_in_{i + 1}"], eps_in[i],
                           rtol=0, atol=1e-15)
    others = [c for c in raw.columns if not c.startswith("strain_")]
    pd.testing.assert_frame_equal(raw[others], tared[others])


def test_lost_vehicle_raises_by_default_and_truncates_on_request():
    from hexfdi.config import compose
    from hexfdi.sim.simulate import SimulationDiverged, simulate_detailed

    # X = 10 t passes a 600 m limit at t = 60 s while every other state (Ω ≈ 500–545 rad/s)
    # stays below it: a "loss" at a known time
    base = ["sim.duration=62", "sim.flight.speed=10", "sim.integrator.divergence_limit=600"]
    with pytest.raises(SimulationDiverged, match=r"diverged at t = (59|60)\.\d+ s: state X"):
        simulate_detailed(compose(base))
    res = simulate_detailed(compose([*base, "sim.on_divergence=truncate",
                                     "sim.sensors.full_rate=true"]))
    assert "state X" in res.status
    t_loss = float(res.status.split("t = ")[1].split(" s")[0])
    # the whole 0.1 s intervals (n_block steps of dt) whose samples all precede the diverged state
    dt = float(compose(base).sim.integrator.dt)
    n_block = round(1.0 / (float(compose(base).sim.sensors.fs) * dt))
    assert len(res.record) == (round(t_loss / dt) - 1) // n_block
    assert res.record["t"].iloc[-1] < t_loss
    assert np.isfinite(res.record.drop(columns="fault_active").to_numpy(float)).all()
    assert res.full["t"].iloc[-1] == pytest.approx(res.record["t"].iloc[-1])


def test_first_lost_sample_picks_the_earliest_limit_crossing():
    from hexfdi.sim import state
    from hexfdi.sim.simulate import LOST_ALTITUDE, LOST_TILT, _first_lost_sample

    cols = state.output_columns(6)
    rec = np.zeros((50, len(cols)))
    rec[:, cols.index("Z")] = -5.0
    assert _first_lost_sample(rec, 5.0, cols) == (None, None)
    rec[30:, cols.index("theta")] = -(LOST_TILT + 0.1)
    rec[20:, cols.index("Z")] = -5.0 + LOST_ALTITUDE + 0.5  # sinking: 0.5 m beyond the limit
    k, (name, value, limit, unit) = _first_lost_sample(rec, 5.0, cols)
    assert (k, name, limit, unit) == (20, "altitude error", LOST_ALTITUDE, "m")
    assert value == pytest.approx(LOST_ALTITUDE + 0.5)
    rec[10, cols.index("phi")] = LOST_TILT + 0.01
    assert _first_lost_sample(rec, 5.0, cols)[0] == 10
    # flying 2 m up, a 2.5 m sink is within LOST_ALTITUDE but below the ground
    low = np.zeros((5, len(cols)))
    low[:, cols.index("Z")] = [-2.0, -1.0, 0.0, 0.5, 0.5]
    k, (name, value, limit, unit) = _first_lost_sample(low, 2.0, cols)
    assert (k, name, value, limit) == (3, "depth below ground", 0.5, 0.0)


def test_loss_of_control_without_numerical_divergence_is_caught():
    """A physical loss (4 kg with only 6 % speed margin above hover, rotor 1 lost at 2 s: the
    five rotors cannot hold altitude) stays finite, so only the LOST_* limits catch it; it must
    never pass as an 'ok' record."""
    from hexfdi.config import compose
    from hexfdi.sim.simulate import LOST_ALTITUDE, VehicleLost, simulate_detailed

    base = ["sim.duration=6", "sim.flight.weight=4", "sim.flight.speed=4", "sim/fault=rotor",
            "sim.fault.rotor=1", "sim.fault.degradation=1", "sim.rotor.omega_max=680"]
    with pytest.raises(VehicleLost, match=r"lost control at t = \d\.\d{4} s: altitude error"):
        simulate_detailed(compose(base))
    res = simulate_detailed(compose([*base, "sim.on_divergence=truncate",
                                     "sim.sensors.full_rate=true"]))
    assert "lost control" in res.status
    t_loss = float(res.status.split("t = ")[1].split(" s")[0])
    assert 2.0 < t_loss < 6.0
    assert len(res.record) == round(t_loss * 10) - 1
    assert (res.record["Z"] + 5.0).abs().max() <= LOST_ALTITUDE
    assert res.full["t"].iloc[-1] == pytest.approx(res.record["t"].iloc[-1])


def test_a_trim_from_the_stage_cache_gives_the_record_of_a_fresh_trim():
    from hexfdi.config import sim_params
    from hexfdi.sim.simulate import simulate_detailed
    from hexfdi.stages.simulate import _TRIMS, trim_point

    base = ["sim.duration=2", "sim/turbulence=light", "sim/fault=rotor", "sim.fault.onset=1"]
    a, b = (compose(base + [f"sim.fault.degradation={d}"]) for d in (0.3, 0.7))
    _TRIMS.clear()
    first = trim_point(sim_params(a))
    assert len(_TRIMS) == 1
    cached = trim_point(sim_params(b))  # same vehicle, rotor and flight state: a cache hit
    assert len(_TRIMS) == 1 and cached.omega is not first.omega
    for cfg, tp in ((a, first), (b, cached)):
        pd.testing.assert_frame_equal(simulate_detailed(cfg, trim=tp).record, simulate(cfg))
    trim_point(sim_params(compose(base + ["sim.flight.weight=3.5"])))
    assert len(_TRIMS) == 2


def test_booms_from_the_stage_cache_give_the_record_of_freshly_packed_booms():
    from hexfdi.config import sim_params
    from hexfdi.sim.simulate import simulate_detailed
    from hexfdi.stages.simulate import _BOOMS, boom_pack

    base = ["sim.duration=2", "sim/turbulence=light"]
    a, b = (compose(base + [f"sim.flight.speed={v}"]) for v in (4.0, 7.0))
    _BOOMS.clear()
    first = boom_pack(sim_params(a))
    cached = boom_pack(sim_params(b))  # same booms, vehicle and step: a cache hit
    assert len(_BOOMS) == 1 and cached.Phi is not first.Phi
    for cfg, bp in ((a, first), (b, cached)):
        pd.testing.assert_frame_equal(simulate_detailed(cfg, booms=bp).record, simulate(cfg))
    boom_pack(sim_params(compose(base + ["sim.boom.damping_ratio=0.05"])))
    assert len(_BOOMS) == 2


def test_booms_packed_for_another_step_are_refused():
    from hexfdi.config import sim_params
    from hexfdi.sim.simulate import simulate_detailed
    from hexfdi.stages.simulate import boom_pack

    other = boom_pack(sim_params(compose(["sim/numerics=reference"])))  # dt 2 ms, not 4 ms
    with pytest.raises(ValueError, match=r"booms: packed for dt = 0\.002 s"):
        simulate_detailed(compose(["sim.duration=1"]), booms=other)

"""The vehicle layout (hexfdi/sim/layout.py): the hexacopter is the former hard-coded geometry,
and the quadcopter_x / octocopter configs trim, fly the closed loop with a controller designed
for them, and meet the rotor losses they can (octocopter) or cannot (quadcopter) survive."""

import numpy as np
import pytest

from hexfdi.config import ConfigError, SimConfig, VehicleConfig, compose, validate_sim
from hexfdi.sim.layout import VehicleLayout
from hexfdi.sim.simulate import VehicleLost, simulate_detailed


def _sim(vehicle: str, weight: float, *extra: str):
    # validate_config=False: the study's class set and grid (model.*, grid.*) name rotor 6,
    # which a quadcopter does not have; the sim section is still validated when simulated
    cfg = compose([f"sim/vehicle={vehicle}", f"sim.flight.weight={weight}", "sim.flight.speed=6",
                   "sim.duration=4", *extra], validate_config=False)
    return cfg


def test_the_hexacopter_layout_is_the_former_hard_coded_geometry():
    lay = VehicleLayout.from_config(VehicleConfig())
    beta = np.deg2rad(60.0 * np.arange(6))
    assert lay.n_rotors == lay.n_booms == 6
    assert lay.azimuths.tobytes() == beta.tobytes()
    assert lay.spin.tolist() == [1.0, -1.0, 1.0, -1.0, 1.0, -1.0]
    r = 0.5 * 0.6096
    expect = np.column_stack([r * np.cos(beta), r * np.sin(beta), np.full(6, -0.03)])
    assert lay.hubs.tobytes() == expect.tobytes()
    assert lay.boom_azimuths.tolist() == [b * 2.0 * np.pi / 6 for b in range(6)]
    assert lay.boom_of_rotor.tolist() == list(range(6))


def test_the_quadcopter_x_has_its_rotors_on_the_diagonals_with_diagonal_pairs_spinning_alike():
    cfg = compose(["sim/vehicle=quadcopter_x"], validate_config=False)
    lay = VehicleLayout.from_config(cfg.sim.vehicle)
    np.testing.assert_allclose(np.rad2deg(lay.azimuths), [45, 135, 225, 315])
    np.testing.assert_allclose(np.rad2deg(lay.boom_azimuths), [45, 135, 225, 315])
    assert lay.spin[0] == lay.spin[2] == -lay.spin[1] == -lay.spin[3]


@pytest.mark.parametrize("field,value,msg", [
    ("n_rotors", 3, r"sim.vehicle.n_rotors = 3 is outside the allowed range \[4, 12\]"),
    ("spin", [1.0, -1.0, 1.0, -1.0], r"sim.vehicle.spin = .* must list n_rotors = 6 values"),
    ("spin", [1.0, 1.0, 1.0, -1.0, 1.0, -1.0], r"sim.vehicle.spin = .* not torque-balanced"),
    ("spin", [1.0, -0.5, 1.0, -1.0, 1.0, -1.5], r"each \+1 \(CCW from above\) or -1"),
    ("rotor_azimuth_offset_deg", 60.0, r"rotor_azimuth_offset_deg = 60.0 is outside .*\[0, 60\)"),
])
def test_a_bad_layout_field_is_one_line_naming_field_value_and_range(field, value, msg):
    """Checked by the config validator, the one place (VehicleLayout.from_config trusts it)."""
    sim = SimConfig(vehicle=VehicleConfig(**{field: value}))
    with pytest.raises(ConfigError, match=msg) as e:
        validate_sim(sim)
    assert "\n" not in str(e.value)


def test_the_config_validator_takes_rotor_counts_4_to_12_and_rejects_others():
    assert compose(["sim/vehicle=octocopter"], validate_config=False).sim.vehicle.n_rotors == 8
    with pytest.raises(ConfigError, match=r"sim.vehicle.n_rotors = 13 is outside .*\[4, 12\]"):
        compose(["sim.vehicle.n_rotors=13"])


def test_a_fault_on_a_rotor_the_vehicle_does_not_have_is_a_config_error():
    with pytest.raises(ConfigError, match=r"sim.fault.rotor = 5 is outside the allowed range "
                                          r"\[1, 4\]"):
        compose(["sim/vehicle=quadcopter_x", "sim/fault=rotor", "sim.fault.rotor=5",
                 "model.regression.rotors=[1,2]", "grid=smoke", "grid.blocks=[]"])


@pytest.mark.parametrize("vehicle,weight,n", [("quadcopter_x", 2.0, 4), ("octocopter", 3.0, 8)])
def test_other_layouts_trim_and_fly_the_closed_loop_level_with_one_strain_column_per_boom(
        vehicle, weight, n):
    res = simulate_detailed(_sim(vehicle, weight), "layout")
    rec = res.record
    assert res.pack.n_rotors == n
    assert [c for c in rec.columns if c.startswith("strain_out_")] == \
        [f"strain_out_{i}" for i in range(1, n + 1)]
    assert [c for c in rec.columns if c.startswith("omega_")] == \
        [f"omega_{i}" for i in range(1, n + 1)]
    # calm, healthy, started at trim: it stays there (wings level, nose down at its trim pitch)
    assert np.max(np.abs(rec["phi"].to_numpy())) < 1e-6
    assert -0.1 < rec["theta"].iloc[0] < 0.0
    assert np.ptp(rec["theta"].to_numpy()) < 1e-5
    assert np.max(np.abs(-rec["Z"].to_numpy() - 5.0)) < 1e-4
    assert abs(rec["u"].iloc[-1] - 6.0) < 1e-4
    # every boom carries thrust: tared root strain negative (architecture.md)
    strains = rec[[f"strain_out_{i}" for i in range(1, n + 1)]].mean().to_numpy()
    assert np.all(strains < -5e-6), strains


def test_an_octocopter_losing_a_rotor_holds_altitude_and_attitude():
    res = simulate_detailed(_sim("octocopter", 3.0, "sim.duration=6", "sim/fault=rotor",
                                 "sim.fault.rotor=1", "sim.fault.degradation=1.0",
                                 "sim.fault.onset=1.0"), "octo-loss")
    rec = res.record
    assert res.status == "ok"
    assert len(rec) == 60
    # measured 0.14 m and 0.15 rad (6 m/s, 3 kg, calm): well inside the LOST_* limits
    assert np.max(np.abs(-rec["Z"].to_numpy() - 5.0)) < 0.5
    assert np.max(np.abs(rec[["phi", "theta"]].to_numpy())) < 0.4
    assert abs(rec["strain_out_1"].iloc[-1]) < 2e-6  # the stopped rotor's boom reads ≈ 0


def test_a_quadcopter_losing_a_rotor_is_reported_lost_not_recorded_silently():
    """Four rotors span exactly the four control channels: after a complete loss roll, pitch
    and yaw can no longer be held together and the vehicle rolls over (measured: |φ| > 1 rad
    0.4 s after the onset at 6 m/s, 2 kg, calm)."""
    loss = ("sim/fault=rotor", "sim.fault.rotor=1", "sim.fault.degradation=1.0",
            "sim.fault.onset=1.0")
    with pytest.raises(VehicleLost, match="lost control at t = 1.[0-9]+ s"):
        simulate_detailed(_sim("quadcopter_x", 2.0, *loss), "quad-loss")
    res = simulate_detailed(_sim("quadcopter_x", 2.0, *loss, "sim.on_divergence=truncate"),
                            "quad-loss")
    assert res.status.startswith("simulation 'quad-loss' lost control")
    assert 10 <= len(res.record) < 20  # cut at the first sample beyond the limit

"""Sensor models: block-mean anti-alias resampling, noise and bias, IMU specific force."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hexfdi.config import ConfigError, SensorsConfig
from hexfdi.sim.sensors import (
    MPU6000_ACCEL_DENSITY,
    MPU6000_GYRO_DENSITY,
    SensorParams,
    add_noise,
    anti_alias_resample,
    apply_sensor_errors,
    channel_rng,
    decimate,
    imu_specific_force,
    noise_rms_from_density,
    output_times,
    resample,
)

sys.path.insert(0, str(Path(__file__).parent))
from _params import sensor_params  # noqa: E402

G = 9.81
DT = 2e-3  # the reference numerics' integrator step (sim/numerics=reference; the default is 4 ms)


def full_rate(T_end=10.0, dt=DT):
    return np.arange(round(T_end / dt) + 1) * dt


# ------------------------------------------------------------------------------------------------
# resampling
# ------------------------------------------------------------------------------------------------


def test_output_times_start_one_period_after_t0_and_end_within_the_record():
    t = full_rate(2.0)
    tk, _ = anti_alias_resample(t, np.zeros_like(t), 10.0)
    assert np.allclose(tk, np.arange(1, 21) / 10.0)
    assert output_times(0.0, 0.25, 10.0).tolist() == pytest.approx([0.1, 0.2])


def test_block_mean_preserves_a_constant_exactly():
    t = full_rate(5.0)
    _, yk = anti_alias_resample(t, np.full((t.size, 3), -4.2e-5), 10.0)
    assert np.all(yk == pytest.approx(-4.2e-5, rel=1e-12))


@pytest.mark.parametrize("dt", [DT, 3e-3, 7e-4])
def test_block_mean_of_a_linear_signal_is_its_value_at_the_block_mean_time(dt):
    t = full_rate(3.0, dt)
    y = 1.5 - 0.7 * t
    tk, yk = anti_alias_resample(t, y, 10.0)
    for k, tt in enumerate(tk):
        inside = (t > tt - 0.1 + 1e-12) & (t <= tt + 1e-12)
        assert yk[k] == pytest.approx(1.5 - 0.7 * t[inside].mean(), rel=1e-12)
    if dt == DT:  # documented phase: lag (1/fs − dt)/2
        assert np.allclose(yk, 1.5 - 0.7 * (tk - (0.1 - DT) / 2), rtol=1e-12)


def test_sample_at_t_k_averages_the_half_open_interval_ending_at_t_k():
    t = full_rate(1.0)
    y = (t > 0.251).astype(float)  # step between samples 0.250 and 0.252
    tk, yk = anti_alias_resample(t, y, 10.0)
    # block (0.2, 0.3] holds the 50 samples 0.202 … 0.300, of which 0.252 … 0.300 (25) are 1
    assert tk[2] == pytest.approx(0.3)
    assert yk[2] == pytest.approx(0.5, rel=1e-12) and yk[1] == 0.0 and yk[3] == 1.0


@pytest.mark.parametrize("f_tone", [93.2, 37.0, 14.0])
def test_tone_above_nyquist_is_attenuated_versus_plain_decimation(f_tone):
    t = full_rate(20.0)
    y = np.sin(2 * np.pi * f_tone * t + 0.3)
    _, y_block = anti_alias_resample(t, y, 10.0)
    _, y_dec = decimate(t, y, 10.0)
    n = round(0.1 / DT)
    dirichlet = abs(math.sin(math.pi * f_tone * 0.1) / (n * math.sin(math.pi * f_tone * DT)))
    assert np.max(np.abs(y_block)) <= dirichlet + 1e-9  # the block mean's exact response
    assert np.max(np.abs(y_block)) < 0.5 * np.max(np.abs(y_dec))
    if f_tone == 93.2:  # the boom mode: aliased at ~full amplitude by plain sampling
        assert np.max(np.abs(y_dec)) > 0.9 and np.max(np.abs(y_block)) < 0.035


def test_resample_dispatches_on_anti_alias_setting():
    t = full_rate(1.0)
    y = np.sin(2 * np.pi * 93.2 * t)
    assert np.array_equal(resample(t, y, 10.0, "none")[1], decimate(t, y, 10.0)[1])
    assert np.array_equal(resample(t, y, 10.0)[1], anti_alias_resample(t, y, 10.0)[1])
    with pytest.raises(ConfigError, match="anti_alias"):
        resample(t, y, 10.0, "sinc")


def test_empty_blocks_and_bad_inputs_are_rejected():
    t = np.arange(0, 1.0, 0.5)
    with pytest.raises(ValueError, match="empty blocks"):
        anti_alias_resample(np.append(t, 1.0), np.zeros(3), 10.0)
    with pytest.raises(ValueError, match="rows"):
        anti_alias_resample(full_rate(1.0), np.zeros(3), 10.0)
    with pytest.raises(ConfigError, match=r"sensors\.fs"):
        anti_alias_resample(full_rate(1.0), np.zeros(501), 0.0)


@settings(max_examples=30, deadline=None)
@given(st.floats(0.5, 50.0), st.floats(-1e-4, 1e-4), st.integers(1, 40))
def test_block_mean_lies_between_block_extremes(fs, offset, seed):
    t = full_rate(2.0)
    y = offset + np.random.default_rng(seed).normal(size=t.size)
    tk, yk = anti_alias_resample(t, y, fs)
    for k in range(0, len(tk), max(1, len(tk) // 5)):
        inside = (t > tk[k] - 1 / fs + 1e-12) & (t <= tk[k] + 1e-12)
        assert y[inside].min() - 1e-12 <= yk[k] <= y[inside].max() + 1e-12


# ------------------------------------------------------------------------------------------------
# noise and bias
# ------------------------------------------------------------------------------------------------


def test_add_noise_is_deterministic_for_the_same_seed_and_differs_otherwise():
    y = np.zeros((100, 6))
    a = add_noise(y, 1e-6, 2e-6, np.random.default_rng(5))
    b = add_noise(y, 1e-6, 2e-6, np.random.default_rng(5))
    c = add_noise(y, 1e-6, 2e-6, np.random.default_rng(6))
    assert np.array_equal(a, b) and not np.array_equal(a, c)


def test_add_noise_has_the_requested_rms_and_bias():
    y = np.zeros((200_000, 2))
    out = add_noise(y, np.array([0.5e-6, 2e-3]), np.array([1e-6, -0.05]),
                    np.random.default_rng(0))
    assert np.all(np.abs(out.mean(axis=0) - [1e-6, -0.05]) < 0.01 * np.array([0.5e-6, 2e-3]))
    assert out.std(axis=0) == pytest.approx([0.5e-6, 2e-3], rel=0.01)


def test_negative_noise_level_is_rejected():
    with pytest.raises(ConfigError):
        add_noise(np.zeros(3), -1.0, 0.0, np.random.default_rng(0))
    with pytest.raises(ConfigError, match=r"sensors\.gyro_noise"):
        sensor_params(gyro_noise=-1e-3)
    with pytest.raises(ConfigError, match=r"sensors\.fs"):
        sensor_params(fs=0.0)


def test_noise_density_conversion_matches_block_averaged_white_noise():
    # full-rate white noise of density N (one-sided) has σ_full = N sqrt(f_full/2)
    N = MPU6000_ACCEL_DENSITY
    f_full = 1.0 / DT
    t = full_rate(2000.0)
    rng = np.random.default_rng(1)
    y = N * math.sqrt(f_full / 2) * rng.standard_normal(t.size)
    _, yk = anti_alias_resample(t, y, 10.0)
    assert yk.std() == pytest.approx(noise_rms_from_density(N, 10.0), rel=0.03)


def test_default_imu_noise_is_the_mpu6000_datasheet_density_at_10_hz_to_two_figures():
    """The config's levels (hexfdi.config.SensorsConfig, the one source) round the datasheet
    densities at fs = 10 Hz: 8.8e-3 against 8.771e-3 m/s², 1.95e-4 against 1.951e-4 rad/s."""
    sp = sensor_params()
    assert sp.fs == 10.0
    assert sp.accel_noise == pytest.approx(noise_rms_from_density(MPU6000_ACCEL_DENSITY, 10.0),
                                           rel=0.004)
    assert sp.accel_noise == sp.tip_accel_noise
    assert sp.gyro_noise == pytest.approx(noise_rms_from_density(MPU6000_GYRO_DENSITY, 10.0),
                                          rel=0.001)
    assert 0.2e-6 <= sp.strain_noise <= 1e-6
    assert sp.strain_bias == sp.accel_bias == sp.gyro_bias == 0.0  # tared and zeroed


def test_sensor_errors_touch_only_sensor_channels_and_are_per_channel_reproducible():
    n = 50
    chans = {"t": np.arange(n) / 10, "strain_out_1": np.full(n, -3e-5), "acc_z": np.full(n, -G),
             "tip_acc_z_3": np.full(n, -G), "gyro_q": np.zeros(n), "thrust_1": np.full(n, 5.0)}
    sp = sensor_params()
    a = apply_sensor_errors(chans, sp, seed=42)
    assert np.array_equal(a["t"], chans["t"]) and np.array_equal(a["thrust_1"], chans["thrust_1"])
    for k in ("strain_out_1", "acc_z", "tip_acc_z_3", "gyro_q"):
        assert not np.array_equal(a[k], chans[k])
    # a channel's noise does not depend on which other channels are present
    b = apply_sensor_errors({"acc_z": chans["acc_z"]}, sp, seed=42)
    assert np.array_equal(a["acc_z"], b["acc_z"])
    assert not np.array_equal(apply_sensor_errors(chans, sp, seed=43)["acc_z"], a["acc_z"])
    # tip accelerometers use their own level, not the IMU one
    quiet = sensor_params(accel_noise=0, accel_bias=0, tip_accel_noise=1.0, tip_accel_bias=0)
    q = apply_sensor_errors(chans, quiet, seed=1)
    assert np.array_equal(q["acc_z"], chans["acc_z"]) and q["tip_acc_z_3"].std() > 0.3


def test_bias_is_constant_within_a_channel():
    sp = sensor_params(strain_noise=0.0, strain_bias=1e-6)
    out = apply_sensor_errors({"strain_out_2": np.zeros(30)}, sp, seed=3)["strain_out_2"]
    assert np.all(out == out[0]) and out[0] != 0.0
    assert np.array_equal(channel_rng(3, "x").standard_normal(4),
                          channel_rng(3, "x").standard_normal(4))


def test_from_config_takes_the_config_values():
    cfg = SensorsConfig()
    sp = SensorParams.from_config(cfg)
    assert sp.fs == cfg.fs and sp.accel_noise == cfg.accel_noise
    assert sp.strain_bias == cfg.strain_bias


# ------------------------------------------------------------------------------------------------
# IMU
# ------------------------------------------------------------------------------------------------


def _imu(uvw_dot=(0, 0, 0), uvw=(0, 0, 0), pqr=(0, 0, 0), phi=0.0, theta=0.0, r=(0, 0, 0),
         pqr_dot=(0, 0, 0)):
    out = np.zeros(3)
    f = [np.asarray(v, dtype=float) for v in (uvw_dot, uvw, pqr)]
    imu_specific_force(f[0], f[1], f[2], phi, theta, G, np.asarray(r, float),
                       np.asarray(pqr_dot, float), out)
    return out


def test_imu_reads_minus_g_in_level_hover_and_gravity_components_when_tilted():
    assert _imu() == pytest.approx([0, 0, -G])
    phi, theta = 0.1, -0.05
    ref = -G * np.array([-math.sin(theta), math.sin(phi) * math.cos(theta),
                         math.cos(phi) * math.cos(theta)])
    assert _imu(phi=phi, theta=theta) == pytest.approx(ref, rel=1e-12)


def test_imu_in_a_steady_coordinated_turn_reads_the_centripetal_term():
    # level circle at speed V with yaw rate r: body u = V, inertial acceleration r V along +y
    V, r = 6.0, 0.4
    out = _imu(uvw=(V, 0, 0), pqr=(0, 0, r))
    assert out == pytest.approx([0, r * V, -G], rel=1e-12)


def test_imu_offset_from_the_cg_adds_rigid_body_rotation_terms():
    r = np.array([0.05, 0.0, 0.0])
    out = _imu(pqr=(0, 0, 2.0), r=r, pqr_dot=(0, 0, 3.0))
    assert out == pytest.approx([-4.0 * 0.05, 3.0 * 0.05, -G], rel=1e-12)

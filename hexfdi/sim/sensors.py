"""Sensor models: IMU specific force, anti-alias resampling to sim.sensors.fs, noise and bias.

Seed paper Appendix A (Eqs. 9–11); physics-reference §3.3, §3.5; docs/architecture.md (record
columns). The boom-root strains and boom-tip accelerations themselves come from
``hexfdi.sim.boom`` (``root_strain``, ``tip_specific_force``); this module turns full-rate truth
into what the recorder sees:

    full-rate signal ──block mean over (t_k − 1/fs, t_k]──▶ y(t_k) ──+ bias + white noise──▶ record

Public API::

    sp = SensorParams.from_config(sim.sensors)
    t_k, y_k = anti_alias_resample(t_full, y_full, fs)      # block mean (documented phase)
    t_k, y_k = decimate(t_full, y_full, fs)                  # plain sampling (reference/"none")
    t_k, y_k = resample(t_full, y_full, fs, method)          # "block_mean" | "none"
    y_noisy  = add_noise(y, std, bias, rng)                  # numpy Generator, deterministic
    b        = draw_bias(std, n, rng)
    rec      = apply_sensor_errors(channels, sp, seed)       # dict name → array, per-channel RNG
    imu_specific_force(uvw_dot, uvw, pqr, phi, theta, g, r_imu, pqr_dot, out)   # @njit

Phase of the block mean: the sample at t_k = t0 + k/fs (k = 1, 2, …) is the mean of the full-rate
samples with t in (t_k − 1/fs, t_k]; for full-rate step dt it lags the signal by (1/fs − dt)/2
(48 ms at 10 Hz and the default dt = 4 ms; 49 ms at 2 ms). Its response is the discrete
Dirichlet kernel |sin(π f/fs)/(n sin(π f dt))|, n = 1/(fs dt): nulls at multiples of fs,
1/(π f/fs) envelope, so the 93 Hz boom mode is attenuated to 3.5 % (3 % at 2 ms) where plain
sampling would alias it at full amplitude.

Noise levels are rms *at the output rate fs* (the config's convention). A sensor with white noise
density N (one-sided, per √Hz) sampled fast and block-averaged to fs has σ = N·sqrt(fs/2)
(``noise_rms_from_density``). Defaults (all at fs = 10 Hz):

- Strain gauge (foil, 350 Ω half bridge, GF 2, 24-bit ΔΣ ADC at 10 SPS): the bridge's Johnson
  noise is only 2.4 nV/√Hz (0.003 µε at 3.3 V excitation), so in flight the floor is set by ADC,
  amplifier 1/f noise and pickup from the ESC/motor leads that run along the boom; 0.2–1 µε rms
  is the usual figure, we take 0.5 µε. Bias: residual after a pre-flight tare — thermal apparent
  strain of self-temperature-compensated gauges on aluminium, largely cancelled by the half
  bridge — 1 µε std per gauge [E].
- IMU accelerometer: InvenSense MPU-6000 (PS-MPU-6000A-00 rev 3.4, §6.2) noise power spectral
  density 400 µg/√Hz → 400e-6·9.80665·sqrt(5) = 8.8e-3 m/s² rms. Bias: the datasheet zero-g
  tolerance (±50 mg x/y, ±80 mg z) is before calibration; after a level calibration we keep
  0.05 m/s² (≈ 5 mg) std [E].
- IMU gyroscope: MPU-6000 (§6.1) rate noise spectral density 0.005 °/s/√Hz → 1.95e-4 rad/s rms.
  Bias: the ±20 °/s zero-rate tolerance is removed by the at-rest zeroing before take-off;
  in-run residual (temperature drift, bias instability ≈ 0.001 °/s) 0.05 °/s = 8.7e-4 rad/s [E].
- Boom-tip accelerometers: the same MEMS accelerometer, same density and bias.
"""

from __future__ import annotations

import math
import zlib
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from numba import njit

from hexfdi.config import ConfigError

G0 = 9.80665  # m/s², the g of datasheet µg figures
MPU6000_ACCEL_DENSITY = 400e-6 * G0  # m/s²/√Hz, PS-MPU-6000A-00 rev 3.4 §6.2
MPU6000_GYRO_DENSITY = math.radians(0.005)  # rad/s/√Hz, PS-MPU-6000A-00 rev 3.4 §6.1


def noise_rms_from_density(density: float, fs: float) -> float:
    """rms at fs of white noise with one-sided density N after block averaging: N·sqrt(fs/2)."""
    return density * math.sqrt(fs / 2.0)


@dataclass(frozen=True)
class SensorParams:
    """Output rate and per-sensor error levels (rms at fs and bias std; see module docstring).

    Built from ``sim.sensors`` by :meth:`from_config`; no defaults and no range checks of its
    own: the levels are declared once, in ``hexfdi.config.SensorsConfig`` (its accel and tip
    accel noise, 8.8e-3 m/s², is the MPU-6000 density at 10 Hz, ``noise_rms_from_density``
    = 8.77e-3, to two figures; gyro 1.95e-4 rad/s likewise), and checked by the config
    validator.
    """

    fs: float  # Hz, sim.sensors.fs (paper: Fs = 10 Hz)
    anti_alias: str  # block_mean | none
    strain_noise: float  # strain rms
    strain_bias: float  # strain, std of the per-gauge constant bias
    accel_noise: float  # m/s² rms at fs
    accel_bias: float  # m/s²
    gyro_noise: float  # rad/s rms at fs
    gyro_bias: float  # rad/s
    tip_accel_noise: float  # m/s² rms at fs
    tip_accel_bias: float  # m/s²

    @classmethod
    def from_config(cls, s) -> SensorParams:
        """From ``sim.sensors`` (hexfdi.config.SensorsConfig, validated): the fields of the
        same names."""
        return cls(**{f: getattr(s, f) for f in cls.__dataclass_fields__})

    def levels(self) -> dict[str, tuple[float, float]]:
        """Channel-name prefix → (noise rms, bias std). ``tip_acc_`` is tested before ``acc_``."""
        return {
            "strain_out_": (self.strain_noise, self.strain_bias),
            "strain_in_": (self.strain_noise, self.strain_bias),
            "tip_acc_": (self.tip_accel_noise, self.tip_accel_bias),
            "acc_": (self.accel_noise, self.accel_bias),
            "gyro_": (self.gyro_noise, self.gyro_bias),
        }


# ------------------------------------------------------------------------------------------------
# resampling
# ------------------------------------------------------------------------------------------------


def output_times(t0: float, t_end: float, fs: float) -> np.ndarray:
    """t_k = t0 + k/fs for k = 1 … K, t_K ≤ t_end (to 1e-9 of a sample period)."""
    if not (math.isfinite(fs) and fs > 0.0):
        raise ConfigError(f"sensors.fs = {fs!r} is outside the allowed range (0, inf) Hz")
    K = int(math.floor((t_end - t0) * fs + 1e-9))
    return t0 + np.arange(1, K + 1) / fs


def _prepare(t_full, y_full, fs, t0):
    t = np.asarray(t_full, dtype=float)
    y = np.asarray(y_full, dtype=float)
    if t.ndim != 1 or y.shape[:1] != t.shape:
        raise ValueError(f"y_full must have len(t_full) = {t.size} rows, got shape {y.shape}")
    if t.size < 2 or np.any(np.diff(t) <= 0.0):
        raise ValueError("t_full must be strictly increasing with at least 2 samples")
    t0 = float(t[0]) if t0 is None else float(t0)
    return t, y, t0, output_times(t0, float(t[-1]), fs)


def anti_alias_resample(t_full, y_full, fs: float, t0: float | None = None):
    """Block mean: y(t_k) = mean of the samples with t in (t_k − 1/fs, t_k], t_k = t0 + k/fs.

    y_full (n,) or (n, m). Works for any full-rate spacing (blocks may hold unequal counts);
    raises if a block is empty (fs above the full-rate sample rate).
    """
    t, y, t0, tk = _prepare(t_full, y_full, fs, t0)
    T = 1.0 / fs
    eps = 1e-9 * T  # a sample at t_k up to round-off belongs to block k
    hi = np.searchsorted(t, tk + eps, side="right")
    lo = np.searchsorted(t, tk - T + eps, side="right")
    count = hi - lo
    if tk.size and count.min() < 1:
        raise ValueError(f"sensors.fs = {fs:g} Hz leaves empty blocks: the full-rate data are "
                         "sparser than the output rate")
    cs = np.concatenate([np.zeros((1,) + y.shape[1:]), np.cumsum(y, axis=0)], axis=0)
    shape = (-1,) + (1,) * (y.ndim - 1)
    return tk, (cs[hi] - cs[lo]) / count.reshape(shape)


def decimate(t_full, y_full, fs: float, t0: float | None = None):
    """Plain sampling: y(t_k) = the last full-rate sample at or before t_k (no anti-alias)."""
    t, y, t0, tk = _prepare(t_full, y_full, fs, t0)
    idx = np.searchsorted(t, tk + 1e-9 / fs, side="right") - 1
    return tk, y[idx]


def resample(t_full, y_full, fs: float, method: str = "block_mean", t0: float | None = None):
    """Dispatch on ``sim.sensors.anti_alias``: 'block_mean' (default) or 'none'."""
    if method == "block_mean":
        return anti_alias_resample(t_full, y_full, fs, t0)
    if method == "none":
        return decimate(t_full, y_full, fs, t0)
    raise ConfigError(f"sensors.anti_alias = {method!r} is not one of block_mean|none")


# ------------------------------------------------------------------------------------------------
# noise and bias
# ------------------------------------------------------------------------------------------------


def draw_bias(std, n: int, rng: np.random.Generator) -> np.ndarray:
    """n constant per-channel biases ~ N(0, std²)."""
    std = np.asarray(std, dtype=float)
    if np.any(std < 0) or not np.all(np.isfinite(std)):
        raise ConfigError(f"sensors bias std = {std!r} is outside the allowed range [0, inf)")
    return std * rng.standard_normal(n)


def add_noise(y, std, bias, rng: np.random.Generator) -> np.ndarray:
    """y + bias + white Gaussian noise of rms std (std, bias: scalars or per column)."""
    y = np.asarray(y, dtype=float)
    std = np.asarray(std, dtype=float)
    if np.any(std < 0) or not np.all(np.isfinite(std)):
        raise ConfigError(f"sensors noise std = {std!r} is outside the allowed range [0, inf)")
    return y + np.asarray(bias, dtype=float) + std * rng.standard_normal(y.shape)


def channel_rng(seed: int, name: str) -> np.random.Generator:
    """Independent, reproducible stream per (scenario seed, channel name).

    Keyed by the name (crc32), so adding or dropping a channel never changes another's noise.
    """
    return np.random.default_rng(np.random.SeedSequence(entropy=int(seed),
                                                        spawn_key=(zlib.crc32(name.encode()),)))


def apply_sensor_errors(channels: Mapping[str, np.ndarray], params: SensorParams,
                        seed: int) -> dict[str, np.ndarray]:
    """Add bias and noise to every sensor channel (by name prefix); others pass unchanged.

    Sensor channels (docs/architecture.md): strain_out_k, strain_in_k, acc_x/y/z, gyro_p/q/r,
    tip_acc_{x,y,z}_k. Truth columns (X … r, omega_k, thrust_k, wind_*) are returned as given.
    """
    levels = params.levels()
    out: dict[str, np.ndarray] = {}
    for name, y in channels.items():
        prefix = next((p for p in levels if name.startswith(p)), None)
        if prefix is None:
            out[name] = np.asarray(y)
            continue
        std, bias_std = levels[prefix]
        rng = channel_rng(seed, name)
        bias = draw_bias(bias_std, 1, rng)[0]
        out[name] = add_noise(y, std, bias, rng)
    return out


# ------------------------------------------------------------------------------------------------
# IMU (paper Eq. 9, as specific force)
# ------------------------------------------------------------------------------------------------


@njit(cache=True)
def imu_specific_force(uvw_dot, uvw, pqr, phi, theta, g, r_imu, pqr_dot, out):
    """Accelerometer reading (3,), body axes: V̇ + ω×V − g_b + ω̇×r + ω×(ω×r) at r_imu from the CG.

    The paper's Eq. 9 lists u̇ v̇ ẇ; an accelerometer senses the specific force, which adds the
    transport term ω×V and removes gravity, g_b = g(−sinθ, sinφ cosθ, cosφ cosθ). Level hover
    reads (0, 0, −g). The gyro reads pqr directly.
    """
    p, q, r = pqr[0], pqr[1], pqr[2]
    u, v, w = uvw[0], uvw[1], uvw[2]
    x, y, z = r_imu[0], r_imu[1], r_imu[2]
    cx, cy, cz = q * z - r * y, r * x - p * z, p * y - q * x  # ω×r
    st, ct = math.sin(theta), math.cos(theta)
    sp, cp = math.sin(phi), math.cos(phi)
    out[0] = (uvw_dot[0] + q * w - r * v + g * st
              + pqr_dot[1] * z - pqr_dot[2] * y + q * cz - r * cy)
    out[1] = (uvw_dot[1] + r * u - p * w - g * sp * ct
              + pqr_dot[2] * x - pqr_dot[0] * z + r * cx - p * cz)
    out[2] = (uvw_dot[2] + p * v - q * u - g * cp * ct
              + pqr_dot[0] * y - pqr_dot[1] * x + p * cy - q * cx)

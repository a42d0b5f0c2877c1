"""The typed configuration schema: one dataclass per Hydra config group, each field with its
default, unit and allowed values.

This is the one parameter source of hexfdi. Every field that has a range, a set of allowed
values or a fixed length declares it here, in ``dataclasses.field(metadata=...)`` through
:func:`param`; :func:`hexfdi.config.validation.check_fields` walks the schema and checks every
such field of a composed tree, and the physics parameter objects of hexfdi/sim (``RotorParams``,
``BoomParams``, …) are built from these fields by their ``from_config`` with no defaults and no
range checks of their own (tests/test_config_params.py pins both). What metadata cannot say —
a bound that is another field (rates against the step, the rotor radius against the hub
spacing, a fault onset inside the record, …) — is checked explicitly, in one place:
:func:`hexfdi.config.validation.validate_sim` and :func:`~hexfdi.config.validation.validate`.

The YAML files of ``conf/`` choose among and override these defaults; the dataclass default is
what a field holds when no YAML sets it.

Units are SI unless a field name says otherwise (``_deg``, ``_kt``).

Size (≈530 lines, one concern, kept whole): it is the declaration of every parameter — about 30
small dataclasses whose lines are fields with their unit and reason; split by group, the one
parameter source would be several files to search.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, Optional

from omegaconf import MISSING, OmegaConf


class ConfigError(ValueError):
    """A configuration value outside its allowed range (message: key, value, allowed range)."""


class ConfigWarning(UserWarning):
    """A valid but doubtful configuration (e.g. a fault onset with little record after it)."""


def param(default: Any = MISSING, *, unit: str = "", lo: float | None = None,
          hi: float | None = None, open: str = "", choices: Sequence[Any] | None = None,
          length: int | None = None, parts: str = "", note: str = "", cross: str = "") -> Any:
    """A schema field whose check lives in its metadata.

    ``lo``/``hi``: the allowed range (None: unbounded; a range of (None, None) with
    ``open="both"`` means "finite"); ``open``: which ends are open ("lo", "hi", "both");
    ``choices``: the allowed values; ``length``: the required length of a list (``parts`` names
    its entries in the message). A list field's range applies to each of its items
    (``key[i]`` in the message). ``unit`` and ``note`` go into the message after the range.
    ``cross`` names a bound that is another field (e.g. ``"≤ sim.vehicle.hub_to_hub / 2"``):
    the field's range, with that bound, is then checked by the cross-field checks
    (hexfdi/config/validation.py ``validate_sim``/``validate``), so the message states the
    whole allowed range at once; the generic walk checks only its choices and length.
    A list default is copied per instance (``default_factory``).
    """
    meta: dict[str, Any] = {"unit": unit}
    if lo is not None or hi is not None or open:
        meta["range"] = (lo, hi, open in ("lo", "both"), open in ("hi", "both"))
    if choices is not None:
        meta["choices"] = tuple(choices)
    if length is not None:
        meta["length"] = (length, parts)
    if note:
        meta["note"] = note
    if cross:
        meta["cross"] = cross
    if isinstance(default, list):
        return field(default_factory=lambda d=tuple(default): list(d), metadata=meta)
    return field(default=default, metadata=meta)


TURBULENCE_LEVELS = ("none", "light", "moderate", "severe")
# Rosenbrock-W tableaux of hexfdi.sim.integrators.ROSW_METHODS (tests/sim/test_integrator.py)
ROSW_TABLEAUX = ("ros3pw", "ros34pw2", "ros2")
FLIGHT_SPEEDS = (0.0, 10.0)  # m/s, the trim schedule the study covers
FLIGHT_WEIGHTS = (2.0, 4.0)  # kg
MAX_DURATION = 3600.0  # s


# --------------------------------------------------------------------------------------------
# sim: physical model
# --------------------------------------------------------------------------------------------


@dataclass
class FlightConfig:
    """Commanded steady level flight: body forward speed, gross weight, altitude and heading."""

    # m/s, commanded body forward speed u
    speed: float = param(6.0, lo=0.0, hi=10.0, unit="m/s", note="the trim schedule")
    weight: float = param(3.0, lo=2.0, hi=4.0, unit="kg")  # gross weight (payload at the CG)
    altitude: float = param(5.0, lo=0.5, hi=300.0, unit="m")  # above ground, held
    heading: float = 0.0  # rad, commanded ψ
    # m/s, optional step of the command ... at speed_change_time
    speed_final: Optional[float] = param(None, lo=0.0, hi=10.0, unit="m/s")
    speed_change_time: float = param(0.0, lo=0.0, unit="s")


@dataclass
class VehicleConfig:
    """Airframe: geometry, mass properties and fuselage drag (physics-reference §1.2–1.3)."""

    name: str = "rpi_hexacopter"
    hub_to_hub: float = param(0.6096, lo=0.0, open="lo", unit="m")  # hub-to-hub diameter (2 ft)
    # evenly spaced rotors, one boom each (hexfdi/sim/layout.py): below 4 the four control
    # channels (collective, roll, pitch, yaw) are not spanned; above 12 none was tried
    n_rotors: int = param(6, lo=4, hi=12)
    # deg, rotor 1 clockwise from the nose; below 360°/n_rotors (validate_sim)
    rotor_azimuth_offset_deg: float = param(0.0, lo=0.0, unit="deg", cross="< 360° / n_rotors")
    # +1 CCW seen from above, -1 CW; n_rotors values, torque-balanced (validate_sim)
    spin: list[float] = param([1.0, -1.0, 1.0, -1.0, 1.0, -1.0])
    # m, rotor/boom plane above the CG (d)
    boom_plane_offset: float = param(0.03, lo=-1.0, hi=1.0, open="both", unit="m")
    inertia_ref: list[float] = param([0.028, 0.028, 0.054], lo=0.0, open="lo", unit="kg m²",
                                     length=3, parts="Ixx, Iyy, Izz")
    inertia_ref_weight: float = param(2.0, lo=0.0, open="lo", unit="kg")  # inertia_ref holds here
    inertia_growth: float = param(0.05, lo=0.0, hi=1.0)  # fractional increase per kg of payload
    drag_area: list[float] = param([0.015, 0.015, 0.015], lo=0.0, hi=1.0, unit="m²", length=3,
                                   parts="f_x, f_y, f_z")
    rho: float = param(1.225, lo=0.0, hi=2.0, open="both", unit="kg/m³")
    g: float = param(9.81, lo=0.0, open="lo", unit="m/s²")


@dataclass
class RotorConfig:
    """Fixed-pitch rotor for blade element theory and its inflow model (physics-reference §2)."""

    name: str = "apc10x4.7"
    n_blades: int = param(2, lo=2, hi=8)
    # m, must clear the neighbouring rotor
    radius: float = param(0.127, lo=0.0, open="lo", unit="m", cross="≤ vehicle.hub_to_hub / 2")
    chord: float = param(0.022, lo=0.0, open="both", unit="m", cross="< rotor.radius")
    root_cutout: float = param(0.15, lo=0.0, hi=0.5, open="hi", unit="fraction of R")
    # m, geometric pitch (4.7 in): θ(r) = atan(p / 2πr)
    pitch: float = param(0.119, lo=0.0, hi=10.0, open="both", unit="m")
    zero_lift_angle_deg: float = param(-4.0, lo=-15.0, hi=5.0, unit="deg")  # camber
    cl_alpha: float = param(5.7, lo=0.0, hi=10.0, open="both", unit="1/rad")
    cd0: float = param(0.015, lo=0.0, hi=0.2)
    cd2: float = param(0.8, lo=0.0, hi=10.0, unit="1/rad²")  # c_d = cd0 + cd2 α²
    cl_max: float = param(1.2, lo=0.0, hi=3.0, open="lo")  # |c_l| ≤ cl_max
    n_radial: int = param(8, lo=2, hi=64)  # Gauss points
    n_azimuth: int = param(12, lo=4, hi=360)  # uniform stations
    inflow: str = param("peters_he", choices=("peters_he", "pitt_peters"))
    n_harmonics: int = param(3, lo=0, hi=8)  # Peters–He highest harmonic
    # Peters–He highest radial power
    max_power: int = param(4, lo=1, hi=12, cross="≥ rotor.n_harmonics")
    # Peters–He damping order (fidelity study H4, hexfdi/sim/inflow.py INFLOW_FORMS): v_linv
    # K α' + [V] L⁻¹ α = ½τ (Peters & He, the default) | linv_v K α' + L⁻¹ [V] α = ½τ
    inflow_form: str = param("v_linv", choices=("v_linv", "linv_v"))
    # true: V_T instead of the mass flow V on the higher axisymmetric (r = 0) states, a variant
    # some codes use (in hover V_T = λ_m, V = 2λ_m)
    inflow_vt_axisymmetric: bool = False
    tau_motor: float = param(0.04, lo=0.0, open="lo", unit="s")  # first-order motor lag
    # rad/s, lowest commanded speed (0: a rotor may be stopped)
    omega_min: float = param(0.0, lo=0.0, open="hi", unit="rad/s", cross="< rotor.omega_max")
    omega_max: float = param(940.0, lo=0.0, open="lo", unit="rad/s")
    spin_inertia: float = param(5e-5, lo=0.0, unit="kg m²")


@dataclass
class BoomConfig:
    """Euler–Bernoulli booms (paper Table 5; physics-reference §3)."""

    # m, at most the arm length
    length: float = param(0.2617, lo=0.0, open="lo", unit="m", cross="≤ vehicle.hub_to_hub / 2")
    outer: float = param(0.0156, lo=0.0, open="lo", unit="m")  # outer side of the hollow square
    inner: float = param(0.0130, lo=0.0, open="hi", unit="m", cross="< boom.outer")
    EI: float = param(179.0, lo=0.0, open="lo", unit="N m²")  # both bending directions
    density: float = param(2700.0, lo=0.0, open="lo", unit="kg/m³")  # aluminium
    tip_mass: float = param(0.075, lo=0.0, unit="kg")  # motor + rotor + mount, M_t [E]
    tip_rotary_inertia: float = param(0.0, lo=0.0, unit="kg m²")  # J_t about the bending axes
    # modal ζ of every mode: the upper end of the 1–2 % of physics-reference §3.1 for a bolted
    # aluminium tube with a motor mount [E]; it sets how fast the 93 Hz response decays
    damping_ratio: float = param(0.02, lo=0.0, hi=1.0, open="hi")
    coupling: str = param("two_way", choices=("two_way", "one_way"))
    # thrust: the rotor thrust alone bends the boom (the paper reads every strain change as a thrust
    # change; conf/fidelity/decisions.md H5); all: every rotor load (thrust, in-plane forces, hub
    # moments). The in-plane forces and hub moments act on the rigid body either way.
    tip_loads: str = param("thrust", choices=("all", "thrust"))


@dataclass
class ControllerConfig:
    """Gain-scheduled feedback controller designed on the model linearised at trim points."""

    # lqr (with integral action) | pid (McKay et al. cascade, fidelity H3)
    design: str = param("lqr", choices=("lqr", "pid"))
    # m/s; at least 2, increasing (validate_sim)
    schedule_speeds: list[float] = param([0.0, 2.0, 4.0, 6.0, 8.0, 10.0], lo=0.0, hi=10.0,
                                         unit="m/s")
    schedule_weights: list[float] = param([2.0, 3.0, 4.0], lo=2.0, hi=4.0, unit="kg")
    # Hz, control update rate: a whole number of integrator steps per period
    rate: float = param(500.0, lo=0.0, open="lo", unit="Hz", cross="≤ 1 / integrator.dt")
    q_weights: list[float] = field(default_factory=list)  # LQR state weights (empty: defaults)
    r_weights: list[float] = field(default_factory=list)  # LQR input weights (empty: defaults)
    # ground: the speed loops hold the inertial body u, v; air: the air-relative u, v (body
    # velocity minus the wind at the CG, an air-data estimate); w, Z, attitudes stay inertial
    velocity_reference: str = param("ground", choices=("ground", "air"))


@dataclass
class TurbulenceConfig:
    """Continuous Dryden turbulence, MIL-F-8785C low-altitude forms (physics-reference §4.1)."""

    level: str = param("severe", choices=TURBULENCE_LEVELS)
    # wind speed at 20 ft that sets the intensities; 0 with level none (validate_sim)
    w20_kt: float = param(45.0, lo=0.0, hi=100.0, unit="kt")
    # m; the MIL-F-8785C low-altitude model holds below 1000 ft
    altitude: float = param(5.0, lo=0.5, hi=304.8, unit="m", note="low-altitude model")
    # m, b for the angular components (the study's "length scale", hub-to-hub distance)
    wingspan: float = param(0.6096, lo=0.0, hi=100.0, open="lo", unit="m")
    # m, replaces L_u = L_v = L_w when set
    scale_length_override: Optional[float] = param(None, lo=0.0, hi=1.0e4, open="lo", unit="m")
    # m/s, floor of V in the filters (hover)
    min_airspeed: float = param(1.0, lo=0.0, hi=1000.0, open="lo", unit="m/s")
    # s, the Dryden filters' own step, one unit-normal draw per step of it, so that the
    # realisation (the weather) does not change with the integrator step: it divides
    # integrator.dt (several Dryden steps per integrator step) or is a whole multiple of it (the
    # turbulence held over whole steps) (hexfdi/sim/loop.py); None: the integrator step itself
    # (the records made before the field)
    noise_dt: Optional[float] = param(0.002, lo=0.0, hi=0.01, open="lo", unit="s",
                                      cross="a whole multiple or fraction of integrator.dt")
    angular: bool = True  # p, q, r on/off
    # MathWorks sign variants
    angular_signs: str = param("-q+r", choices=("-q+r", "+q-r", "+q+r"))


@dataclass
class GustConfig:
    """"1-cosine" gust in earth axes (physics-reference §4.2).

    ``direction`` is the direction in which the air moves (earth axes X north/forward, Y east,
    Z down), the flight-dynamics convention. The paper's vectors are the opposite: its "10(−i)"
    gust (Fig. 11b, 15: less nose-down pitch, rotor 1 faster, rotor 4 slower) is
    ``direction=[1, 0, 0]`` here. The Table 1 direction sets are symmetric, so the grid is not
    affected; the report picks its figure scenarios with this mapping. The direction is
    normalised by the simulator; it must be non-zero when a gust is selected (validate_sim).
    """

    kind: str = param("none", choices=("none", "one_minus_cosine"))
    magnitude: float = param(0.0, lo=0.0, hi=30.0, unit="m/s")  # V_m
    direction: list[float] = param([1.0, 0.0, 0.0], open="both", length=3, parts="X, Y, Z")
    start: float = param(2.0, lo=0.0, unit="s")  # inside the record when selected (validate_sim)
    # rise and fall of the 1-cosine ramps: positive (the ramp divides by them)
    rise: float = param(2.0, lo=0.0, open="lo", unit="s")
    hold: float = param(2.0, lo=0.0, unit="s")
    fall: float = param(2.0, lo=0.0, open="lo", unit="s")


@dataclass
class RotorFaultConfig:
    """One degraded rotor: commanded speed × (1 − degradation) from onset (over ramp)."""

    rotor: int = param(1, lo=1, cross="≤ vehicle.n_rotors")
    degradation: float = param(0.0, lo=0.0, hi=1.0)
    onset: float = param(2.0, lo=0.0, unit="s")  # inside the record when selected (validate_sim)
    ramp: float = param(0.0, lo=0.0, unit="s")  # 0 = abrupt


@dataclass
class FaultConfig:
    kind: str = param("none", choices=("none", "rotor"))
    rotor: int = param(1, lo=1, cross="≤ vehicle.n_rotors")
    degradation: float = param(0.0, lo=0.0, hi=1.0)
    onset: float = param(2.0, lo=0.0, unit="s")
    ramp: float = param(0.0, lo=0.0, unit="s")
    additional: list[RotorFaultConfig] = field(default_factory=list)


@dataclass
class SensorsConfig:
    """Sampling and sensor errors (defaults documented in hexfdi/sim/sensors.py)."""

    # Hz, output sampling rate: a whole number of integrator steps per sample
    fs: float = param(10.0, lo=0.0, open="lo", unit="Hz", cross="≤ 1 / integrator.dt")
    anti_alias: str = param("block_mean", choices=("block_mean", "none"))
    full_rate: bool = False  # also keep every integrator step
    # Noise: foil-gauge bridge 0.2–1 µε rms at 10 Hz; MPU-6000 datasheet (PS-MPU-6000A-00 rev
    # 3.4) densities 400 µg/√Hz and 0.005 °/s/√Hz over the 5 Hz band. Biases default to 0 (gauges
    # tared and IMU zeroed before flight, as the study assumes); strain_bias=1e-6 studies them.
    strain_noise: float = param(0.5e-6, lo=0.0)  # strain rms
    strain_bias: float = param(0.0, lo=0.0)  # strain, std of the per-gauge constant bias
    accel_noise: float = param(8.8e-3, lo=0.0)  # m/s² rms at fs
    accel_bias: float = param(0.0, lo=0.0)  # m/s²
    gyro_noise: float = param(1.95e-4, lo=0.0)  # rad/s rms at fs
    gyro_bias: float = param(0.0, lo=0.0)  # rad/s
    tip_accel_noise: float = param(8.8e-3, lo=0.0)  # m/s² rms at fs
    tip_accel_bias: float = param(0.0, lo=0.0)  # m/s²
    # Strain gauges zeroed on the ground before flight (level, booms under their own and the
    # motor/rotor weight): the records subtract that static strain (hexfdi/sim/simulate.py).
    tare: bool = True


@dataclass
class IntegratorConfig:
    # rosw: Rosenbrock-W (rosw_tableau: ROS34PW2, L-stable; ROS3Pw, 3 stages, A-stable, order 2
    # with our W, the default through conf/sim/numerics/fast.yaml; ROS2), inflow states
    # linearly implicit, rigid body and motors explicit; rk4: classical RK4 with automatic
    # sub-steps (the reference, ~3.5x slower).
    # Booms are propagated exactly (ZOH) in both. See hexfdi/sim/integrators.py.
    method: str = param("rosw", choices=("rosw", "rk4"))
    # Rosenbrock-W tableau (hexfdi/sim/integrators.py ROSW_METHODS): ros3pw (3 stages),
    # ros34pw2 (4 stages, L-stable), ros2
    rosw_tableau: str = param("ros34pw2", choices=ROSW_TABLEAUX)
    dt: float = param(0.002, lo=0.0, hi=0.01, open="lo", unit="s",
                      note="the inflow and motor lags need ≤ 10 ms")
    divergence_limit: float = param(1e6, lo=0.0, open="lo")  # |state| above this stops the run


@dataclass
class SimConfig:
    vehicle: VehicleConfig = field(default_factory=VehicleConfig)
    rotor: RotorConfig = field(default_factory=RotorConfig)
    boom: BoomConfig = field(default_factory=BoomConfig)
    controller: ControllerConfig = field(default_factory=ControllerConfig)
    turbulence: TurbulenceConfig = field(default_factory=TurbulenceConfig)
    gust: GustConfig = field(default_factory=GustConfig)
    fault: FaultConfig = field(default_factory=FaultConfig)
    sensors: SensorsConfig = field(default_factory=SensorsConfig)
    integrator: IntegratorConfig = field(default_factory=IntegratorConfig)
    flight: FlightConfig = field(default_factory=FlightConfig)
    # s; a whole number of output samples at sensors.fs (validate_sim)
    duration: float = param(30.0, lo=0.0, hi=MAX_DURATION, open="lo", unit="s")
    # drives every random stream of the run (turbulence, sensor noise)
    seed: int = param(0, lo=0, hi=2**63 - 1)
    # What a run that diverges numerically or leaves controlled flight (tilt > 1 rad or altitude
    # error > 5 m, hexfdi/sim/simulate.py LOST_*) does: "error" raises SimulationDiverged /
    # VehicleLost (the CLI default); "truncate" keeps the record up to the last whole sample
    # before the loss and marks it in the metadata (``status``), so a study can go on and
    # report it.
    on_divergence: str = param("error", choices=("error", "truncate"))


# --------------------------------------------------------------------------------------------
# study-level groups
# --------------------------------------------------------------------------------------------


@dataclass
class GridBlock:
    """One row of a scenario table (mission.md §2): a cartesian product of its lists."""

    # train | test | figure (report figures only, never in Table 4)
    phase: str = param(MISSING, choices=("train", "test", "figure"))
    health: str = param(MISSING, choices=("healthy", "gust", "fault"))
    speeds: list[float] = param(MISSING, lo=0.0, hi=10.0, unit="m/s")
    weights: list[float] = param(MISSING, lo=2.0, hi=4.0, unit="kg")
    turbulence: str = param("severe", choices=TURBULENCE_LEVELS)
    duration: float = param(MISSING, lo=0.0, hi=MAX_DURATION, open="lo", unit="s")
    degradations: list[float] = param([], lo=0.0, hi=1.0)  # fraction, fault blocks
    rotors: list[int] = param([], lo=1, cross="≤ sim.vehicle.n_rotors")  # fault blocks
    gust_magnitudes: list[float] = field(default_factory=list)  # m/s, per direction vector norm
    gust_directions: list[list[float]] = field(default_factory=list)  # earth axes
    label: str = ""  # e.g. "modeled" / "unmodeled" flight states (report grouping)
    # extra axes (hexfdi/scenarios.py): each value adds '-o<onset>' / '-s<start>' to the ids;
    # empty = the conf/sim/fault or conf/sim/gust default and ids without a suffix (Table 1)
    onsets: list[float] = field(default_factory=list)  # s, fault onset times, fault blocks
    gust_starts: list[float] = field(default_factory=list)  # s, gust start times, gust blocks
    # Hydra overrides of this block's scenarios (sim.* keys the axes do not set), applied after
    # the scenario's own and before the study's; part of the ids (-<tag>) and so of the seeds
    overrides: list[str] = field(default_factory=list)
    tag: str = ""  # id suffix of an overridden block ('' = 'x' + 6 hex digits of the overrides)


@dataclass
class GridConfig:
    name: str = MISSING
    blocks: list[GridBlock] = field(default_factory=list)
    seed: int = 2022  # study seed; each scenario derives its own from its id
    # Hydra overrides appended to every scenario's own (so they win): the study variant
    overrides: list[str] = field(default_factory=list)


def strain_channels(n_rotors: Any) -> list[str]:
    """``strain_out_1`` … ``strain_out_<n_rotors>``: one out-of-plane root strain per boom."""
    return [f"strain_out_{i}" for i in range(1, int(n_rotors) + 1)]


# features.channels follows the vehicle: an octocopter's features hold its eight booms (the
# value resolves to the same list as before for the hexacopter, so no hash moved)
if not OmegaConf.has_resolver("hexfdi.strain_channels"):
    OmegaConf.register_new_resolver("hexfdi.strain_channels", strain_channels)
STRAIN_CHANNELS_OF_VEHICLE = "${hexfdi.strain_channels:${sim.vehicle.n_rotors}}"


@dataclass
class FeaturesConfig:
    window: float = param(1.0, unit="s", cross="≥ 1 / sim.sensors.fs")
    # monitoring stride (training windows are disjoint: stride = window)
    stride: float = param(0.1, unit="s", cross="≥ 1 / sim.sensors.fs")
    # the out-of-plane root strain of every boom of the vehicle (strain_out_1..n_rotors), or the
    # columns listed
    channels: list[str] = STRAIN_CHANNELS_OF_VEHICLE  # type: ignore[assignment]
    statistic: str = param("mean", choices=("mean",))
    balance: bool = True
    drop_straddling: bool = True


@dataclass
class PerceptronConfig:
    optimizer: str = param("lbfgs", choices=("lbfgs", "adam"))
    lr: float = param(0.05, lo=0.0, open="lo")
    max_epochs: int = param(500, lo=1)
    patience: int = param(20, lo=1)
    weight_decay: float = 0.0
    # learn/val/test: 3 positive fractions summing to 1 (validate)
    split: list[float] = field(default_factory=lambda: [0.5, 0.25, 0.25])
    seed: int = 0


@dataclass
class RegressionConfig:
    rotors: list[int] = param([1, 2, 6], lo=1, cross="≤ sim.vehicle.n_rotors")
    alpha: float = param(0.05, lo=0.0, hi=0.5, open="both")
    interval: str = param("observation", choices=("observation", "curve"))
    simultaneous: bool = True  # Scheffé


@dataclass
class ModelConfig:
    """The diagnoser the train and monitor stages run: ``model=<name>`` selects
    conf/model/<name>.yaml, which sets ``name`` (a method of hexfdi.diagnosers.REGISTRY) and its
    ``params``; ``perceptron`` and ``regression`` are the paper's settings, which the other
    methods reuse for the parts they share with it."""

    name: str = "paper"  # one of hexfdi.diagnosers.REGISTRY (validate)
    params: dict[str, Any] = field(default_factory=dict)
    perceptron: PerceptronConfig = field(default_factory=PerceptronConfig)
    regression: RegressionConfig = field(default_factory=RegressionConfig)


MONITOR_TIME_UNITS = {"s": 1.0, "ms": 1e-3, "us": 1e-6, "ns": 1e-9}  # seconds per unit
MONITOR_STRAIN_UNITS = {"strain": 1.0, "microstrain": 1e-6}  # strain per unit


@dataclass
class MonitorConfig:
    """The online monitor and its input contract (README "Use the monitor on your own flight
    data"; hexfdi/monitor/contract.py checks the input against it before any decision)."""

    input: str = ""  # Parquet, CSV or PX4 ULog (.ulg) log, or "-" for a CSV stream on stdin
    model: str = ""  # model.json path, or an MLflow run id / runs:/ / models:/ URI
    output: str = ""  # decisions Parquet ('': hexfdi.names.monitor_default_output)
    plot: bool = True
    time_column: str = "t"
    # unit of the time column (PX4 logs: us)
    time_unit: str = param("s", choices=tuple(MONITOR_TIME_UNITS))
    # the six boom strain columns: a list in boom order 1..6, or a mapping from the input's
    # column names to the model's channels, e.g. {sg1: strain_out_1, ..., sg6: strain_out_6}
    channels: Any = None  # None: the model's own channel names (strain_out_1..6)
    # strain | microstrain (or a positive factor to strain): monitor_strain_factor
    strain_unit: str = "strain"
    # auto (when the rate differs or times are off-grid) | true | false, any case (validate)
    resample: str = "auto"
    ulog_topic: str = ""  # PX4 ULog: the topic holding the strains (required for .ulg)
    # s of constant signal that marks a channel dead
    dead_channel_window: float = param(1.0, lo=0.0, open="lo", unit="s")
    # plausibility of a window (hexfdi/monitor/plausibility.py), from physics and sensor config:
    # Pa, boom material (6061-T6 aluminium, ASM handbook)
    yield_stress: float = param(276e6, lo=0.0, open="lo", unit="Pa")
    # g, largest specific force (6 T(Ω_max) / 2 kg g = 4.5 g)
    max_load_factor: float = param(5.0, lo=1.0, unit="g")
    spike_z: float = param(10.0, lo=3.0)  # robust z-score of an isolated one-sample outlier
    # stuck: window std below this x sim.sensors.strain_noise
    stuck_noise_fraction: float = param(0.1, lo=0.0, hi=1.0)


def monitor_strain_factor(unit: Any) -> float:
    """Strain per input unit of ``monitor.strain_unit`` (a name or a positive factor)."""
    name = str(unit).strip().lower()
    if name in MONITOR_STRAIN_UNITS:
        return MONITOR_STRAIN_UNITS[name]
    try:
        f = float(name)
    except ValueError:
        f = math.nan
    if not (math.isfinite(f) and f > 0.0):
        raise ConfigError(f"monitor.strain_unit = {unit!r} is not one of strain|microstrain "
                          "or a positive factor to strain")
    return f


@dataclass
class TrackingConfig:
    enabled: bool = True
    uri: str = ""  # '' = sqlite:///<paths.results>/mlflow.db
    artifact_root: str = ""  # '' = <paths.results>/mlartifacts
    experiment: str = ""  # '' = hexfdi-<study>


@dataclass
class PathsConfig:
    results: str = "results"
    reports: str = "reports"
    output: str = "${paths.results}/simulation.parquet"  # the file `hexfdi simulate` writes
    study_dir: str = "${paths.results}/${study}"
    index: str = "${paths.study_dir}/scenarios.parquet"
    sim_dir: str = "${paths.study_dir}/sim"
    features: str = "${paths.study_dir}/features/train.parquet"
    model_dir: str = "${paths.study_dir}/model"
    monitor_dir: str = "${paths.study_dir}/monitor"
    report_dir: str = "${paths.reports}/${study}"


@dataclass
class ScenarioConfig:
    """Identity of a run; the workflow sets it per scenario (hexfdi.scenarios)."""

    id: str = "adhoc"
    # train | test | figure | adhoc
    phase: str = param("adhoc", choices=("train", "test", "figure", "adhoc"))
    label: str = ""  # report grouping, e.g. "modeled" / "unmodeled" flight states


@dataclass
class Config:
    scenario: ScenarioConfig = field(default_factory=ScenarioConfig)
    sim: SimConfig = field(default_factory=SimConfig)
    grid: GridConfig = field(default_factory=GridConfig)
    features: FeaturesConfig = field(default_factory=FeaturesConfig)
    model: ModelConfig = field(default_factory=ModelConfig)
    monitor: MonitorConfig = field(default_factory=MonitorConfig)
    tracking: TrackingConfig = field(default_factory=TrackingConfig)
    paths: PathsConfig = field(default_factory=PathsConfig)
    study: str = "default"


SIM_GROUPS = {
    "vehicle": VehicleConfig,
    "rotor": RotorConfig,
    "boom": BoomConfig,
    "controller": ControllerConfig,
    "turbulence": TurbulenceConfig,
    "gust": GustConfig,
    "fault": FaultConfig,
    "sensors": SensorsConfig,
    "integrator": IntegratorConfig,
}
TOP_GROUPS = {
    "sim": SimConfig,
    "grid": GridConfig,
    "features": FeaturesConfig,
    "model": ModelConfig,
    "monitor": MonitorConfig,
    "tracking": TrackingConfig,
    "paths": PathsConfig,
}

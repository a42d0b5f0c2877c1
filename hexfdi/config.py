"""Typed configuration of hexfdi: schemas, composition and validation, all in one place.

Every Hydra config group in ``conf/`` is backed by a dataclass registered in Hydra's ConfigStore,
so a typo'd key or a value of the wrong type is rejected when the configuration is composed.
Range checks that types cannot express live in :func:`validate`; they run before any work starts
and fail with one line naming the key, the value and the allowed range (:class:`ConfigError`).

Units are SI unless a field name says otherwise (``_deg``, ``_kt``).

Group selections may be written with a dot as well as with Hydra's slash, because users and the
study scripts name them that way: ``sim.turbulence=light`` is read as ``sim/turbulence=light``
(see :func:`normalise_overrides`).

Composition speed (``hexfdi <stage> --cfg`` is meant to answer in well under a second): Hydra's
pass over the defaults list of the ~34 config nodes (config files and their schemas) costs
0.6–0.7 s of CPU, most of it OmegaConf deep copies of the structured schemas, and importing
hydra's ConfigStore and converting the schemas into it another 0.2–0.3 s. So the schemas are
registered only when Hydra composes (:func:`register_schemas`), and :func:`compose` runs that
pass once per set of group selections and keeps its result, in the process and on disk
(:func:`_base_config`); the value overrides are then applied to a copy as Hydra applies them
after that pass, plain ones (numbers, names, paths) without importing hydra at all. What is
left is importing omegaconf (0.1–0.2 s) and this module: ``hexfdi simulate --cfg …`` took
0.40 s of CPU (0.58 s wall) against 1.02 s (1.47 s) before, median of 5 fresh processes on the
shared 2-core machine at load ~8 (benchmarks/bench_startup.py). The first compose of a new set
of group selections costs what Hydra costs (``--cfg, first`` in that benchmark: 1.3 s of CPU).
"""

from __future__ import annotations

import copy
import hashlib
import json
import math
import os
import pickle
import re
import sys
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Optional

from omegaconf import MISSING, DictConfig, OmegaConf

CONF_DIR = Path(__file__).resolve().parent.parent / "conf"


class ConfigError(ValueError):
    """A configuration value outside its allowed range (message: key, value, allowed range)."""


# --------------------------------------------------------------------------------------------
# sim: physical model
# --------------------------------------------------------------------------------------------


@dataclass
class FlightConfig:
    """Commanded steady level flight: body forward speed, gross weight, altitude and heading."""

    speed: float = 6.0  # m/s, commanded body forward speed u
    weight: float = 3.0  # kg, gross weight (payload at the CG)
    altitude: float = 5.0  # m above ground, held by the controller
    heading: float = 0.0  # rad, commanded ψ
    speed_final: Optional[float] = None  # m/s, optional step of the command ...
    speed_change_time: float = 0.0  # s ... at this time


@dataclass
class VehicleConfig:
    """Airframe: geometry, mass properties and fuselage drag (physics-reference §1.2–1.3)."""

    name: str = "rpi_hexacopter"
    hub_to_hub: float = 0.6096  # m, rotor hub-to-hub diameter (2 ft)
    n_rotors: int = 6  # evenly spaced rotors, one boom each (hexfdi/sim/layout.py)
    rotor_azimuth_offset_deg: float = 0.0  # deg, rotor 1 clockwise from the nose
    spin: list[float] = field(default_factory=lambda: [1.0, -1.0, 1.0, -1.0, 1.0, -1.0])  # +1 CCW
    boom_plane_offset: float = 0.03  # m, rotor/boom plane above the CG (d)
    inertia_ref: list[float] = field(default_factory=lambda: [0.028, 0.028, 0.054])  # kg m²
    inertia_ref_weight: float = 2.0  # kg, gross weight at which inertia_ref holds
    inertia_growth: float = 0.05  # fractional inertia increase per kg of payload
    drag_area: list[float] = field(default_factory=lambda: [0.015, 0.015, 0.015])  # m², f_x,y,z
    rho: float = 1.225  # kg/m³
    g: float = 9.81  # m/s²


@dataclass
class RotorConfig:
    """Fixed-pitch rotor for blade element theory and its inflow model (physics-reference §2)."""

    name: str = "apc10x4.7"
    n_blades: int = 2
    radius: float = 0.127  # m
    chord: float = 0.022  # m
    root_cutout: float = 0.15  # fraction of R
    pitch: float = 0.119  # m, geometric pitch (4.7 in)
    zero_lift_angle_deg: float = -4.0  # camber
    cl_alpha: float = 5.7  # 1/rad
    cd0: float = 0.015
    cd2: float = 0.8  # 1/rad²
    cl_max: float = 1.2
    n_radial: int = 8  # Gauss points
    n_azimuth: int = 12  # uniform stations
    inflow: str = "peters_he"  # peters_he | pitt_peters
    n_harmonics: int = 3  # Peters–He highest harmonic
    max_power: int = 4  # Peters–He highest radial power
    # Peters–He damping order (fidelity study H4, hexfdi/sim/inflow.py INFLOW_FORMS): v_linv
    # K α' + [V] L⁻¹ α = ½τ (Peters & He, the default) | linv_v K α' + L⁻¹ [V] α = ½τ
    inflow_form: str = "v_linv"
    # true: V_T instead of the mass flow V on the higher axisymmetric (r = 0) states, a variant
    # some codes use (in hover V_T = λ_m, V = 2λ_m)
    inflow_vt_axisymmetric: bool = False
    tau_motor: float = 0.04  # s, first-order motor lag
    omega_min: float = 0.0  # rad/s, lowest commanded speed (0: a rotor may be stopped)
    omega_max: float = 940.0  # rad/s
    spin_inertia: float = 5e-5  # kg m²


@dataclass
class BoomConfig:
    """Euler–Bernoulli booms (paper Table 5; physics-reference §3)."""

    length: float = 0.2617  # m
    outer: float = 0.0156  # m, outer side of the hollow square section (a = b)
    inner: float = 0.0130  # m
    EI: float = 179.0  # N m²
    density: float = 2700.0  # kg/m³
    tip_mass: float = 0.075  # kg, motor + rotor + mount
    tip_rotary_inertia: float = 0.0  # kg m²
    damping_ratio: float = 0.02  # modal ζ
    coupling: str = "two_way"  # two_way | one_way
    # thrust: the rotor thrust alone bends the boom (the paper reads every strain change as a thrust
    # change; conf/fidelity/decisions.md H5); all: every rotor load (thrust, in-plane forces, hub
    # moments). The in-plane forces and hub moments act on the rigid body either way.
    tip_loads: str = "thrust"  # thrust | all


@dataclass
class ControllerConfig:
    """Gain-scheduled feedback controller designed on the model linearised at trim points."""

    design: str = "lqr"  # lqr (with integral action) | pid (McKay et al. cascade, fidelity H3)
    schedule_speeds: list[float] = field(default_factory=lambda: [0.0, 2.0, 4.0, 6.0, 8.0, 10.0])
    schedule_weights: list[float] = field(default_factory=lambda: [2.0, 3.0, 4.0])
    rate: float = 500.0  # Hz, control update rate
    q_weights: list[float] = field(default_factory=list)  # LQR state weights (empty: defaults)
    r_weights: list[float] = field(default_factory=list)  # LQR input weights (empty: defaults)
    # ground: the speed loops hold the inertial body u, v; air: the air-relative u, v (body
    # velocity minus the wind at the CG, an air-data estimate); w, Z, attitudes stay inertial
    velocity_reference: str = "ground"  # ground | air


@dataclass
class TurbulenceConfig:
    """Continuous Dryden turbulence, MIL-F-8785C low-altitude forms (physics-reference §4.1)."""

    level: str = "severe"  # none | light | moderate | severe
    w20_kt: float = 45.0  # wind speed at 20 ft that sets the intensities
    altitude: float = 5.0  # m
    wingspan: float = 0.6096  # m, b for the angular components (the study's "length scale")
    scale_length_override: Optional[float] = None  # m, replaces L_u = L_v = L_w when set
    min_airspeed: float = 1.0  # m/s, floor of V in the filters
    angular: bool = True
    angular_signs: str = "-q+r"  # MathWorks sign variants: -q+r | +q-r | +q+r


@dataclass
class GustConfig:
    """"1-cosine" gust in earth axes (physics-reference §4.2).

    ``direction`` is the direction in which the air moves (earth axes X north/forward, Y east,
    Z down), the flight-dynamics convention. The paper's vectors are the opposite: its "10(−i)"
    gust (Fig. 11b, 15: less nose-down pitch, rotor 1 faster, rotor 4 slower) is
    ``direction=[1, 0, 0]`` here. The Table 1 direction sets are symmetric, so the grid is not
    affected; the report picks its figure scenarios with this mapping.
    """

    kind: str = "none"  # none | one_minus_cosine
    magnitude: float = 0.0  # m/s
    direction: list[float] = field(default_factory=lambda: [1.0, 0.0, 0.0])  # earth X, Y, Z
    start: float = 2.0  # s
    rise: float = 2.0  # s
    hold: float = 2.0  # s
    fall: float = 2.0  # s


@dataclass
class RotorFaultConfig:
    """One degraded rotor: commanded speed × (1 − degradation) from onset (over ramp)."""

    rotor: int = 1  # 1..6
    degradation: float = 0.0  # 0..1
    onset: float = 2.0  # s
    ramp: float = 0.0  # s, 0 = abrupt


@dataclass
class FaultConfig:
    kind: str = "none"  # none | rotor
    rotor: int = 1
    degradation: float = 0.0
    onset: float = 2.0
    ramp: float = 0.0
    additional: list[RotorFaultConfig] = field(default_factory=list)


@dataclass
class SensorsConfig:
    """Sampling and sensor errors (defaults documented in hexfdi/sim/sensors.py)."""

    fs: float = 10.0  # Hz, output sampling rate
    anti_alias: str = "block_mean"  # block_mean | none
    full_rate: bool = False  # also keep every integrator step
    # Noise: foil-gauge bridge 0.2–1 µε rms at 10 Hz; MPU-6000 datasheet (PS-MPU-6000A-00 rev
    # 3.4) densities 400 µg/√Hz and 0.005 °/s/√Hz over the 5 Hz band. Biases default to 0 (gauges
    # tared and IMU zeroed before flight, as the study assumes); strain_bias=1e-6 studies them.
    strain_noise: float = 0.5e-6  # strain rms
    strain_bias: float = 0.0  # strain, std of the per-gauge constant bias
    accel_noise: float = 8.8e-3  # m/s² rms at fs
    accel_bias: float = 0.0  # m/s²
    gyro_noise: float = 1.95e-4  # rad/s rms at fs
    gyro_bias: float = 0.0  # rad/s
    tip_accel_noise: float = 8.8e-3  # m/s² rms at fs
    tip_accel_bias: float = 0.0  # m/s²
    # Strain gauges zeroed on the ground before flight (level, booms under their own and the
    # motor/rotor weight): the records subtract that static strain (hexfdi/sim/simulate.py).
    tare: bool = True


# Rosenbrock-W tableaux of hexfdi.sim.model.ROSW_METHODS (tests/sim/test_integrator.py checks)
ROSW_TABLEAUX = ("ros3pw", "ros34pw2", "ros2")


@dataclass
class IntegratorConfig:
    # rosw: Rosenbrock-W (rosw_tableau: ROS34PW2, L-stable, the default; ROS3Pw, 3 stages,
    # A-stable, order 2 with our W; ROS2), inflow states linearly implicit, rigid body and
    # motors explicit; rk4: classical RK4 with automatic sub-steps (the reference, ~3.5x slower).
    # Booms are propagated exactly (ZOH) in both. See hexfdi/sim/model.py.
    method: str = "rosw"
    # Rosenbrock-W tableau (hexfdi/sim/model.py ROSW_METHODS): ros3pw (3 stages), ros34pw2
    # (4 stages, L-stable), ros2
    rosw_tableau: str = "ros34pw2"
    dt: float = 0.002  # s
    divergence_limit: float = 1e6  # |state| above this stops the run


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
    duration: float = 30.0  # s
    seed: int = 0  # drives every random stream of the run (turbulence, sensor noise)
    # What a run that diverges numerically or leaves controlled flight (tilt > 1 rad or altitude
    # error > 5 m, hexfdi/sim/simulate.py LOST_*) does: "error" raises SimulationDiverged /
    # VehicleLost (the CLI default); "truncate" keeps the record up to the last whole sample
    # before the loss and marks it in the metadata (``status``), so a study can go on and
    # report it.
    on_divergence: str = "error"


# --------------------------------------------------------------------------------------------
# study-level groups
# --------------------------------------------------------------------------------------------


@dataclass
class GridBlock:
    """One row of a scenario table (mission.md §2): a cartesian product of its lists."""

    phase: str = MISSING  # train | test | figure (report figures only, never in Table 4)
    health: str = MISSING  # healthy | gust | fault
    speeds: list[float] = MISSING  # m/s
    weights: list[float] = MISSING  # kg
    turbulence: str = "severe"
    duration: float = MISSING  # s
    degradations: list[float] = field(default_factory=list)  # fraction, fault blocks
    rotors: list[int] = field(default_factory=list)  # fault blocks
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
    window: float = 1.0  # s
    stride: float = 0.1  # s, monitoring stride (training windows are disjoint: stride = window)
    # the out-of-plane root strain of every boom of the vehicle (strain_out_1..n_rotors), or the
    # columns listed
    channels: list[str] = STRAIN_CHANNELS_OF_VEHICLE  # type: ignore[assignment]
    statistic: str = "mean"
    balance: bool = True
    drop_straddling: bool = True


@dataclass
class PerceptronConfig:
    optimizer: str = "lbfgs"  # lbfgs | adam
    lr: float = 0.05
    max_epochs: int = 500
    patience: int = 20
    weight_decay: float = 0.0
    split: list[float] = field(default_factory=lambda: [0.5, 0.25, 0.25])  # learn/val/test
    seed: int = 0


@dataclass
class RegressionConfig:
    rotors: list[int] = field(default_factory=lambda: [1, 2, 6])
    alpha: float = 0.05
    interval: str = "observation"  # observation | curve
    simultaneous: bool = True  # Scheffé


@dataclass
class ModelConfig:
    """The diagnoser the train and monitor stages run: ``model=<name>`` selects
    conf/model/<name>.yaml, which sets ``name`` (a method of hexfdi.diagnosers.REGISTRY) and its
    ``params``; ``perceptron`` and ``regression`` are the paper's settings, which the other
    methods reuse for the parts they share with it."""

    name: str = "paper"
    params: dict[str, Any] = field(default_factory=dict)
    perceptron: PerceptronConfig = field(default_factory=PerceptronConfig)
    regression: RegressionConfig = field(default_factory=RegressionConfig)


@dataclass
class MonitorConfig:
    """The online monitor and its input contract (README "Use the monitor on your own flight
    data"; hexfdi/monitor/contract.py checks the input against it before any decision)."""

    input: str = ""  # Parquet, CSV or PX4 ULog (.ulg) log, or "-" for a CSV stream on stdin
    model: str = ""  # model.json path, or an MLflow run id / runs:/ / models:/ URI
    output: str = ""  # decisions Parquet ('': hexfdi.names.monitor_default_output)
    plot: bool = True
    time_column: str = "t"
    time_unit: str = "s"  # s | ms | us | ns: unit of the time column (PX4 logs: us)
    # the six boom strain columns: a list in boom order 1..6, or a mapping from the input's
    # column names to the model's channels, e.g. {sg1: strain_out_1, ..., sg6: strain_out_6}
    channels: Any = None  # None: the model's own channel names (strain_out_1..6)
    strain_unit: str = "strain"  # strain | microstrain (or a positive factor to strain)
    resample: str = "auto"  # auto (when the rate differs or times are off-grid) | true | false
    ulog_topic: str = ""  # PX4 ULog: the topic holding the strains (required for .ulg)
    dead_channel_window: float = 1.0  # s of constant signal that marks a channel dead
    # plausibility of a window (hexfdi/monitor/plausibility.py), from physics and sensor config:
    yield_stress: float = 276e6  # Pa, boom material (6061-T6 aluminium, ASM handbook)
    max_load_factor: float = 5.0  # g, largest specific force (6 T(Ω_max) / 2 kg g = 4.5 g)
    spike_z: float = 10.0  # robust z-score of an isolated one-sample outlier
    stuck_noise_fraction: float = 0.1  # stuck: window std below this x sim.sensors.strain_noise


MONITOR_TIME_UNITS = {"s": 1.0, "ms": 1e-3, "us": 1e-6, "ns": 1e-9}  # seconds per unit
MONITOR_STRAIN_UNITS = {"strain": 1.0, "microstrain": 1e-6}  # strain per unit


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
    phase: str = "adhoc"  # train | test | figure | adhoc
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


_REGISTERED = False


def register_schemas() -> None:
    """Put the schemas into Hydra's ConfigStore (``base_config``, ``<group>/base_<group>``), once
    per process. Every Hydra composition of ``conf/`` needs it first; importing this module does
    not do it (hydra's import and the schema conversion cost 0.2–0.3 s)."""
    global _REGISTERED
    if _REGISTERED:
        return
    from hydra.core.config_store import ConfigStore

    cs = ConfigStore.instance()
    cs.store(name="base_config", node=Config)
    for name, node in TOP_GROUPS.items():
        cs.store(group=name, name=f"base_{name}", node=node)
    for name, node in SIM_GROUPS.items():
        cs.store(group=f"sim/{name}", name=f"base_{name}", node=node)
    _REGISTERED = True


# --------------------------------------------------------------------------------------------
# composition
# --------------------------------------------------------------------------------------------


def group_options(group: str) -> list[str]:
    """The options of a config group, e.g. ``group_options("sim/turbulence")``."""
    d = CONF_DIR / group
    return sorted(p.stem for p in d.glob("*.yaml")) if d.is_dir() else []


def normalise_overrides(overrides: Sequence[str]) -> list[str]:
    """Rewrite dotted group selections (``sim.gust=none``) into Hydra's form (``sim/gust=none``).

    Only a bare option name on a key that is a config group is rewritten; an unknown option is
    reported with the list of valid ones instead of Hydra's type error.
    """
    from hexfdi.names import check_name

    out = []
    for ov in overrides:
        key, sep, value = ov.partition("=")
        bare = key.lstrip("+~")
        group = bare.replace(".", "/")
        if sep and bare in ("study", "grid"):
            check_name(bare, value)  # a folder name / a conf/grid file: no '/', '..'
        if sep and key.startswith("+") and "/" not in bare and not (CONF_DIR / group).is_dir():
            _check_schema_key(key, bare)
        if sep and "." in bare and (CONF_DIR / group).is_dir() and "/" not in bare:
            options = group_options(group)
            if value not in options:
                raise ConfigError(f"{bare}: '{value}' is not one of {'|'.join(options)}")
            out.append(f"{key[: len(key) - len(bare)]}{group}={value}")
        else:
            out.append(ov)
    return out


def _check_schema_key(key: str, bare: str) -> None:
    """Hydra's ``+key=value`` appends a key the typed schema lacks (``+sim.flight.sped=9`` was
    composed and ignored); only keys of the schema may be given, so a typo fails here."""
    import dataclasses
    import difflib

    node: Any = Config
    parts = bare.split(".")
    for i, part in enumerate(parts):
        names = [f.name for f in dataclasses.fields(node)] if dataclasses.is_dataclass(node) else []
        if part not in names:
            where = ".".join(parts[:i]) or "the configuration"
            near = difflib.get_close_matches(part, names, n=1)
            hint = f"; did you mean '{'.'.join([*parts[:i], near[0]])}'?" if near else ""
            raise ConfigError(f"{key}: {where} has no key '{part}' (appending keys outside the "
                              f"schema is refused{hint})")
        hints = {f.name: f.type for f in dataclasses.fields(node)}
        sub = globals().get(str(hints[part]).split("[")[0]) if isinstance(hints[part], str) \
            else hints[part]
        node = sub


def compose(overrides: Sequence[str] = (), validate_config: bool = True) -> DictConfig:
    """Compose the configuration tree exactly as the ``hexfdi`` commands do.

    ``overrides`` are Hydra override strings (``["sim.gust.magnitude=10", "grid=smoke"]``). The
    result is resolved (no interpolations left), read-only, typed, and validated.

    Group selections (``sim/turbulence=light``) pick the base tree that Hydra composes from the
    defaults list (:func:`_base_config`, cached); the value overrides are applied to a copy of it
    with ``OmegaConf.update(cfg, key, value, merge=True)`` on the same struct-mode tree, which is
    what Hydra's compose does after that pass (``ConfigLoaderImpl._apply_overrides_to_config``).
    Plain overrides (:func:`_plain_overrides`: ``key=number|bool|null|name|path|[numbers]``)
    are read without importing hydra; any other override goes through Hydra's parser, and a list
    whose meaning depends on the rest of it (a group given twice, group ``+``/``~``, a package,
    a sweep, ``hydra.*``) through one whole Hydra compose. An override that fails on the plain
    path is redone by Hydra, so errors carry Hydra's message.
    """
    ovs = normalise_overrides(overrides)
    cfg = _compose_plain(ovs)
    if cfg is None:
        from hydra._internal.config_loader_impl import ConfigLoaderImpl
        from hydra.errors import HydraException
        from omegaconf.errors import OmegaConfBaseException

        try:
            split = _split_overrides(ovs)
            if split is None:
                cfg = _hydra_compose(ovs)
            else:
                groups, values = split
                cfg = copy.deepcopy(_base_config(groups))
                ConfigLoaderImpl._apply_overrides_to_config(values, cfg)
        except (HydraException, OmegaConfBaseException) as e:
            raise ConfigError(_one_line(e)) from None
    return finish_config(cfg, validate_config)


# Plain overrides, read as Hydra's grammar (hydra/grammar/OverrideLexer.g4) reads them: a dotted
# key of identifiers; a value that is one INT, FLOAT, BOOL or NULL token, a string that starts
# with a letter, '_' or '/' and holds only [A-Za-z0-9_./-] (one ID token or several tokens whose
# text Hydra keeps verbatim), or a flat list of numbers. Everything else is left to Hydra.
_PLAIN_KEY = re.compile(r"[A-Za-z_][A-Za-z0-9_]*(?:[./][A-Za-z_][A-Za-z0-9_]*)*")
_PLAIN_INT = re.compile(r"[+-]?(?:0|[1-9][0-9]*)")
_PLAIN_FLOAT = re.compile(r"[+-]?(?:(?:(?:0|[1-9][0-9]*)?\.[0-9]+|(?:0|[1-9][0-9]*)\.)"
                          r"(?:[eE][+-]?[0-9]+)?|(?:0|[1-9][0-9]*)[eE][+-]?[0-9]+)")
_PLAIN_STR = re.compile(r"[A-Za-z_/][A-Za-z0-9_./-]*")
_NOT_PLAIN = object()


def _plain_value(text: str) -> Any:
    """The value Hydra's parser gives ``text`` if it is plain, else ``_NOT_PLAIN``."""
    low = text.lower()
    if _PLAIN_INT.fullmatch(text):
        return int(text)
    if _PLAIN_FLOAT.fullmatch(text):
        return float(text)
    if low in ("true", "false"):
        return low == "true"
    if low == "null":
        return None
    if low.lstrip("+-") in ("inf", "nan") or low.startswith(("inf", "nan")):
        return _NOT_PLAIN  # FLOAT tokens in Hydra's lexer ("info", "nanny": left to Hydra)
    if _PLAIN_STR.fullmatch(text):
        return text
    if len(text) > 2 and text[0] == "[" and text[-1] == "]":
        items = [_plain_value(x) for x in text[1:-1].split(",")]
        if all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in items):
            return items
    return _NOT_PLAIN


def _plain_overrides(overrides: Sequence[str]) -> tuple[tuple[str, ...],
                                                       list[tuple[str, Any]]] | None:
    """(the group selections, sorted; the (key, value) overrides in order) if every override is
    plain and no group is selected twice, else None."""
    groups: dict[str, str] = {}
    values: list[tuple[str, Any]] = []
    for ov in overrides:
        key, sep, text = ov.partition("=")
        if not sep or not _PLAIN_KEY.fullmatch(key) or key.split(".")[0].split("/")[0] == "hydra":
            return None
        if (CONF_DIR / key).is_dir():
            if key in groups or not _PLAIN_STR.fullmatch(text) or "/" in text \
                    or text.lower() in ("true", "false", "null") \
                    or text not in group_options(key):
                return None
            groups[key] = ov
        elif "/" in key:
            return None
        else:
            value = _plain_value(text)
            if value is _NOT_PLAIN:
                return None
            values.append((key, value))
    return tuple(sorted(groups.values())), values


def _compose_plain(overrides: Sequence[str]) -> DictConfig | None:
    """The composed tree for a list of plain overrides without importing hydra when the base
    tree is cached, or None (the list is not plain, or an override failed: Hydra redoes it)."""
    from omegaconf.errors import OmegaConfBaseException

    plain = _plain_overrides(overrides)
    if plain is None:
        return None
    groups, values = plain
    try:
        base = _base_config(groups)
    except Exception:  # a Hydra error composing the selections: the Hydra path reports it
        return None
    try:
        cfg = copy.deepcopy(base)
        for key, value in values:
            OmegaConf.update(cfg, key, value, merge=True)
    except (OmegaConfBaseException, ValueError, KeyError, TypeError, AttributeError):
        return None
    return cfg


def _hydra_compose(overrides: Sequence[str]) -> DictConfig:
    """One whole Hydra compose of ``conf/`` (``config.yaml``) with ``overrides``."""
    from hydra import compose as hydra_compose
    from hydra import initialize_config_dir

    register_schemas()
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        return hydra_compose(config_name="config", overrides=list(overrides))


_PARSER: list[Any] = []  # Hydra's override parser, built once


def _split_overrides(overrides: Sequence[str]) -> tuple[tuple[str, ...], list[Any]] | None:
    """(the group selections, sorted; the parsed value overrides in order), or None when the
    list needs one whole Hydra compose (see :func:`compose`)."""
    from hydra.core.override_parser.overrides_parser import OverridesParser

    if not _PARSER:
        _PARSER.append(OverridesParser.create())
    groups: dict[str, str] = {}
    values = []
    for o in _PARSER[0].parse_overrides(list(overrides)):
        if o.is_hydra_override() or o.package is not None or o.is_sweep_override():
            return None
        if (CONF_DIR / o.key_or_group).is_dir():  # a config group, as Hydra's repository has
            if o.is_delete() or o.is_add() or o.is_force_add() or o.key_or_group in groups:
                return None
            groups[o.key_or_group] = o.input_line
        else:
            values.append(o)
    return tuple(sorted(groups.values())), values


_BASES: dict[tuple[str, ...], DictConfig] = {}  # this process's composed base trees


def _base_config(groups: tuple[str, ...]) -> DictConfig:
    """The tree Hydra composes for the group selections ``groups`` alone (not to be mutated).

    Kept in this process and pickled to ``$HEXFDI_CACHE/compose/<key>.pkl`` (default
    ~/.cache/hexfdi, beside the controller design cache), the key hashing what the tree depends
    on: every ``conf/**/*.yaml`` (path and bytes), this module's source (the schemas), the hydra
    (its ``__init__.py``), omegaconf and Python versions, and ``groups``. An unreadable cache
    file is composed anew; a cache folder that cannot be written is skipped (the compose is then
    as slow as Hydra's, 0.6–0.7 s, and the result the same).
    """
    if groups in _BASES:
        return _BASES[groups]
    path = _compose_cache_dir() / f"{_compose_key(groups)}.pkl"
    cfg = None
    try:
        with open(path, "rb") as f:
            cfg = pickle.load(f)
    except Exception:  # absent, truncated or from an incompatible library: compose anew
        cfg = None
    if not isinstance(cfg, DictConfig):
        cfg = _hydra_compose(groups)
        try:
            from hexfdi.atomic import atomic_path

            with atomic_path(path) as tmp:
                tmp.write_bytes(pickle.dumps(cfg, protocol=pickle.HIGHEST_PROTOCOL))
        except OSError:
            pass  # a read-only cache folder: the next process composes again
    _BASES[groups] = cfg
    return cfg


def _compose_cache_dir() -> Path:
    return Path(os.environ.get("HEXFDI_CACHE", Path.home() / ".cache" / "hexfdi")) / "compose"


def _compose_key(groups: tuple[str, ...]) -> str:
    import importlib.util

    import omegaconf

    h = hashlib.sha1()
    for p in sorted(CONF_DIR.rglob("*.yaml")):
        h.update(p.relative_to(CONF_DIR).as_posix().encode() + b"\0" + p.read_bytes() + b"\0")
    h.update(Path(__file__).read_bytes())
    hydra = importlib.util.find_spec("hydra")  # its __init__.py holds __version__; no import
    h.update(Path(hydra.origin).read_bytes() if hydra and hydra.origin else b"no hydra")
    h.update(f"{omegaconf.__version__};{sys.version}".encode())
    h.update(json.dumps(list(groups)).encode())
    return h.hexdigest()[:20]


def finish_config(cfg: DictConfig, validate_config: bool = True) -> DictConfig:
    """Resolve (no interpolations left), make read-only and validate a composed tree: the last
    step of ``compose`` and of every faster path that builds the same tree."""
    OmegaConf.resolve(cfg)
    OmegaConf.set_readonly(cfg, True)
    if validate_config:
        validate(cfg)
    return cfg


def _one_line(e: Exception) -> str:
    lines = [ln.strip() for ln in str(e).splitlines() if ln.strip()]
    keep = [ln for ln in lines if not ln.startswith(("full_key", "object_type", "reference_type"))]
    full = [ln for ln in lines if ln.startswith("full_key")]
    msg = keep[0] if keep else type(e).__name__
    return f"{full[0].split(':', 1)[1].strip()}: {msg}" if full else msg


def to_dict(cfg: DictConfig) -> dict[str, Any]:
    return OmegaConf.to_container(cfg, resolve=True, throw_on_missing=False)  # type: ignore[return-value]


# Fields added to the sim section after records were first keyed by its hash, with the value
# every record made before the field existed was simulated with (the hexacopter layout that
# hexfdi/sim/layout.py made configurable). config_hash leaves such a field out while it holds
# that value, so a config that means what it meant before keeps its hash: its record's metadata
# config_hash and its shared-store key (results/sims/<key>.parquet, scenarios.record_key) are
# unchanged and no user's store is re-simulated for the new field. Any other value enters the
# hash, so configs that differ in the field never share a hash (a dict with the key and one
# without it serialise differently). A field added later joins this table with its old value.
HASH_NEUTRAL_SIM_FIELDS: dict[tuple[str, str], Any] = {
    ("vehicle", "rotor_azimuth_offset_deg"): 0.0,
    ("vehicle", "spin"): [1.0, -1.0, 1.0, -1.0, 1.0, -1.0],
}


def _same_value(a: Any, b: Any) -> bool:
    if isinstance(b, list):
        return isinstance(a, (list, tuple)) and len(a) == len(b) and all(
            _same_value(x, y) for x, y in zip(a, b, strict=True))
    return not isinstance(a, bool) and isinstance(a, (int, float)) and float(a) == b


def _hash_view(sim: Any) -> Any:
    """A copy of a sim section without the ``HASH_NEUTRAL_SIM_FIELDS`` at their old values."""
    if not isinstance(sim, dict):
        return sim
    out = dict(sim)
    for (group, key), old in HASH_NEUTRAL_SIM_FIELDS.items():
        sub = out.get(group)
        if isinstance(sub, dict) and key in sub and _same_value(sub[key], old):
            out[group] = {k: v for k, v in sub.items() if k != key}
    return out


def config_hash(cfg: DictConfig | dict, section: str | None = None) -> str:
    """sha1 of the resolved, key-sorted JSON of the config (or of one section of it); the sim
    fields of ``HASH_NEUTRAL_SIM_FIELDS`` are left out while they hold their old values."""
    d = to_dict(cfg) if isinstance(cfg, DictConfig) else cfg
    if section:
        d = d[section]
    if section == "sim":
        d = _hash_view(d)
    elif section is None and isinstance(d, dict) and "sim" in d:
        d = {**d, "sim": _hash_view(d["sim"])}
    return hashlib.sha1(json.dumps(d, sort_keys=True, default=str).encode()).hexdigest()[:16]


def sim_params(cfg: DictConfig) -> SimConfig:
    """The ``sim`` section as a plain (typed) dataclass instance for the physics code."""
    return OmegaConf.to_object(cfg.sim)  # type: ignore[return-value]


# --------------------------------------------------------------------------------------------
# validation
# --------------------------------------------------------------------------------------------


def _range(key: str, value: Any, lo: float | None, hi: float | None, *, lo_open=False,
           hi_open=False, unit: str = "") -> None:
    ok = isinstance(value, (int, float)) and math.isfinite(value)
    if ok and lo is not None:
        ok = value > lo if lo_open else value >= lo
    if ok and hi is not None:
        ok = value < hi if hi_open else value <= hi
    if not ok:
        left = "(" if lo_open else "["
        right = ")" if hi_open or hi is None else "]"
        lo_s = "-inf" if lo is None else f"{lo:g}"
        hi_s = "inf" if hi is None else f"{hi:g}"
        u = f" {unit}" if unit else ""
        raise ConfigError(
            f"{key} = {value!r} is outside the allowed range {left}{lo_s}, {hi_s}{right}{u}"
        )


def _choice(key: str, value: Any, options: Sequence[str]) -> None:
    if value not in options:
        raise ConfigError(f"{key} = {value!r} is not one of {'|'.join(map(str, options))}")


def _positive(key: str, value: Any, unit: str = "") -> None:
    _range(key, value, 0.0, None, lo_open=True, unit=unit)


TURBULENCE_LEVELS = ("none", "light", "moderate", "severe")


def _rate(key: str, rate: Any, dt: float, p: str) -> None:
    """A rate (Hz) of something sampled on the integrator grid: positive, at most 1/dt, and a
    whole number of steps per period (hexfdi/sim/model.py ``_steps``). ``dt`` is valid."""
    _range(key, rate, 0.0, 1.0 / dt, lo_open=True,
           unit=f"Hz (at most the integrator rate 1/{p}.integrator.dt = {1.0 / dt:g} Hz)")
    ratio = 1.0 / (rate * dt)
    if abs(ratio - round(ratio)) > 1e-9 * max(1.0, ratio):
        raise ConfigError(f"{key} = {rate!r} gives {ratio:.6g} integrator steps per period at "
                          f"{p}.integrator.dt = {dt:g} s; it must be a whole number (a rate "
                          f"that divides {1.0 / dt:g} Hz)")


def validate_sim(sim: Any, prefix: str = "sim") -> None:
    """Range checks of the physical model (types are already enforced by the schema), and the
    cross-field checks: rates against the step (each message names the key at fault), a fault
    onset and a gust start inside the record. Fields of an unselected fault or gust group are
    a property of the overrides, not of the tree: :func:`check_unselected`."""
    p = prefix
    _range(f"{p}.flight.speed", sim.flight.speed, 0.0, 10.0, unit="m/s (the trim schedule)")
    if sim.flight.speed_final is not None:
        _range(f"{p}.flight.speed_final", sim.flight.speed_final, 0.0, 10.0, unit="m/s")
    _range(f"{p}.flight.speed_change_time", sim.flight.speed_change_time, 0.0, None, unit="s")
    _range(f"{p}.flight.weight", sim.flight.weight, 2.0, 4.0, unit="kg")
    _range(f"{p}.flight.altitude", sim.flight.altitude, 0.5, 300.0, unit="m")
    _range(f"{p}.duration", sim.duration, 0.0, 3600.0, lo_open=True, unit="s")
    _range(f"{p}.seed", sim.seed, 0, 2**63 - 1)
    _choice(f"{p}.on_divergence", sim.on_divergence, ("error", "truncate"))

    v = sim.vehicle
    _positive(f"{p}.vehicle.hub_to_hub", v.hub_to_hub, "m")
    _range(f"{p}.vehicle.n_rotors", v.n_rotors, 4, 12)
    if len(v.inertia_ref) != 3:
        raise ConfigError(f"{p}.vehicle.inertia_ref must have 3 values (Ixx, Iyy, Izz), "
                          f"got {len(v.inertia_ref)}")
    for i, x in enumerate(v.inertia_ref):
        _positive(f"{p}.vehicle.inertia_ref[{i}]", x, "kg m²")
    _range(f"{p}.vehicle.inertia_ref_weight", v.inertia_ref_weight, 0.0, None, lo_open=True,
           unit="kg")
    _range(f"{p}.vehicle.inertia_growth", v.inertia_growth, 0.0, 1.0)
    if len(v.drag_area) != 3:
        raise ConfigError(f"{p}.vehicle.drag_area must have 3 values (f_x, f_y, f_z), "
                          f"got {len(v.drag_area)}")
    for i, x in enumerate(v.drag_area):
        _range(f"{p}.vehicle.drag_area[{i}]", x, 0.0, 1.0, unit="m²")
    _positive(f"{p}.vehicle.rho", v.rho, "kg/m³")
    _positive(f"{p}.vehicle.g", v.g, "m/s²")

    r = sim.rotor
    _range(f"{p}.rotor.n_blades", r.n_blades, 2, 8)
    _range(f"{p}.rotor.radius", r.radius, 0.0, v.hub_to_hub / 2, lo_open=True,
           unit="m (must clear the neighbouring rotor: ≤ half the hub spacing)")
    _positive(f"{p}.rotor.chord", r.chord, "m")
    _range(f"{p}.rotor.root_cutout", r.root_cutout, 0.0, 0.5, hi_open=True)
    _positive(f"{p}.rotor.pitch", r.pitch, "m")
    _range(f"{p}.rotor.zero_lift_angle_deg", r.zero_lift_angle_deg, -15.0, 5.0, unit="deg")
    _positive(f"{p}.rotor.cl_alpha", r.cl_alpha, "1/rad")
    _range(f"{p}.rotor.cd0", r.cd0, 0.0, 0.2)
    _range(f"{p}.rotor.cd2", r.cd2, 0.0, 10.0)
    _range(f"{p}.rotor.cl_max", r.cl_max, 0.0, 3.0, lo_open=True)
    _range(f"{p}.rotor.n_radial", r.n_radial, 2, 64)
    _range(f"{p}.rotor.n_azimuth", r.n_azimuth, 4, 360)
    _choice(f"{p}.rotor.inflow", r.inflow, ("peters_he", "pitt_peters"))
    _choice(f"{p}.rotor.inflow_form", r.inflow_form, ("v_linv", "linv_v"))
    _range(f"{p}.rotor.n_harmonics", r.n_harmonics, 0, 8)
    _range(f"{p}.rotor.max_power", r.max_power, max(1, r.n_harmonics), 12)
    _positive(f"{p}.rotor.tau_motor", r.tau_motor, "s")
    _range(f"{p}.rotor.omega_min", r.omega_min, 0.0, r.omega_max, hi_open=True, unit="rad/s")
    _positive(f"{p}.rotor.omega_max", r.omega_max, "rad/s")
    _range(f"{p}.rotor.spin_inertia", r.spin_inertia, 0.0, None, unit="kg m²")

    b = sim.boom
    _positive(f"{p}.boom.length", b.length, "m")
    _range(f"{p}.boom.length", b.length, 0.0, v.hub_to_hub / 2, lo_open=True,
           unit="m (at most the arm length, half the hub-to-hub diameter)")
    _positive(f"{p}.boom.outer", b.outer, "m")
    _range(f"{p}.boom.inner", b.inner, 0.0, b.outer, hi_open=True, unit="m (below boom.outer)")
    _positive(f"{p}.boom.EI", b.EI, "N m²")
    _positive(f"{p}.boom.density", b.density, "kg/m³")
    _range(f"{p}.boom.tip_mass", b.tip_mass, 0.0, None, unit="kg")
    _range(f"{p}.boom.tip_rotary_inertia", b.tip_rotary_inertia, 0.0, None, unit="kg m²")
    _range(f"{p}.boom.damping_ratio", b.damping_ratio, 0.0, 1.0, hi_open=True)
    _choice(f"{p}.boom.coupling", b.coupling, ("two_way", "one_way"))
    _choice(f"{p}.boom.tip_loads", b.tip_loads, ("all", "thrust"))

    c = sim.controller
    _choice(f"{p}.controller.design", c.design, ("lqr", "pid"))
    if len(c.schedule_speeds) < 2 or sorted(c.schedule_speeds) != list(c.schedule_speeds):
        raise ConfigError(f"{p}.controller.schedule_speeds = {list(c.schedule_speeds)} must be "
                          "at least 2 increasing speeds in [0, 10] m/s")
    for i, s in enumerate(c.schedule_speeds):
        _range(f"{p}.controller.schedule_speeds[{i}]", s, 0.0, 10.0, unit="m/s")
    for i, s in enumerate(c.schedule_weights):
        _range(f"{p}.controller.schedule_weights[{i}]", s, 2.0, 4.0, unit="kg")
    lo, hi = min(c.schedule_speeds), max(c.schedule_speeds)
    for key, val in ((f"{p}.flight.speed", sim.flight.speed),
                     (f"{p}.flight.speed_final", sim.flight.speed_final)):
        if val is not None:
            _range(key, val, lo, hi, unit=f"m/s (inside {p}.controller.schedule_speeds)")
    # the step first: the rates below are checked against it and must not take the blame
    i = sim.integrator
    _choice(f"{p}.integrator.method", i.method, ("rosw", "rk4"))
    _choice(f"{p}.integrator.rosw_tableau", i.rosw_tableau, ROSW_TABLEAUX)
    _range(f"{p}.integrator.dt", i.dt, 0.0, 0.01, lo_open=True,
           unit="s (the inflow and motor lags need ≤ 10 ms)")
    _positive(f"{p}.integrator.divergence_limit", i.divergence_limit)
    _rate(f"{p}.controller.rate", c.rate, i.dt, p)
    _choice(f"{p}.controller.velocity_reference", c.velocity_reference, ("ground", "air"))

    t = sim.turbulence
    _choice(f"{p}.turbulence.level", t.level, TURBULENCE_LEVELS)
    _range(f"{p}.turbulence.w20_kt", t.w20_kt, 0.0, 100.0, unit="kt")
    _range(f"{p}.turbulence.altitude", t.altitude, 0.5, 304.8, unit="m (low-altitude model)")
    _positive(f"{p}.turbulence.wingspan", t.wingspan, "m")
    if t.scale_length_override is not None:
        _positive(f"{p}.turbulence.scale_length_override", t.scale_length_override, "m")
    _positive(f"{p}.turbulence.min_airspeed", t.min_airspeed, "m/s")
    _choice(f"{p}.turbulence.angular_signs", t.angular_signs, ("-q+r", "+q-r", "+q+r"))

    g = sim.gust
    _choice(f"{p}.gust.kind", g.kind, ("none", "one_minus_cosine"))
    _range(f"{p}.gust.magnitude", g.magnitude, 0.0, 30.0, unit="m/s")
    if len(g.direction) != 3:
        raise ConfigError(f"{p}.gust.direction must have 3 components (X, Y, Z), "
                          f"got {list(g.direction)}")
    if g.kind != "none" and math.hypot(*g.direction) == 0.0:
        raise ConfigError(f"{p}.gust.direction = {list(g.direction)} must be a non-zero vector")
    for k in ("start", "rise", "hold", "fall"):
        _range(f"{p}.gust.{k}", getattr(g, k), 0.0, None, unit="s")
    if g.kind != "none":
        _range(f"{p}.gust.start", g.start, 0.0, sim.duration, hi_open=True,
               unit=f"s (the gust must start within the record, {p}.duration = "
                    f"{sim.duration:g} s)")

    f = sim.fault
    _choice(f"{p}.fault.kind", f.kind, ("none", "rotor"))
    faults = [(f"{p}.fault", f)]
    faults += [(f"{p}.fault.additional[{i}]", a) for i, a in enumerate(f.additional)]
    seen = set()
    for key, a in faults:
        _range(f"{key}.rotor", a.rotor, 1, v.n_rotors)
        _range(f"{key}.degradation", a.degradation, 0.0, 1.0)
        _range(f"{key}.onset", a.onset, 0.0, None, unit="s")
        _range(f"{key}.ramp", a.ramp, 0.0, None, unit="s")
        if f.kind == "rotor":
            _range(f"{key}.onset", a.onset, 0.0, sim.duration, hi_open=True,
                   unit=f"s (the fault must start within the record, {p}.duration = "
                        f"{sim.duration:g} s)")
        if f.kind == "rotor" or key != f"{p}.fault":
            if a.rotor in seen:
                raise ConfigError(
                    f"{key}.rotor = {a.rotor} is degraded twice; list each rotor once"
                )
            seen.add(a.rotor)

    s = sim.sensors
    _rate(f"{p}.sensors.fs", s.fs, i.dt, p)
    n_out = sim.duration * s.fs
    if abs(n_out - round(n_out)) > 1e-9 * max(1.0, n_out):
        raise ConfigError(f"{p}.duration = {sim.duration:g} s is not a whole number of output "
                          f"samples at {p}.sensors.fs = {s.fs:g} Hz")
    _choice(f"{p}.sensors.anti_alias", s.anti_alias, ("block_mean", "none"))
    for k in ("strain_noise", "strain_bias", "accel_noise", "accel_bias", "gyro_noise",
              "gyro_bias", "tip_accel_noise", "tip_accel_bias"):
        _range(f"{p}.sensors.{k}", getattr(s, k), 0.0, None)


DISTURBANCE_GROUPS = {"fault": "rotor", "gust": "one_minus_cosine"}  # group: option to select


def check_unselected(overrides: Sequence[str], cfg: DictConfig) -> None:
    """Refuse an override of a field of the fault or gust group when that group is not selected
    (its kind is ``none``), naming the key and the selection that is missing.

    ``sim.fault.rotor=1 sim.fault.degradation=1.0`` without ``sim.fault=rotor`` used to fly a
    healthy vehicle under a record the user believed faulty. It is refused rather than read as
    an implicit ``sim.fault=rotor``: selecting the group also brings its YAML values (the
    group's degradation 0.5, onset 2 s) that the user did not write, so an implicit selection
    would fly a vehicle nobody specified; and a refusal costs a one-word fix while a wrong
    guess costs a study. The test is on the overrides as written, not on the composed values,
    because the tree cannot tell ``rotor=1`` given from the default ``rotor=1``.

    It applies to a run the user composes by hand (``hexfdi simulate``), not to the study-wide
    overrides of the workflow (``--config overrides=[...]``, ``grid.overrides``): those reach
    every scenario, healthy or not, and are meant to take effect where the grid selects the
    group (README: ``overrides=["sim.gust.magnitude=10"]`` for the gust scenarios only).
    """
    for ov in overrides:
        key, sep, _ = ov.partition("=")
        bare = key.lstrip("+~").replace("/", ".")
        parts = bare.split(".")
        if not sep or len(parts) < 3 or parts[0] != "sim" or parts[1] not in DISTURBANCE_GROUPS:
            continue
        group, field_ = parts[1], parts[2]
        if field_ != "kind" and cfg.sim[group].kind == "none":
            raise ConfigError(f"{bare} is given but sim.{group} is 'none', so it would be "
                              f"ignored; select the group with "
                              f"sim.{group}={DISTURBANCE_GROUPS[group]}")


class ConfigWarning(UserWarning):
    """A valid but doubtful configuration (e.g. a fault onset with little record after it)."""


# a fault onset followed by fewer than this many feature windows gets a ConfigWarning: the
# training stage drops windows that straddle the onset, so such a record yields few or no
# fault windows (a 5 s record with onset 4.5 s: none)
MIN_WINDOWS_AFTER_ONSET = 3


def validate(cfg: DictConfig) -> None:
    """All range checks; raises :class:`ConfigError` with one line: key, value, allowed range.
    Warns (:class:`ConfigWarning`) when fewer than ``MIN_WINDOWS_AFTER_ONSET`` feature windows
    follow a fault onset."""
    import warnings

    from hexfdi.names import check_name

    check_name("study", cfg.study)
    if not OmegaConf.is_missing(cfg.grid, "name"):
        check_name("grid.name", cfg.grid.name)
    validate_sim(cfg.sim)
    _choice("scenario.phase", cfg.scenario.phase, ("train", "test", "figure", "adhoc"))
    fe = cfg.features
    fs = cfg.sim.sensors.fs
    _range("features.window", fe.window, 1.0 / fs, None,
           unit=f"s (at least one sample at sim.sensors.fs = {fs:g} Hz)")
    _range("features.stride", fe.stride, 1.0 / fs, None,
           unit=f"s (at least one sample at {fs:g} Hz)")
    if len(fe.channels) < 1:
        raise ConfigError("features.channels must list at least one column")
    f = cfg.sim.fault
    if f.kind == "rotor":
        last = max([f.onset, *(a.onset for a in f.additional)])
        n_win = int((cfg.sim.duration - last) // fe.window)
        if n_win < MIN_WINDOWS_AFTER_ONSET:
            warnings.warn(f"sim.fault.onset = {last:g} s leaves {n_win} whole "
                          f"{fe.window:g} s window(s) of the {cfg.sim.duration:g} s record "
                          f"after the fault (fewer than {MIN_WINDOWS_AFTER_ONSET})",
                          ConfigWarning, stacklevel=2)
    _choice("features.statistic", fe.statistic, ("mean",))
    mw = cfg.monitor
    _choice("monitor.time_unit", mw.time_unit, tuple(MONITOR_TIME_UNITS))
    monitor_strain_factor(mw.strain_unit)
    _choice("monitor.resample", str(mw.resample).lower(), ("auto", "true", "false"))
    _positive("monitor.yield_stress", mw.yield_stress, "Pa")
    _range("monitor.max_load_factor", mw.max_load_factor, 1.0, None, unit="g")
    _range("monitor.spike_z", mw.spike_z, 3.0, None)
    _range("monitor.stuck_noise_fraction", mw.stuck_noise_fraction, 0.0, 1.0)
    _range("monitor.dead_channel_window", mw.dead_channel_window, 0.0, None, lo_open=True, unit="s")
    from hexfdi.diagnosers import names as diagnosers  # lazy: it imports this module

    _choice("model.name", cfg.model.name, diagnosers())
    pc = cfg.model.perceptron
    _choice("model.perceptron.optimizer", pc.optimizer, ("lbfgs", "adam"))
    _positive("model.perceptron.lr", pc.lr)
    _range("model.perceptron.max_epochs", pc.max_epochs, 1, None)
    _range("model.perceptron.patience", pc.patience, 1, None)
    if len(pc.split) != 3 or any(x <= 0 for x in pc.split) or abs(sum(pc.split) - 1) > 1e-9:
        raise ConfigError(f"model.perceptron.split = {list(pc.split)} must be 3 positive "
                          "fractions (learn, validation, test) summing to 1")
    rc = cfg.model.regression
    _range("model.regression.alpha", rc.alpha, 0.0, 0.5, lo_open=True, hi_open=True)
    _choice("model.regression.interval", rc.interval, ("observation", "curve"))
    for j, k in enumerate(rc.rotors):
        _range(f"model.regression.rotors[{j}]", k, 1, cfg.sim.vehicle.n_rotors)
        if f"strain_out_{k}" not in fe.channels:  # x of fault class k reads its own boom
            raise ConfigError(f"model.regression.rotors[{j}] = {k} needs strain_out_{k} in "
                              f"features.channels = {list(fe.channels)}")
    for j, blk in enumerate(cfg.grid.blocks):
        key = f"grid.blocks[{j}]"
        _choice(f"{key}.phase", blk.phase, ("train", "test", "figure"))
        _choice(f"{key}.health", blk.health, ("healthy", "gust", "fault"))
        _choice(f"{key}.turbulence", blk.turbulence, TURBULENCE_LEVELS)
        _range(f"{key}.duration", blk.duration, 0.0, 3600.0, lo_open=True, unit="s")
        for x in blk.speeds:
            _range(f"{key}.speeds", x, 0.0, 10.0, unit="m/s")
        for x in blk.weights:
            _range(f"{key}.weights", x, 2.0, 4.0, unit="kg")
        for x in blk.degradations:
            _range(f"{key}.degradations", x, 0.0, 1.0)
        for x in blk.rotors:
            _range(f"{key}.rotors", x, 1, cfg.sim.vehicle.n_rotors)

"""Typed configuration of hexfdi: the schema, composition, validation and hashing.

Four separate ideas, one module each; this package re-exports their public names, so
``from hexfdi.config import compose, ConfigError, SimConfig, …`` is the one import users need:

- :mod:`~hexfdi.config.schema` — one dataclass per Hydra config group; each field carries its
  default, unit, range, openness, choices or length in its metadata (the one parameter source:
  the physics parameter objects of hexfdi/sim are built from these fields with no defaults of
  their own).
- :mod:`~hexfdi.config.composition` — Hydra over ``conf/`` (``compose``), the dotted group
  spelling, the cached base trees and the fast path for plain overrides.
- :mod:`~hexfdi.config.validation` — one generic walk of the schema's metadata and the
  cross-field checks; every failure is one line naming the key, the value and what is allowed.
- :mod:`~hexfdi.config.hashing` — ``config_hash`` (record metadata, record-store keys),
  ``to_dict``, ``sim_params``.
"""

from hexfdi.config.composition import (
    CONF_DIR,
    _base_config,
    _compose_key,
    _hydra_compose,
    _one_line,
    compose,
    finish_config,
    group_options,
    normalise_overrides,
    register_schemas,
)
from hexfdi.config.hashing import HASH_NEUTRAL_SIM_FIELDS, config_hash, sim_params, to_dict
from hexfdi.config.schema import (
    FLIGHT_SPEEDS,
    FLIGHT_WEIGHTS,
    MONITOR_STRAIN_UNITS,
    MONITOR_TIME_UNITS,
    ROSW_TABLEAUX,
    SIM_GROUPS,
    TOP_GROUPS,
    TURBULENCE_LEVELS,
    BoomConfig,
    Config,
    ConfigError,
    ConfigWarning,
    ControllerConfig,
    FaultConfig,
    FeaturesConfig,
    FlightConfig,
    GridBlock,
    GridConfig,
    GustConfig,
    IntegratorConfig,
    ModelConfig,
    MonitorConfig,
    PathsConfig,
    PerceptronConfig,
    RegressionConfig,
    RotorConfig,
    RotorFaultConfig,
    ScenarioConfig,
    SensorsConfig,
    SimConfig,
    TrackingConfig,
    TurbulenceConfig,
    VehicleConfig,
    monitor_strain_factor,
    param,
)
from hexfdi.config.validation import (
    DISTURBANCE_GROUPS,
    MIN_WINDOWS_AFTER_ONSET,
    check_fields,
    check_unselected,
    check_value,
    validate,
    validate_sim,
)

__all__ = [
    "BoomConfig", "CONF_DIR", "Config", "ConfigError", "ConfigWarning", "ControllerConfig",
    "DISTURBANCE_GROUPS", "FLIGHT_SPEEDS", "FLIGHT_WEIGHTS", "FaultConfig", "FeaturesConfig",
    "FlightConfig", "GridBlock", "GridConfig", "GustConfig", "HASH_NEUTRAL_SIM_FIELDS",
    "IntegratorConfig", "MIN_WINDOWS_AFTER_ONSET", "MONITOR_STRAIN_UNITS", "MONITOR_TIME_UNITS",
    "ModelConfig", "MonitorConfig", "PathsConfig", "PerceptronConfig", "ROSW_TABLEAUX",
    "RegressionConfig", "RotorConfig", "RotorFaultConfig", "SIM_GROUPS", "ScenarioConfig",
    "SensorsConfig", "SimConfig", "TOP_GROUPS", "TURBULENCE_LEVELS", "TrackingConfig",
    "TurbulenceConfig", "VehicleConfig", "_base_config", "_compose_key", "_hydra_compose",
    "_one_line", "check_fields", "check_unselected", "check_value", "compose", "config_hash",
    "finish_config", "group_options", "monitor_strain_factor", "normalise_overrides", "param",
    "register_schemas", "sim_params", "to_dict", "validate", "validate_sim",
]

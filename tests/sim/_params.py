"""The tests' one way to make the simulator's parameter objects: from the configuration, as the
simulator makes them (``from_config`` of a validated config section).

No physics parameter class has defaults of its own (tests/test_config_params.py), so a test
states only what it changes: ``boom_params(tip_mass=0.0)`` is the schema's boom
(``hexfdi.config.BoomConfig``) with that field replaced, checked by the config validator (a bad
value is the one-line ``ConfigError`` naming ``sim.boom.tip_mass``) and built by
``BoomParams.from_config``. Turbulence levels come from their ``conf/sim/turbulence/<level>``
files, which set W20.
"""

from __future__ import annotations

from dataclasses import replace
from functools import cache

from hexfdi.config import (
    TURBULENCE_LEVELS,
    FaultConfig,
    RotorFaultConfig,
    SimConfig,
    compose,
    sim_params,
    validate_sim,
)
from hexfdi.sim.atmosphere import GustParams, TurbulenceParams
from hexfdi.sim.boom import BoomParams
from hexfdi.sim.fault import FaultSchedule, RotorFault
from hexfdi.sim.rotor import RotorParams
from hexfdi.sim.sensors import SensorParams


def sim_with(**groups) -> SimConfig:
    """The schema's sim section with whole groups replaced, validated."""
    sim = replace(SimConfig(), **groups)
    validate_sim(sim)
    return sim


def rotor_params(**kw) -> RotorParams:
    sim = sim_with(rotor=replace(SimConfig().rotor, **kw))
    return RotorParams.from_config(sim.rotor, rho=sim.vehicle.rho)


def boom_params(**kw) -> BoomParams:
    sim = sim_with(boom=replace(SimConfig().boom, **kw))
    return BoomParams.from_config(sim.boom, sim.vehicle)


@cache
def _turbulence_group(level: str):
    return sim_params(compose([f"sim/turbulence={level}"], validate_config=False)).turbulence


def turbulence_params(level: str = "severe", **kw) -> TurbulenceParams:
    """``conf/sim/turbulence/<level>.yaml`` with ``kw`` replaced (a level that has no file:
    the severe file with that level, for the validator to refuse)."""
    base = _turbulence_group(level if level in TURBULENCE_LEVELS else "severe")
    sim = sim_with(turbulence=replace(base, level=level, **kw))
    return TurbulenceParams.from_config(sim.turbulence)


def gust_params(**kw) -> GustParams:
    if "direction" in kw:
        kw["direction"] = [float(c) for c in kw["direction"]]
    sim = sim_with(gust=replace(SimConfig().gust, **kw))
    return GustParams.from_config(sim.gust)


def sensor_params(**kw) -> SensorParams:
    sim = sim_with(sensors=replace(SimConfig().sensors, **kw))
    return SensorParams.from_config(sim.sensors)


def rotor_fault(**kw) -> RotorFault:
    """One fault from ``hexfdi.config.RotorFaultConfig`` (onset 2 s, abrupt) with ``kw``."""
    f = FaultConfig(kind="none", additional=[RotorFaultConfig(**kw)])
    return FaultSchedule.from_config(sim_with(fault=f).fault).faults[0]


def fault_schedule(*faults: dict) -> FaultSchedule:
    """Simultaneous faults, each a dict of ``RotorFaultConfig`` fields."""
    f = FaultConfig(kind="none", additional=[RotorFaultConfig(**kw) for kw in faults])
    return FaultSchedule.from_config(sim_with(fault=f).fault)

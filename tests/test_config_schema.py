"""The schema is the one parameter source: every declared range is enforced by the one generic
validator, with a one-line message naming the key, the value and the range."""

from __future__ import annotations

import dataclasses
import typing

import pytest
from omegaconf import OmegaConf

from hexfdi.config import ConfigError, SimConfig, check_value, compose, param, schema, validate_sim


def _ranged_fields(cls: type, prefix: str):
    """(dotted path below sim, metadata, is_list) of every field with a range of its own."""
    hints = typing.get_type_hints(cls, vars(schema))
    for f in dataclasses.fields(cls):
        tp = hints[f.name]
        if dataclasses.is_dataclass(tp):
            yield from _ranged_fields(tp, f"{prefix}{f.name}.")
        elif "range" in f.metadata and "cross" not in f.metadata:
            yield f"{prefix}{f.name}", f.metadata, typing.get_origin(tp) is list


def _outside(meta, integer: bool):
    lo, hi, lo_open, hi_open = meta["range"]
    if lo is not None:
        return lo if lo_open else lo - 1
    if hi is not None:
        return hi if hi_open else hi + 1
    return float("nan")  # "finite" only


SIM_RANGED = list(_ranged_fields(SimConfig, ""))


def test_the_sim_schema_declares_ranges_for_its_physics_fields():
    names = {p for p, _, _ in SIM_RANGED}
    assert {"rotor.n_blades", "boom.EI", "turbulence.w20_kt", "gust.rise", "sensors.gyro_noise",
            "vehicle.inertia_ref", "integrator.dt", "flight.weight"} <= names


@pytest.mark.parametrize("path,meta,is_list", SIM_RANGED, ids=[p for p, _, _ in SIM_RANGED])
def test_every_declared_sim_range_rejects_the_first_value_outside_it(path, meta, is_list):
    sim = OmegaConf.structured(SimConfig)
    group, _, name = path.rpartition(".")
    node = OmegaConf.select(sim, group) if group else sim
    current = node[name]
    integer = isinstance(current[0] if is_list else current, int)
    bad = _outside(meta, integer)
    if integer and bad != bad:  # an integer field has no NaN: nothing to test
        pytest.skip("finite-only integer")
    node[name] = [bad, *list(current)[1:]] if is_list else bad
    with pytest.raises(ConfigError) as e:
        validate_sim(sim)
    msg = str(e.value)
    key = f"sim.{path}[0]" if is_list else f"sim.{path}"
    assert msg.startswith(f"{key} = ") and "allowed range" in msg and "\n" not in msg, msg


def test_the_default_schema_and_the_default_composition_pass_the_validator():
    validate_sim(SimConfig())
    validate_sim(compose().sim)


def test_n_blades_is_two_to_eight_in_the_one_place_it_is_declared():
    """The config said [2, 8] and RotorParams [1, 8] before the physics checks were removed."""
    with pytest.raises(ConfigError, match=r"sim.rotor.n_blades = 1 is outside the allowed "
                                          r"range \[2, 8\]"):
        compose(["sim.rotor.n_blades=1"])
    assert compose(["sim.rotor.n_blades=8"]).sim.rotor.n_blades == 8


def test_a_list_of_the_wrong_length_names_its_parts():
    meta = dataclasses.fields(schema.VehicleConfig)[[f.name for f in dataclasses.fields(
        schema.VehicleConfig)].index("inertia_ref")].metadata
    with pytest.raises(ConfigError, match=r"^v.inertia_ref = \[1.0, 2.0\] must have 3 values "
                                          r"\(Ixx, Iyy, Izz\), got 2$"):
        check_value("v.inertia_ref", [1.0, 2.0], meta)


def test_choices_and_open_ends_are_read_from_the_metadata():
    f = param("a", choices=("a", "b"))
    with pytest.raises(ConfigError, match=r"^k = 'c' is not one of a\|b$"):
        check_value("k", "c", f.metadata)
    g = param(1.0, lo=0.0, hi=2.0, open="both", unit="m", note="why")
    check_value("k", 1.0, g.metadata)
    for bad in (0.0, 2.0, float("inf")):
        with pytest.raises(ConfigError, match=r"outside the allowed range \(0, 2\) m \(why\)$"):
            check_value("k", bad, g.metadata)


def test_a_cross_field_bound_is_checked_with_its_bound_in_the_message():
    """rotor.radius is bounded by the hub spacing: its message states the whole range."""
    with pytest.raises(ConfigError, match=r"sim.rotor.radius = 0.4 is outside the allowed "
                                          r"range \(0, 0.3048\] m"):
        compose(["sim.rotor.radius=0.4"])
    with pytest.raises(ConfigError, match=r"sim.rotor.chord = 0.2 is outside the allowed "
                                          r"range \(0, 0.127\) m \(below sim.rotor.radius\)"):
        compose(["sim.rotor.chord=0.2"])
    with pytest.raises(ConfigError, match=r"sim.turbulence.w20_kt = 10.0 must be 0 when "
                                          r"sim.turbulence.level = none"):
        compose(["sim.turbulence=none", "sim.turbulence.w20_kt=10"])


def test_grid_block_values_are_named_by_their_index():
    with pytest.raises(ConfigError, match=r"grid.blocks\[0\].speeds\[0\] = 12.0 is outside the "
                                          r"allowed range \[0, 10\] m/s"):
        compose(["grid=smoke", "grid.blocks=[{phase: train, health: healthy, speeds: [12], "
                 "weights: [3], duration: 5}]"])

"""One parameter source: the physics parameter objects of hexfdi/sim are built from the config
schema and hold no defaults and no range checks of their own.

The choice pinned here is "no default at all" rather than "defaults equal to the schema's": a
default in a Params class is a second copy that can drift unseen (before this rule,
SensorParams defaulted to a 1 µε strain bias and 0.05 m/s² accelerometer bias the config sets to
0, and RotorParams accepted 1 blade where the config required 2), and a class without defaults
cannot be built without saying where every value comes from — in the simulator, from_config of
a validated config section; in the tests, tests/sim/_params.py.
"""

from __future__ import annotations

import dataclasses
import importlib
import pkgutil
from dataclasses import dataclass

import pytest

import hexfdi.sim
from hexfdi.config import SimConfig


def _sim_modules():
    for m in pkgutil.iter_modules(hexfdi.sim.__path__):
        yield importlib.import_module(f"hexfdi.sim.{m.name}")


def config_built_classes() -> list[type]:
    """Every dataclass defined in hexfdi/sim that has a ``from_config`` (or that one builds:
    the per-rotor RotorFault)."""
    out = {}
    for mod in _sim_modules():
        for obj in vars(mod).values():
            if isinstance(obj, type) and dataclasses.is_dataclass(obj) \
                    and obj.__module__ == mod.__name__ and hasattr(obj, "from_config"):
                out[obj.__qualname__] = obj
    from hexfdi.sim.fault import RotorFault

    out["RotorFault"] = RotorFault
    return sorted(out.values(), key=lambda c: c.__qualname__)


def second_source_violations(cls: type) -> list[str]:
    """The fields of ``cls`` that declare a default, and a ``__post_init__`` (a second check)."""
    bad = [f"{cls.__name__}.{f.name} has a default" for f in dataclasses.fields(cls)
           if f.default is not dataclasses.MISSING or f.default_factory is not dataclasses.MISSING]
    if "__post_init__" in vars(cls):
        bad.append(f"{cls.__name__} checks its values in __post_init__")
    return bad


CLASSES = config_built_classes()


def test_the_config_built_classes_are_found():
    names = {c.__qualname__ for c in CLASSES}
    assert {"RotorParams", "BoomParams", "TurbulenceParams", "GustParams", "SensorParams",
            "FaultSchedule", "RotorFault", "VehicleLayout"} <= names


@pytest.mark.parametrize("cls", CLASSES, ids=lambda c: c.__qualname__)
def test_a_physics_parameter_class_has_no_defaults_and_no_checks_of_its_own(cls):
    assert second_source_violations(cls) == []


def test_the_rule_flags_a_default_and_a_post_init_check():
    @dataclass
    class Drifted:
        radius: float
        n_blades: int = 1

        def __post_init__(self):
            assert self.n_blades >= 1

    assert second_source_violations(Drifted) == ["Drifted.n_blades has a default",
                                                 "Drifted checks its values in __post_init__"]


def test_from_config_takes_every_same_named_field_from_the_config():
    """Built from the schema's defaults, each object holds the config's values: nothing of its
    own is mixed in."""
    from hexfdi.sim.atmosphere import GustParams, TurbulenceParams
    from hexfdi.sim.boom import BoomParams
    from hexfdi.sim.rotor import RotorParams
    from hexfdi.sim.sensors import SensorParams

    sim = SimConfig()
    built = {
        "rotor": RotorParams.from_config(sim.rotor, rho=sim.vehicle.rho),
        "boom": BoomParams.from_config(sim.boom, sim.vehicle),
        "turbulence": TurbulenceParams.from_config(sim.turbulence),
        "gust": GustParams.from_config(sim.gust),
        "sensors": SensorParams.from_config(sim.sensors),
    }
    for group, obj in built.items():
        node = getattr(sim, group)
        shared = [f.name for f in dataclasses.fields(obj) if hasattr(node, f.name)]
        assert shared, group
        for name in shared:
            want = getattr(node, name)
            got = getattr(obj, name)
            assert (list(got) if isinstance(got, tuple) else got) == want, f"{group}.{name}"
    assert built["rotor"].rho == sim.vehicle.rho
    assert built["boom"].r_root == sim.vehicle.hub_to_hub / 2 - sim.boom.length
    assert built["boom"].plane_offset == sim.vehicle.boom_plane_offset

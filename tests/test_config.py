"""Composition of the configuration tree, overrides in every group, and the validation rules."""

from __future__ import annotations

import re

import pytest
from hypothesis import given
from hypothesis import strategies as st

from hexfdi.config import (
    CONF_DIR,
    SIM_GROUPS,
    TOP_GROUPS,
    ConfigError,
    compose,
    config_hash,
    group_options,
    sim_params,
)


def test_default_config_composes_with_every_group():
    cfg = compose()
    for name in TOP_GROUPS:
        assert name in cfg
    for name in SIM_GROUPS:
        assert name in cfg.sim
    assert cfg.sim.vehicle.hub_to_hub == pytest.approx(0.6096)
    assert cfg.sim.boom.EI == pytest.approx(179.0)
    assert cfg.sim.sensors.fs == 10.0


def test_gust_magnitude_override_as_written():
    cfg = compose(["sim.gust.magnitude=10"])
    assert cfg.sim.gust.magnitude == 10.0


# a vehicle with fewer rotors than the paper's class set and Table 1 grid name (rotors 1, 2, 6)
# needs a class set and a grid of its own rotors: composed alone it is a one-line error
NEEDS_OWN_CLASS_SET = {("vehicle", "quadcopter_x")}


@pytest.mark.parametrize("group", sorted(SIM_GROUPS))
def test_every_sim_group_option_composes(group):
    for option in group_options(f"sim/{group}"):
        if (group, option) in NEEDS_OWN_CLASS_SET:
            continue
        for form in (f"sim/{group}={option}", f"sim.{group}={option}"):
            cfg = compose([form])
            assert cfg.sim[group] is not None


def test_a_quadcopter_with_the_hexacopter_rotor_numbers_is_a_one_line_error():
    with pytest.raises(ConfigError, match=r"rotors(\[2\])? = 6 is outside the allowed range"):
        compose(["sim/vehicle=quadcopter_x"])


# a grid of another vehicle's rotors composes with that vehicle and its class set (its header)
NEEDS_OWN_VEHICLE = {("grid", "smoke_octocopter"): [
    "sim/vehicle=octocopter", "model.regression.rotors=[1,2,3,4,5,6,7,8]"]}


@pytest.mark.parametrize("group", sorted(TOP_GROUPS))
def test_every_top_group_option_composes(group):
    options = group_options(group)
    assert options, f"conf/{group}/ has no options"
    for option in options:
        compose([f"{group}={option}", *NEEDS_OWN_VEHICLE.get((group, option), [])])


@pytest.mark.parametrize(
    "override, key",
    [
        ("sim.flight.speed=8", "sim.flight.speed"),
        ("sim.flight.weight=4", "sim.flight.weight"),
        ("sim.duration=10", "sim.duration"),
        ("sim.seed=7", "sim.seed"),
        ("sim.turbulence=light", "sim.turbulence.level"),
        ("sim.gust=one_minus_cosine", "sim.gust.kind"),
        ("sim.gust.direction=[0,0,1]", "sim.gust.direction"),
        ("sim.gust.start=1", "sim.gust.start"),
        ("sim.gust.rise=1", "sim.gust.rise"),
        ("sim.gust.hold=1", "sim.gust.hold"),
        ("sim.gust.fall=1", "sim.gust.fall"),
        ("sim.fault=rotor", "sim.fault.kind"),
        ("sim.fault.rotor=6", "sim.fault.rotor"),
        ("sim.fault.degradation=0.3", "sim.fault.degradation"),
        ("sim.fault.onset=3", "sim.fault.onset"),
        ("sim.sensors.fs=25", "sim.sensors.fs"),
        ("paths.output=x.parquet", "paths.output"),
        ("sim.rotor.n_radial=10", "sim.rotor.n_radial"),
        ("sim.boom.damping_ratio=0.01", "sim.boom.damping_ratio"),
        ("sim.controller.rate=250", "sim.controller.rate"),
        ("sim.integrator.dt=0.001", "sim.integrator.dt"),
        ("sim.vehicle.boom_plane_offset=0.02", "sim.vehicle.boom_plane_offset"),
        ("features.window=2", "features.window"),
        ("model.perceptron.max_epochs=10", "model.perceptron.max_epochs"),
        ("monitor.resample=true", "monitor.resample"),
        ("tracking.enabled=false", "tracking.enabled"),
    ],
)
def test_documented_keys_have_a_typed_home(override, key):
    from omegaconf import OmegaConf

    cfg = compose([override])
    assert OmegaConf.select(cfg, key) is not None


def test_study_derives_its_folders():
    cfg = compose(["study=gust10"])
    assert cfg.paths.study_dir == "results/gust10"
    assert cfg.paths.sim_dir == "results/gust10/sim"
    assert cfg.paths.report_dir == "reports/gust10"


@pytest.mark.parametrize(
    "override, fragment",
    [
        ("sim.flight.weihgt=3", "weihgt"),  # typo'd key
        ("sim.flight.speed=fast", "sim.flight.speed"),  # wrong type
        ("sim.fault.rotor=one", "sim.fault.rotor"),
    ],
)
def test_schema_rejects_typos_and_wrong_types(override, fragment):
    with pytest.raises(ConfigError) as e:
        compose([override])
    assert fragment in str(e.value)
    assert "\n" not in str(e.value)


@pytest.mark.parametrize(
    "overrides, key, value, allowed",
    [
        (["sim.flight.weight=-1"], "sim.flight.weight", "-1", "[2, 4]"),
        (["sim.fault=rotor", "sim.fault.rotor=7"], "sim.fault.rotor", "7", "[1, 6]"),
        (["sim.fault=rotor", "sim.fault.degradation=1.5"], "sim.fault.degradation", "1.5", "[0, 1]"),
        (["sim.sensors.fs=0"], "sim.sensors.fs", "0", "(0, 250]"),
        (["features.window=0.05"], "features.window", "0.05", "[0.1, inf)"),
        (["sim.gust=one_minus_cosine", "sim.gust.hold=-1"], "sim.gust.hold", "-1", "[0, inf)"),
        (["sim.flight.speed=12"], "sim.flight.speed", "12", "[0, 10]"),
        (["sim.rotor.radius=-0.1"], "sim.rotor.radius", "-0.1", "(0, 0.3048]"),
        (["sim.boom.EI=0"], "sim.boom.EI", "0", "(0, inf)"),
        (["sim.vehicle.inertia_ref=[0.028,0.0,0.054]"], "sim.vehicle.inertia_ref[1]", "0", "(0, inf)"),
        (["sim.integrator.dt=0.05"], "sim.integrator.dt", "0.05", "(0, 0.01]"),
        (["sim.duration=0"], "sim.duration", "0", "(0, 3600]"),
    ],
)
def test_out_of_range_values_name_key_value_and_range(overrides, key, value, allowed):
    with pytest.raises(ConfigError) as e:
        compose(overrides)
    msg = str(e.value)
    assert key in msg and value in msg and allowed in msg, msg
    assert "\n" not in msg


def test_unknown_turbulence_level_lists_the_options():
    with pytest.raises(ConfigError) as e:
        compose(["sim.turbulence=extreme"])
    msg = str(e.value)
    assert "sim.turbulence" in msg and "extreme" in msg
    assert all(level in msg for level in ("none", "light", "moderate", "severe"))


def test_direct_level_field_is_validated_too():
    with pytest.raises(ConfigError, match=r"sim.turbulence.level = 'extreme'.*none\|light"):
        compose(["sim.turbulence.level=extreme"])


def test_same_rotor_degraded_twice_is_rejected():
    with pytest.raises(ConfigError, match="degraded twice"):
        compose(["sim.fault=rotor", "sim.fault.rotor=2",
                 "+sim.fault.additional=[{rotor: 2, degradation: 0.5}]"])


def test_several_simultaneous_faults_compose():
    cfg = compose(["sim.fault=rotor", "sim.fault.rotor=1",
                   "sim.fault.additional=[{rotor: 2, degradation: 0.3}]"])
    assert cfg.sim.fault.additional[0].rotor == 2


def test_config_is_read_only_and_resolved():
    from omegaconf.errors import ReadonlyConfigError

    cfg = compose()
    with pytest.raises(ReadonlyConfigError):
        cfg.sim.duration = 1.0
    assert "${" not in str(cfg.paths)


def test_config_hash_is_stable_and_sensitive():
    a, b = compose(), compose()
    assert config_hash(a) == config_hash(b)
    assert config_hash(a, "sim") != config_hash(compose(["sim.flight.speed=7"]), "sim")
    assert config_hash(a, "sim") == config_hash(compose(["features.window=2"]), "sim")


def test_sim_params_is_a_typed_dataclass():
    from hexfdi.config import SimConfig

    sim = sim_params(compose(["sim.flight.speed=5"]))
    assert isinstance(sim, SimConfig)
    assert sim.flight.speed == 5.0


def test_conf_dir_holds_every_group():
    for name in TOP_GROUPS:
        if name != "sim":
            assert (CONF_DIR / name).is_dir()
    for name in SIM_GROUPS:
        assert (CONF_DIR / "sim" / name).is_dir()


@given(st.floats(allow_nan=True, allow_infinity=True))
def test_degradation_validator_accepts_exactly_the_unit_interval(d):
    from omegaconf import OmegaConf

    from hexfdi.config import SimConfig, validate_sim

    sim = OmegaConf.structured(SimConfig)
    sim.fault.kind = "rotor"
    sim.fault.degradation = d
    ok = 0.0 <= d <= 1.0
    if ok:
        validate_sim(sim)
    else:
        with pytest.raises(ConfigError, match="sim.fault.degradation"):
            validate_sim(sim)


@given(st.floats(min_value=-10, max_value=10, allow_nan=False))
def test_weight_validator_accepts_exactly_two_to_four_kg(w):
    from omegaconf import OmegaConf

    from hexfdi.config import SimConfig, validate_sim

    sim = OmegaConf.structured(SimConfig)
    sim.flight.weight = w
    if 2.0 <= w <= 4.0:
        validate_sim(sim)
    else:
        with pytest.raises(ConfigError, match="sim.flight.weight"):
            validate_sim(sim)


@pytest.mark.parametrize("key", ["sim.duration", "sim.flight", "sim.vehicle.spin",
                                 "model.regression.rotors", "features.window",
                                 "sim.flight.speed"])
def test_a_missing_value_a_check_reads_is_a_one_line_error_naming_it(key):
    with pytest.raises(ConfigError, match=rf"^{re.escape(key)} is missing \(\?\?\?\)"):
        compose([f"{key}=???"])


def test_compose_resolves_only_the_base_interpolations_and_gives_the_whole_resolve_tree():
    # compose's plain path resolves the base tree's interpolation nodes alone; the tree must be
    # the one OmegaConf.resolve's whole walk gives (pickled: node types, flags, values)
    import pickle

    from omegaconf import OmegaConf

    from hexfdi.config import composition as comp
    from hexfdi.config import normalise_overrides
    from hexfdi.scenarios import expand_grid

    grid = expand_grid(compose(["grid=table1"]).grid)
    items = [[*s.overrides(), "grid=table1", f"paths.output=results/x/{s.id}.parquet"]
             for s in grid[::40]]
    items += [[f"scenario.id={s.id}", f"monitor.input=results/d/sim/{s.id}.parquet",
               "monitor.plot=false", "study=d"] for s in grid[5::80]]
    items += [["sim/vehicle=octocopter"], ["sim/numerics=reference", "sim/integrator=rk4"],
              ["paths.results=elsewhere", "study=x"]]
    for ovs in items:
        ovs = normalise_overrides(ovs)
        whole, fast = comp._compose_plain(ovs), comp._compose_plain(ovs)
        assert whole is not None, ovs
        OmegaConf.resolve(whole[0])
        comp._resolve_at(fast[0], comp._interpolations(fast[1]))
        assert pickle.dumps(fast[0]) == pickle.dumps(whole[0]), ovs
        assert str(compose(ovs).paths.study_dir) == str(whole[0].paths.study_dir)


def test_plain_container_equals_omegaconfs_to_container():
    # hashing.plain_container reads omegaconf's node storage; its result must be the one
    # OmegaConf.to_container(resolve=True, throw_on_missing=False) gives, types included
    import json

    from omegaconf import OmegaConf

    from hexfdi.config.hashing import plain_container
    from hexfdi.scenarios import expand_grid

    def typed(x):  # JSON alone would not tell 1 from 1.0 or True
        return json.dumps(x, sort_keys=True, default=repr), repr(x)

    grid = expand_grid(compose(["grid=table1"]).grid)
    cfgs = [compose([*s.overrides(), "grid=table1"]) for s in grid[::60]]
    cfgs += [compose(ovs) for ovs in (["sim/vehicle=octocopter"],
                                      ["sim/numerics=reference", "sim/gust=one_minus_cosine"])]
    cfgs.append(compose(["sim.duration=???"], validate_config=False))
    raw = OmegaConf.create({"a": "${b}", "b": 2, "c": {"d": None, "e": "???"}, "f": [1, "${b}"]})
    for cfg in [*cfgs, raw, raw.c, raw.f]:
        want = OmegaConf.to_container(cfg, resolve=True, throw_on_missing=False)
        assert typed(plain_container(cfg)) == typed(want)
    assert plain_container(raw) == {"a": 2, "b": 2, "c": {"d": None, "e": "???"}, "f": [1, 2]}

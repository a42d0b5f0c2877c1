"""Validation of a composed configuration: one generic walk over the schema's field metadata,
then the cross-field checks, explicit and in this module only.

:func:`check_fields` reads every field's range, openness, choices and length from the schema
(:func:`hexfdi.config.schema.param`) and checks the value; nothing else in hexfdi repeats a
single-field check. What a field's metadata cannot hold — a bound that is another field's value
(rates against the integrator step, the rotor radius and the boom length against the hub
spacing, a fault rotor against the rotor count, a fault onset and a gust start inside the
record, the layout's spins against the rotor count, …) — is in :func:`validate_sim` and
:func:`validate`, which run after the walk and so may assume every single field valid.

Every failure is one line naming the key, the value and what is allowed
(:class:`~hexfdi.config.schema.ConfigError`; the CLI exits 2 on it).
"""

from __future__ import annotations

import dataclasses
import math
import typing
from collections.abc import Sequence
from typing import Any

from omegaconf import DictConfig, OmegaConf

from hexfdi.config import schema
from hexfdi.config.hashing import plain_container
from hexfdi.config.schema import (
    Config,
    ConfigError,
    ConfigWarning,
    SimConfig,
    monitor_strain_factor,
)

# --------------------------------------------------------------------------------------------
# the message forms
# --------------------------------------------------------------------------------------------


def _range(key: str, value: Any, lo: float | None, hi: float | None, *, lo_open=False,
           hi_open=False, unit: str = "") -> None:
    ok = isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
    if ok and lo is not None:
        ok = value > lo if lo_open else value >= lo
    if ok and hi is not None:
        ok = value < hi if hi_open else value <= hi
    if not ok:
        left = "(" if lo_open or lo is None else "["
        right = ")" if hi_open or hi is None else "]"
        lo_s = "-inf" if lo is None else f"{lo:g}"
        hi_s = "inf" if hi is None else f"{hi:g}"
        u = f" {unit}" if unit else ""
        raise ConfigError(
            f"{key} = {value!r} is outside the allowed range {left}{lo_s}, {hi_s}{right}{u}"
        )


def _choice(key: str, value: Any, options: Sequence[Any]) -> None:
    if value not in options:
        raise ConfigError(f"{key} = {value!r} is not one of {'|'.join(map(str, options))}")


def _positive(key: str, value: Any, unit: str = "") -> None:
    _range(key, value, 0.0, None, lo_open=True, unit=unit)


# --------------------------------------------------------------------------------------------
# the generic walk
# --------------------------------------------------------------------------------------------

_HINTS: dict[type, dict[str, Any]] = {}


def _hints(cls: type) -> dict[str, Any]:
    if cls not in _HINTS:
        _HINTS[cls] = typing.get_type_hints(cls, vars(schema))
    return _HINTS[cls]


def _dataclass_of(tp: Any) -> type | None:
    return tp if dataclasses.is_dataclass(tp) else None


def _item_dataclass(tp: Any) -> type | None:
    """The dataclass of a ``list[SomeConfig]`` field's items, else None."""
    if typing.get_origin(tp) is list:
        (arg,) = typing.get_args(tp) or (None,)
        return _dataclass_of(arg)
    return None


def _missing(node: Any, name: str) -> bool:
    if isinstance(node, DictConfig):
        return OmegaConf.is_missing(node, name)
    if isinstance(node, _Plain):
        return dict.get(node, name) == "???"
    return getattr(node, name) == "???"


class _Plain(dict):
    """A read-only attribute view of a plain config tree (``OmegaConf.to_container`` output):
    ``node.key`` and ``node["key"]`` as on the DictConfig. The checks walk this view, not the
    DictConfig: OmegaConf's node access made validation about a third of composing a
    configuration (docs/timings.md), and the values, hence every message, are the same. A
    missing value (``???``) that a check reads is a one-line ConfigError naming its key (the
    walk skips missing fields, :func:`_missing`). Schema field names never shadow a dict method
    (``items``, ``get``, …): tests/test_config_schema.py would see it."""

    __slots__ = ("_key",)

    def __init__(self, d: dict, key: str = "") -> None:
        super().__init__(d)
        self._key = key

    def _child(self, name: Any) -> Any:
        value = dict.__getitem__(self, name)
        key = f"{self._key}.{name}" if self._key else str(name)
        if isinstance(value, str) and value == "???":
            raise ConfigError(f"{key} is missing (???): give it a value")
        return _plain(value, key)

    def __getattr__(self, name: str) -> Any:
        if name.startswith("__"):
            raise AttributeError(name)
        try:
            return self._child(name)
        except KeyError:
            raise AttributeError(name) from None

    def __getitem__(self, name: Any) -> Any:
        return self._child(name)


def _plain(x: Any, key: str = "") -> Any:
    if isinstance(x, _Plain):
        return x
    if isinstance(x, dict):
        return _Plain(x, key)
    if isinstance(x, list):
        return [_plain(v, f"{key}[{i}]") for i, v in enumerate(x)]
    return x


def plain_view(cfg: Any) -> Any:
    """What the checks walk: a DictConfig (or ListConfig) as a :class:`_Plain` tree, resolved;
    anything else (a dataclass instance) as it is."""
    if OmegaConf.is_config(cfg):
        return _plain(plain_container(cfg))
    return cfg


def _unit(meta: Any) -> str:
    unit, note = meta.get("unit", ""), meta.get("note", "")
    return f"{unit} ({note})" if unit and note else (unit or (f"({note})" if note else ""))


def check_value(key: str, value: Any, meta: Any) -> None:
    """One field's checks from its schema metadata (range, choices, length; a list's range
    and choices apply to each item, named ``key[i]``). None (an unset optional) passes. A
    range bounded by another field (``cross``) is left to the cross-field checks."""
    if value is None:
        return
    is_list = isinstance(value, (list, tuple)) or OmegaConf.is_list(value)
    if "length" in meta and is_list:
        n, parts = meta["length"]
        if len(value) != n:
            what = f" ({parts})" if parts else ""
            raise ConfigError(f"{key} = {list(value)} must have {n} values{what}, "
                              f"got {len(value)}")
    items = [(f"{key}[{i}]", x) for i, x in enumerate(value)] if is_list else [(key, value)]
    for k, x in items:
        if "choices" in meta:
            _choice(k, x, meta["choices"])
        if "range" in meta and "cross" not in meta:
            lo, hi, lo_open, hi_open = meta["range"]
            _range(k, x, lo, hi, lo_open=lo_open, hi_open=hi_open, unit=_unit(meta))


def check_fields(node: Any, cls: type, key: str) -> None:
    """Walk the schema ``cls`` over ``node`` (a DictConfig or a dataclass instance of it) and
    check every field that declares a range, choices or a length; nested groups and lists of
    groups (``grid.blocks``, ``sim.fault.additional``) are walked too. A mandatory value that is
    still missing (``???``) is skipped: it is a composition matter, not a range."""
    hints = _hints(cls)
    for f in dataclasses.fields(cls):
        k = f"{key}.{f.name}" if key else f.name
        if _missing(node, f.name):
            continue
        value = getattr(node, f.name)
        sub = _dataclass_of(hints[f.name])
        if sub is not None:
            check_fields(value, sub, k)
            continue
        item = _item_dataclass(hints[f.name])
        if item is not None:
            for i, x in enumerate(value):
                check_fields(x, item, f"{k}[{i}]")
            continue
        if f.metadata:
            check_value(k, value, f.metadata)


# --------------------------------------------------------------------------------------------
# cross-field checks
# --------------------------------------------------------------------------------------------


def _rate(key: str, rate: Any, dt: float, p: str) -> None:
    """A rate (Hz) of something sampled on the integrator grid: at most 1/dt, and a whole
    number of steps per period (hexfdi/sim/pack.py ``_steps``). ``dt`` and ``rate > 0`` hold."""
    _range(key, rate, 0.0, 1.0 / dt, lo_open=True,
           unit=f"Hz (at most the integrator rate 1/{p}.integrator.dt = {1.0 / dt:g} Hz)")
    ratio = 1.0 / (rate * dt)
    if abs(ratio - round(ratio)) > 1e-9 * max(1.0, ratio):
        raise ConfigError(f"{key} = {rate!r} gives {ratio:.6g} integrator steps per period at "
                          f"{p}.integrator.dt = {dt:g} s; it must be a whole number (a rate "
                          f"that divides {1.0 / dt:g} Hz)")


def validate_sim(sim: Any, prefix: str = "sim") -> None:
    """The physical model: every field's own checks (:func:`check_fields`), then the
    cross-field checks, each message naming the key at fault. Fields of an unselected fault
    or gust group are a property of the overrides, not of the tree: :func:`check_unselected`.
    ``sim`` is a composed DictConfig section or a :class:`SimConfig` instance."""
    p = prefix
    sim = plain_view(sim)
    check_fields(sim, SimConfig, p)

    v = sim.vehicle
    n = v.n_rotors
    if not 0.0 <= v.rotor_azimuth_offset_deg < 360.0 / n:
        raise ConfigError(f"{p}.vehicle.rotor_azimuth_offset_deg = "
                          f"{v.rotor_azimuth_offset_deg!r} is outside the allowed range "
                          f"[0, {360.0 / n:g}) deg (rotor 1 is the first clockwise from the "
                          "nose)")
    spin = list(v.spin)
    if len(spin) != n or not all(abs(s) == 1.0 for s in spin):
        raise ConfigError(f"{p}.vehicle.spin = {spin} must list n_rotors = {n} values, each +1 "
                          "(CCW from above) or -1")
    if sum(spin) != 0.0:
        raise ConfigError(f"{p}.vehicle.spin = {spin} is not torque-balanced: as many rotors "
                          "must spin +1 as -1")

    r = sim.rotor
    _range(f"{p}.rotor.radius", r.radius, 0.0, v.hub_to_hub / 2, lo_open=True,
           unit="m (must clear the neighbouring rotor: ≤ half the hub spacing)")
    _range(f"{p}.rotor.chord", r.chord, 0.0, r.radius, lo_open=True, hi_open=True,
           unit=f"m (below {p}.rotor.radius)")
    _range(f"{p}.rotor.max_power", r.max_power, max(1, r.n_harmonics), 12,
           unit=f"(at least {p}.rotor.n_harmonics)")
    _range(f"{p}.rotor.omega_min", r.omega_min, 0.0, r.omega_max, hi_open=True,
           unit=f"rad/s (below {p}.rotor.omega_max)")

    b = sim.boom
    _range(f"{p}.boom.length", b.length, 0.0, v.hub_to_hub / 2, lo_open=True,
           unit="m (at most the arm length, half the hub-to-hub diameter)")
    _range(f"{p}.boom.inner", b.inner, 0.0, b.outer, hi_open=True, unit="m (below boom.outer)")

    c = sim.controller
    if len(c.schedule_speeds) < 2 or sorted(c.schedule_speeds) != list(c.schedule_speeds):
        raise ConfigError(f"{p}.controller.schedule_speeds = {list(c.schedule_speeds)} must be "
                          "at least 2 increasing speeds in [0, 10] m/s")
    lo, hi = min(c.schedule_speeds), max(c.schedule_speeds)
    for key, val in ((f"{p}.flight.speed", sim.flight.speed),
                     (f"{p}.flight.speed_final", sim.flight.speed_final)):
        if val is not None:
            _range(key, val, lo, hi, unit=f"m/s (inside {p}.controller.schedule_speeds)")
    i = sim.integrator
    _rate(f"{p}.controller.rate", c.rate, i.dt, p)

    t = sim.turbulence
    if t.noise_dt is not None:
        _range(f"{p}.turbulence.noise_dt", t.noise_dt, 0.0, 0.01, lo_open=True, unit="s")
        ratio = max(i.dt / t.noise_dt, t.noise_dt / i.dt)
        if abs(ratio - round(ratio)) > 1e-9 * max(1.0, ratio):
            raise ConfigError(f"{p}.turbulence.noise_dt = {t.noise_dt!r} and {p}.integrator.dt "
                              f"= {i.dt:g} s: one must be a whole multiple of the other (the "
                              "Dryden grid divides the integrator step, or is held over whole "
                              "steps)")
    if t.level == "none" and t.w20_kt != 0.0:
        raise ConfigError(f"{p}.turbulence.w20_kt = {t.w20_kt!r} must be 0 when "
                          f"{p}.turbulence.level = none")

    g = sim.gust
    if g.kind != "none" and math.hypot(*g.direction) == 0.0:
        raise ConfigError(f"{p}.gust.direction = {list(g.direction)} must be a non-zero vector")
    if g.kind != "none":
        _range(f"{p}.gust.start", g.start, 0.0, sim.duration, hi_open=True,
               unit=f"s (the gust must start within the record, {p}.duration = "
                    f"{sim.duration:g} s)")

    f = sim.fault
    faults = [(f"{p}.fault", f)]
    faults += [(f"{p}.fault.additional[{i}]", a) for i, a in enumerate(f.additional)]
    seen = set()
    for key, a in faults:
        _range(f"{key}.rotor", a.rotor, 1, n)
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


# a fault onset followed by fewer than this many feature windows gets a ConfigWarning: the
# training stage drops windows that straddle the onset, so such a record yields few or no
# fault windows (a 5 s record with onset 4.5 s: none)
MIN_WINDOWS_AFTER_ONSET = 3


def validate(cfg: DictConfig) -> None:
    """Every check of a composed tree: the sim section (:func:`validate_sim`), every other
    field's own checks (:func:`check_fields`), then the cross-field checks of the study
    sections; raises :class:`ConfigError` with one line: key, value, allowed range.
    Warns (:class:`ConfigWarning`) when fewer than ``MIN_WINDOWS_AFTER_ONSET`` feature windows
    follow a fault onset."""
    import warnings

    from hexfdi.names import check_name

    cfg = plain_view(cfg)
    check_name("study", cfg.study)
    if not _missing(cfg.grid, "name"):
        check_name("grid.name", cfg.grid.name)
    validate_sim(cfg.sim)
    for f in dataclasses.fields(Config):
        if f.name != "sim" and dataclasses.is_dataclass(_hints(Config)[f.name]):
            check_fields(cfg[f.name], _hints(Config)[f.name], f.name)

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
    mw = cfg.monitor
    monitor_strain_factor(mw.strain_unit)
    _choice("monitor.resample", str(mw.resample).lower(), ("auto", "true", "false"))
    from hexfdi.diagnosers import names as diagnosers  # lazy: it imports this package

    _choice("model.name", cfg.model.name, diagnosers())
    pc = cfg.model.perceptron
    if len(pc.split) != 3 or any(x <= 0 for x in pc.split) or abs(sum(pc.split) - 1) > 1e-9:
        raise ConfigError(f"model.perceptron.split = {list(pc.split)} must be 3 positive "
                          "fractions (learn, validation, test) summing to 1")
    n = cfg.sim.vehicle.n_rotors
    for j, k in enumerate(cfg.model.regression.rotors):
        _range(f"model.regression.rotors[{j}]", k, 1, n)
        if f"strain_out_{k}" not in fe.channels:  # x of fault class k reads its own boom
            raise ConfigError(f"model.regression.rotors[{j}] = {k} needs strain_out_{k} in "
                              f"features.channels = {list(fe.channels)}")
    for j, blk in enumerate(cfg.grid.blocks):
        for i, x in enumerate(blk.rotors):
            _range(f"grid.blocks[{j}].rotors[{i}]", x, 1, n)

"""Scenario grids of a study: expansion into named scenarios, their overrides, seeds and metadata.

A grid (``conf/grid/*.yaml``, schema :class:`hexfdi.config.GridConfig`) is a list of blocks, each a
cartesian product of flight states and fault or gust levels (mission.md §2). :func:`expand_grid`
turns it into :class:`Scenario` objects with stable readable ids
(``train-fault-r1-d50-v6-m3``, ``test-gust-g5-mz-v4.5-m2.5``, ``test-healthy-light-v4-m2``) and a
seed derived from ``sha256(grid.seed, id)``, so any scenario can be regenerated alone, bit for bit.
:meth:`Scenario.overrides` gives the Hydra overrides that turn the base configuration into that
scenario; the study's own overrides (``grid.overrides``) are appended after them so they win.

Pure functions of the grid and of a composed configuration: composing the scenarios' configs
(:func:`hexfdi.config.compose`), writing the index (:mod:`hexfdi.stages.scenarios`) and
running a stage over a batch of scenarios (:mod:`hexfdi.stages.batch`) are the stages' part.
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import asdict, dataclass, replace
from typing import Any

from omegaconf import DictConfig

from hexfdi.config import ConfigError, config_hash

PHASES = ("train", "test", "figure")  # figure: drawn in the report, never scored in Table 4
BLOCK_KINDS = ("healthy", "gust", "fault")
# metadata keys other tools read (docs/architecture.md, "Simulation record"); keep the names
METADATA_KEYS = ("id", "phase", "label", "health", "rotor", "degradation", "onset", "speed",
                 "weight", "turbulence", "gust_magnitude", "gust_direction", "duration", "seed",
                 "config_hash", "hexfdi_version")


# --------------------------------------------------------------------------------------------
# seeds and ids
# --------------------------------------------------------------------------------------------


def derive_seed(grid_seed: int, scenario_id: str) -> int:
    """63-bit seed from sha256 of (grid seed, id): stable across processes (unlike ``hash()``)."""
    digest = hashlib.sha256(f"{int(grid_seed)}/{scenario_id}".encode()).digest()
    return int.from_bytes(digest[:8], "big") >> 1


def _num(x: float) -> str:
    """Short readable number for ids: 4 -> '4', 4.5 -> '4.5', 8.660254 -> '8.66'."""
    return f"{float(x):.3g}"


def _unit(v: Sequence[float], key: str) -> tuple[float, float, float]:
    if len(v) != 3:
        raise ConfigError(f"{key} = {list(v)} must have 3 components (X, Y, Z)")
    n = math.sqrt(sum(float(c) ** 2 for c in v))
    if not math.isfinite(n) or n == 0.0:
        raise ConfigError(f"{key} = {list(v)} must be a finite non-zero vector")
    return (float(v[0]) / n, float(v[1]) / n, float(v[2]) / n)


def direction_token(u: Sequence[float]) -> str:
    """'px', 'mz', 'pxpymz' for axis and diagonal directions; explicit components otherwise."""
    nz = [(c, ax) for c, ax in zip(u, "xyz", strict=True) if abs(c) > 1e-9]
    mags = [abs(c) for c, _ in nz]
    if max(mags) - min(mags) < 1e-9:
        return "".join(("p" if c > 0 else "m") + ax for c, ax in nz)
    return "d" + "_".join(f"{c:+.2f}".replace("+", "p").replace("-", "m").replace(".", "")
                          for c in u)


# --------------------------------------------------------------------------------------------
# scenarios
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Scenario:
    """One simulated record of a study: identity, flight state and the one fault or gust."""

    id: str
    phase: str  # train | test | figure
    kind: str  # healthy | gust | fault (the grid block's kind)
    speed: float  # m/s
    weight: float  # kg
    turbulence: str  # none | light | moderate | severe
    duration: float  # s
    seed: int
    label: str = ""  # report grouping: modeled | unmodeled flight states
    rotor: int | None = None
    degradation: float = 0.0  # fraction
    gust_magnitude: float = 0.0  # m/s, norm of the gust vector
    gust_direction: tuple[float, float, float] | None = None  # unit vector, earth X, Y, Z
    block: int = 0  # index of the grid block it came from
    onset: float | None = None  # s, fault onset of an `onsets` axis (None: conf default)
    gust_start: float | None = None  # s, gust start of a `gust_starts` axis (None: default)
    block_overrides: tuple[str, ...] = ()  # the block's own Hydra overrides

    @property
    def health(self) -> str:
        if self.kind == "fault":
            return f"rotor{self.rotor}"
        return self.kind

    def overrides(self) -> list[str]:
        """Hydra overrides that make the base configuration this scenario."""
        ov = [f"scenario.id={self.id}", f"scenario.phase={self.phase}",
              f"scenario.label={self.label}" if self.label else "scenario.label=''",
              f"sim.flight.speed={float(self.speed)!r}",
              f"sim.flight.weight={float(self.weight)!r}",
              f"sim.duration={float(self.duration)!r}", f"sim.seed={self.seed}",
              f"sim/turbulence={self.turbulence}"]
        if self.kind == "fault":
            ov += ["sim/fault=rotor", f"sim.fault.rotor={self.rotor}",
                   f"sim.fault.degradation={float(self.degradation)!r}"]
        else:
            ov.append("sim/fault=none")
        if self.kind == "gust":
            d = ",".join(repr(float(c)) for c in self.gust_direction or ())
            ov += ["sim/gust=one_minus_cosine",
                   f"sim.gust.magnitude={float(self.gust_magnitude)!r}",
                   f"sim.gust.direction=[{d}]"]
        else:
            ov.append("sim/gust=none")
        if self.onset is not None:
            ov.append(f"sim.fault.onset={float(self.onset)!r}")
        if self.gust_start is not None:
            ov.append(f"sim.gust.start={float(self.gust_start)!r}")
        return ov + list(self.block_overrides)

    def as_row(self) -> dict[str, Any]:
        d = asdict(self)
        d["health"] = self.health
        d["gust_direction"] = list(self.gust_direction) if self.gust_direction else None
        return d


def _block_get(blk: Any, key: str, default: Any = None) -> Any:
    if isinstance(blk, Mapping):
        return blk.get(key, default)
    return getattr(blk, key, default)


def _block_id(phase: str, kind: str, turbulence: str, speed: float, weight: float,
              extra: str) -> str:
    # severe turbulence is the study's default and stays out of the id, so the ids of
    # mission.md's tables read train-fault-r1-d50-v6-m3
    turb = "" if turbulence == "severe" else f"-{turbulence}"
    mid = f"-{extra}" if extra else ""
    return f"{phase}-{kind}{turb}{mid}-v{_num(speed)}-m{_num(weight)}"


def _override_key(o: str) -> str:
    """'sim.fault.onset' of 'sim.fault.onset=4.7', '+sim/gust=none' -> 'sim.gust'."""
    return o.partition("=")[0].lstrip("+~").replace("/", ".")


def _times(blk: Any, name: str, key: str, kind: str, want: str, duration: float) -> list:
    """A block's ``onsets``/``gust_starts`` axis: [None] if absent, else times in [0, duration)."""
    vals = list(_block_get(blk, name, []) or [])
    if not vals:
        return [None]
    if kind != want:
        raise ConfigError(f"{key}.{name} = {vals} applies to {want} blocks only "
                          f"(this block is {kind})")
    out = []
    for v in vals:
        t = float(v)
        if not (math.isfinite(t) and 0.0 <= t < duration):
            raise ConfigError(f"{key}.{name}: {v!r} must lie in [0, duration = {duration:g}) s")
        out.append(t)
    return out


def _block_overrides(blk: Any, key: str, grid_keys: set[str]) -> tuple[tuple[str, ...], str]:
    """The block's own overrides (sim.* keys the grid axes leave free) and their id suffix."""
    ovs = [str(o) for o in (_block_get(blk, "overrides", []) or [])]
    for j, o in enumerate(ovs):
        k = _override_key(o)
        if "=" not in o or not (k == "sim" or k.startswith("sim.")):
            raise ConfigError(f"{key}.overrides[{j}] = {o!r} must be a Hydra override of a sim "
                              "key, e.g. 'sim.sensors.strain_noise=2e-6'")
        if k in grid_keys:
            raise ConfigError(f"{key}.overrides[{j}] = {o!r} sets {k}, which the grid block "
                              "sets itself (use its speeds/weights/levels/onsets axes)")
    tag = str(_block_get(blk, "tag", "") or "")
    if ovs and not tag:
        tag = "x" + hashlib.sha256(json.dumps(ovs).encode()).hexdigest()[:6]
    if tag and not all(c.isalnum() or c in "._" for c in tag):
        raise ConfigError(f"{key}.tag = {tag!r} may hold letters, digits, '.' and '_' only")
    return tuple(ovs), tag


def expand_block(blk: Any, index: int, grid_seed: int) -> list[Scenario]:
    """The scenarios of one grid block, in a fixed order (speed, weight, levels, then times).

    ``onsets`` (fault blocks) and ``gust_starts`` (gust blocks) are extra axes: each value adds
    ``-o<t>`` / ``-s<t>`` to the id and sets ``sim.fault.onset`` / ``sim.gust.start``. The
    block's ``overrides`` follow the scenario's own; they add ``-<tag>`` to every id, so they
    change the seeds too. A block without these keys makes exactly the ids and seeds it made
    before they existed (Table 1 is unchanged).
    """
    key = f"grid.blocks[{index}]"
    phase, kind = _block_get(blk, "phase"), _block_get(blk, "health")
    if phase not in PHASES:
        raise ConfigError(f"{key}.phase = {phase!r} is not one of {'|'.join(PHASES)}")
    if kind not in BLOCK_KINDS:
        raise ConfigError(f"{key}.health = {kind!r} is not one of {'|'.join(BLOCK_KINDS)}")
    speeds, weights = list(_block_get(blk, "speeds")), list(_block_get(blk, "weights"))
    turb = _block_get(blk, "turbulence", "severe")
    duration = float(_block_get(blk, "duration"))
    label = _block_get(blk, "label", "") or ""
    if not speeds or not weights:
        raise ConfigError(f"{key}: speeds and weights must each list at least one value")

    levels: list[dict[str, Any]] = []
    if kind == "fault":
        rotors = list(_block_get(blk, "rotors", []) or [])
        degs = list(_block_get(blk, "degradations", []) or [])
        if not rotors or not degs:
            raise ConfigError(f"{key}: a fault block needs rotors and degradations "
                              f"(got rotors={rotors}, degradations={degs})")
        for r in rotors:
            for d in degs:
                levels.append({"rotor": int(r), "degradation": float(d),
                               "tag": f"r{int(r)}-d{_num(round(float(d) * 100, 6))}"})
    elif kind == "gust":
        dirs = [list(v) for v in (_block_get(blk, "gust_directions", []) or [])]
        mags = [float(m) for m in (_block_get(blk, "gust_magnitudes", []) or [])]
        if not dirs:
            raise ConfigError(f"{key}: a gust block needs gust_directions")
        # no magnitudes: each direction vector is the gust itself (5(±1,±1,±1) → 8.66 m/s)
        pairs = ([(m, v) for m in mags for v in dirs] if mags
                 else [(math.sqrt(sum(float(c) ** 2 for c in v)), v) for v in dirs])
        for j, (m, v) in enumerate(pairs):
            u = _unit(v, f"{key}.gust_directions[{j % len(dirs)}]")
            if not (math.isfinite(m) and m > 0):
                raise ConfigError(f"{key}.gust_magnitudes: {m!r} must be > 0 m/s")
            levels.append({"gust_magnitude": m, "gust_direction": u,
                           "tag": f"g{_num(m)}-{direction_token(u)}"})
    else:
        levels.append({"tag": ""})
    onsets = _times(blk, "onsets", key, kind, "fault", duration)
    starts = _times(blk, "gust_starts", key, kind, "gust", duration)

    out = []
    for v in speeds:
        for w in weights:
            for lv in levels:
                for onset in onsets:
                    for start in starts:
                        out.append(_scenario(blk, key, index, grid_seed, phase, kind, turb,
                                             duration, label, float(v), float(w), lv, onset,
                                             start))
    return out


def _scenario(blk: Any, key: str, index: int, grid_seed: int, phase: str, kind: str, turb: str,
              duration: float, label: str, v: float, w: float, lv: dict[str, Any],
              onset: float | None, start: float | None) -> Scenario:
    sid = _block_id(phase, kind, turb, v, w, lv["tag"])
    sid += f"-o{_num(onset)}" if onset is not None else ""
    sid += f"-s{_num(start)}" if start is not None else ""
    s = Scenario(id=sid, phase=phase, kind=kind, speed=v, weight=w, turbulence=turb,
                 duration=duration, seed=0, label=label, rotor=lv.get("rotor"),
                 degradation=lv.get("degradation", 0.0),
                 gust_magnitude=lv.get("gust_magnitude", 0.0),
                 gust_direction=lv.get("gust_direction"), block=index, onset=onset,
                 gust_start=start)
    ovs, tag = _block_overrides(blk, key, {_override_key(o) for o in s.overrides()})
    if tag:
        sid += f"-{tag}"
    return replace(s, id=sid, seed=derive_seed(grid_seed, sid), block_overrides=ovs)


def expand_grid(grid: Any) -> list[Scenario]:
    """All scenarios of a grid (``cfg.grid`` or a plain dict), ids unique, order fixed."""
    seed = int(_block_get(grid, "seed", 0))
    out: list[Scenario] = []
    seen: dict[str, int] = {}
    for i, blk in enumerate(_block_get(grid, "blocks", []) or []):
        for s in expand_block(blk, i, seed):
            if s.id in seen:
                raise ConfigError(f"grid.blocks[{i}]: scenario id {s.id!r} already made by "
                                  f"grid.blocks[{seen[s.id]}]; the blocks overlap")
            seen[s.id] = i
            out.append(s)
    return out


def grid_summary(scenarios: Iterable[Scenario]) -> dict[str, Any]:
    """Counts and simulated seconds by phase (the Table 1 check)."""
    sc = list(scenarios)
    by = {p: [s for s in sc if s.phase == p] for p in PHASES}
    return {"scenarios": len(sc), "seconds": sum(s.duration for s in sc),
            **{f"{p}_scenarios": len(v) for p, v in by.items()},
            **{f"{p}_seconds": sum(s.duration for s in v) for p, v in by.items()}}


def _split(items: Sequence[Any], n: int) -> list[list[Any]]:
    """``items`` in ``n`` consecutive chunks whose sizes differ by at most one."""
    size, extra = divmod(len(items), n)
    out, start = [], 0
    for c in range(n):
        stop = start + size + (1 if c < extra else 0)
        out.append(list(items[start:stop]))
        start = stop
    return out


def batches(scenarios: Sequence[Scenario], seconds: float) -> list[tuple[str, list[Scenario]]]:
    """Group scenarios into jobs of at most about ``seconds`` simulated seconds.

    A block longer than ``seconds`` is split into balanced chunks ``b<block>_<k>``; consecutive
    shorter blocks of the same phase share a job ``b<first block>_000`` while they fit. Jobs
    never mix phases (the features stage waits for the training records only), and a grid
    edit changes only the jobs of the blocks it touches. ``seconds <= 0``: one scenario per job.
    """
    if seconds <= 0:
        return [(f"b{s.block:02d}_{k:03d}", [s]) for k, s in enumerate(scenarios)]
    by_block: dict[int, list[Scenario]] = {}
    for s in scenarios:
        by_block.setdefault(s.block, []).append(s)
    out: list[tuple[str, list[Scenario]]] = []
    open_name, open_items, open_secs, open_phase = "", [], 0.0, None

    def flush() -> None:
        nonlocal open_name, open_items, open_secs, open_phase
        if open_items:
            out.append((open_name, open_items))
        open_name, open_items, open_secs, open_phase = "", [], 0.0, None

    for b, items in sorted(by_block.items()):
        total = sum(s.duration for s in items)
        phase = items[0].phase
        if total > seconds:
            flush()
            n = min(len(items), math.ceil(total / seconds))
            out += [(f"b{b:02d}_{c:03d}", chunk) for c, chunk in enumerate(_split(items, n))]
            continue
        if open_items and (phase != open_phase or open_secs + total > seconds):
            flush()
        if not open_items:
            open_name, open_phase = f"b{b:02d}_000", phase
        open_items = open_items + items
        open_secs += total
    flush()
    return out


def chunks(items: Sequence[Any], size: int) -> list[list[Any]]:
    """``items`` in balanced consecutive chunks of at most ``size`` (``size <= 0``: 1 each)."""
    size = 1 if size <= 0 else size
    return _split(items, max(1, math.ceil(len(items) / size))) if items else []


def monitor_batches(sim_batches: Sequence[tuple[str, list[Scenario]]], size: int,
                    phase: str = "test") -> list[tuple[str, list[Scenario]]]:
    """The monitor jobs ``c<k>``: the ``phase`` records of whole consecutive simulate jobs, at
    most ``size`` per job (``size <= 0``: one record each); a simulate job with more than
    ``size`` is split into balanced chunks of its own.

    A monitor job reads the records of the simulate jobs it follows only, so it can run as soon
    as they are done: when the last simulation ends, only its own records are left to monitor,
    not a share of every chunk (chunks of the whole test list waited for the last simulate job
    three times out of four; docs/timings.md)."""
    groups: list[list[Scenario]] = []
    open_: list[Scenario] = []
    for _, batch in sim_batches:
        own = [s for s in batch if s.phase == phase]
        if not own:
            continue
        if size > 0 and len(open_) + len(own) <= size:
            open_ += own
            continue
        if open_:
            groups.append(open_)
        if size > 0 and len(own) <= size:
            open_ = own
        else:
            groups += chunks(own, size)
            open_ = []
    if open_:
        groups.append(open_)
    return [(f"c{k:03d}", g) for k, g in enumerate(groups)]


# --------------------------------------------------------------------------------------------
# metadata of a composed configuration
# --------------------------------------------------------------------------------------------


def scenario_metadata(cfg: DictConfig) -> dict[str, Any]:
    """The ``hexfdi.scenario`` record metadata of a composed configuration (architecture.md).

    health: 'rotor<k>' when a rotor is degraded, else 'gust' when a gust blows, else 'healthy'.
    ``gust_magnitude`` is the norm of the gust vector (0 without a gust) and ``gust_direction``
    its unit vector (None without a gust); ``rotor``/``onset`` are None without a fault.
    """
    import hexfdi

    sim = cfg.sim
    f, g = sim.fault, sim.gust
    faulty = f.kind == "rotor"
    gusty = g.kind != "none" and float(g.magnitude) > 0.0
    if gusty:
        u = _unit(list(g.direction), "sim.gust.direction")
        # the physics applies V_g(t)·e with e the unit direction (physics-reference §4.2)
        gust_magnitude, gust_direction = float(g.magnitude), list(u)
    else:
        gust_magnitude, gust_direction = 0.0, None
    health = f"rotor{int(f.rotor)}" if faulty else ("gust" if gusty else "healthy")
    return {
        "id": str(cfg.scenario.id),
        "phase": str(cfg.scenario.phase),
        "label": str(cfg.scenario.label),
        "health": health,
        "rotor": int(f.rotor) if faulty else None,
        "degradation": float(f.degradation) if faulty else 0.0,
        "onset": float(f.onset) if faulty else None,
        "speed": float(sim.flight.speed),
        "weight": float(sim.flight.weight),
        "turbulence": str(sim.turbulence.level),
        "gust_magnitude": gust_magnitude,
        "gust_direction": gust_direction,
        "duration": float(sim.duration),
        "seed": int(sim.seed),
        "config_hash": config_hash(cfg, "sim"),
        "hexfdi_version": hexfdi.__version__,
    }


# --------------------------------------------------------------------------------------------
# overrides and record keys of scenario jobs
# --------------------------------------------------------------------------------------------


def scenario_overrides(s: Scenario, study_overrides: Sequence[str] = ()) -> list[str]:
    """The full override list of a scenario job: its own, then the study's (which win)."""
    return s.overrides() + list(study_overrides)


def is_sim_override(o: str) -> bool:
    """True for a Hydra override of the sim section (``sim.x=``, ``sim/x=``, ``+sim.x=``)."""
    key = o.partition("=")[0].lstrip("+~")
    return key == "sim" or key.startswith(("sim.", "sim/"))


def record_key(s: Scenario, base_sim_hash: str, study_overrides: Sequence[str]) -> str:
    """Content address of scenario ``s``'s record in the shared store (20 hex digits).

    It hashes what fully determines the record: the scenario's own overrides (id, phase, label,
    flight state, seed, fault/gust, its block's overrides), ``base_sim_hash`` (the sim section
    composed from conf/ for its group selections with the study's overrides) and the study's
    sim overrides (applied after the scenario's, so part of the result). Equal keys therefore
    mean equal sim configs; a different spelling of one config only costs a second simulation.
    The record's exact composed hash (its metadata ``config_hash``) is not the key because
    composing every scenario of a grid at workflow parse time costs far more than hashing its
    overrides (figures: docs/timings.md).
    """
    blob = json.dumps({"sim": base_sim_hash, "scenario": s.overrides(),
                       "study": [o for o in study_overrides if is_sim_override(o)]},
                      sort_keys=True)
    return hashlib.sha256(blob.encode()).hexdigest()[:20]

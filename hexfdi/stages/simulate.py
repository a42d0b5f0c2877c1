"""``hexfdi simulate``: one scenario → one Parquet record (``paths.output``), and the controller
design's disk cache.

Why here and not in hexfdi/sim: the simulator is pure (config in, arrays and a DataFrame out);
writing the record (hexfdi.io), its metadata (hexfdi.scenarios) and keeping designed controller
schedules on disk are the stage's business (tests/test_import_rules.py).

Design cache: ``$HEXFDI_CACHE`` (default ~/.cache/hexfdi) holds ``controller-<key>.npz``. The
key hashes the configuration the design reads (``controller.design_key``: sim.vehicle,
sim.rotor, sim.controller), the source of every hexfdi module the design imports
(``design_sources``), the BLAS/numpy settings of hexfdi/__init__.py (a design from other
OpenBLAS kernels moved the records by up to 4·10⁻¹⁷ strain) and the design's BLAS thread count
(``controller.DESIGN_BLAS_THREADS``; files written before it was pinned carry another key).
A file is used only if it carries this key and its content checksum matches
(``schedule_checksum``); a stale, corrupt or edited file is redesigned and replaced, atomically.

Trim cache (in-process): a batch job simulates many scenarios of one flight state (Table 1: up
to 21 fault records per speed and weight), and the trim (a Newton solve on the quasi-steady
BET vehicle, ~30 ms) reads only sim.vehicle, sim.rotor and the flight state, so
``trim_point`` solves it once per distinct value of those; a fresh solve gives the same bits.
Likewise in-process: the rotor tables (``rotor_tables``, sim.rotor and the air density) and
the packed booms (``boom_pack``: Ritz modes and their exact discretisation, sim.boom,
sim.vehicle and the step, 18 ms a record before it was cached), which every record of a study
shares.
"""

from __future__ import annotations

import copy
import dataclasses
import hashlib
import json
import os
import re
import sys
import zipfile
from pathlib import Path

import numpy as np

import hexfdi
from hexfdi.atomic import atomic_path
from hexfdi.config import sim_params, to_dict
from hexfdi.io import write_record
from hexfdi.scenarios import scenario_metadata
from hexfdi.sim import boom, controller, quasi_steady
from hexfdi.sim.controller import Schedule
from hexfdi.sim.layout import VehicleLayout
from hexfdi.sim.quasi_steady import QuasiSteadyVehicle
from hexfdi.sim.simulate import simulate_detailed
from hexfdi.sim.trim import TrimPoint, solve_trim

# ------------------------------------------------------------------------------------------------
# controller design disk cache
# ------------------------------------------------------------------------------------------------


def _module_file(name: str) -> Path | None:
    """The source file of a hexfdi module (None for a module outside the package)."""
    root = Path(hexfdi.__file__).resolve().parent  # the hexfdi package
    parts = name.split(".")
    if parts[0] != "hexfdi":
        return None
    base = root.joinpath(*parts[1:])
    for f in (base.with_suffix(".py"), base / "__init__.py"):
        if f.is_file():
            return f
    return None


# an import statement of a hexfdi module, at any indentation (imports inside functions count)
_IMPORT_RE = re.compile(r"^[ \t]*(?:from[ \t]+(hexfdi[\w.]*)[ \t]+import[ \t]+(\([^)]*\)|[^\n]*)"
                        r"|import[ \t]+(hexfdi[\w.]*))", re.MULTILINE)


# config.validate imports the diagnoser registry (lazily) only to check model.name; the design
# reads the sim section alone, so the diagnosers and what they import (train, features) stay out
# of its key: editing a diagnoser does not redesign the controller
_NOT_READ_BY_THE_DESIGN = ("hexfdi.diagnosers",)


def design_sources() -> list[Path]:
    """The source files the design is computed from: hexfdi/sim/controller.py and every hexfdi
    module it imports, transitively, with their parent packages (the static import graph,
    imports inside functions included, so hexfdi.sim.quasi_steady and what it uses are in).
    Read with a regular expression, not ``ast`` (0.3 s for these files on a loaded machine);
    an import quoted in a docstring only adds a file, which can only make the key stricter."""
    todo, seen = ["hexfdi.sim.controller"], {}
    while todo:
        name = todo.pop()
        f = _module_file(name)
        if f is None or name in seen or name.startswith(_NOT_READ_BY_THE_DESIGN):
            continue
        seen[name] = f
        for m in _IMPORT_RE.finditer(f.read_text(encoding="utf-8")):
            mod = m[1] or m[3]
            todo.append(mod)
            todo += [".".join(mod.split(".")[:k]) for k in range(1, mod.count(".") + 1)]
            for item in re.sub(r"#[^\n]*", "", m[2] or "").strip().strip("()").split(","):
                if item.split():
                    todo.append(f"{mod}.{item.split()[0]}")  # a submodule, if it is one
    return sorted(set(seen.values()))


_SOURCE_HASH: list[str] = []


def source_hash() -> str:
    """sha256 of the design's source files (:func:`design_sources`), computed once per process:
    a code change anywhere the design reads redesigns, and checkouts that differ in that code
    never share a cache file."""
    if not _SOURCE_HASH:
        h = hashlib.sha256()
        root = Path(hexfdi.__file__).resolve().parents[1]
        for f in design_sources():
            h.update(f.relative_to(root).as_posix().encode() + b"\0" + f.read_bytes() + b"\0")
        _SOURCE_HASH.append(h.hexdigest())
    return _SOURCE_HASH[0]


def design_cache_key(sim) -> str:
    """The disk-cache key of ``sim``'s design (module docstring)."""
    parts = {"design": controller.design_key(sim), "source": source_hash(),
             "libraries": {v: os.environ.get(v, "") for v in sorted(hexfdi.X86_64_DEFAULTS)},
             "blas_threads": controller.DESIGN_BLAS_THREADS}
    return hashlib.sha1(json.dumps(parts, sort_keys=True).encode()).hexdigest()[:16]


def cache_dir() -> Path:
    """Disk cache of designed schedules: $HEXFDI_CACHE or ~/.cache/hexfdi."""
    return Path(os.environ.get("HEXFDI_CACHE", Path.home() / ".cache" / "hexfdi"))


_FIELDS = tuple(Schedule.__dataclass_fields__)


def schedule_checksum(key: str, arrays) -> str:
    """sha256 over the key and every array of a schedule (name, dtype, shape and bytes)."""
    h = hashlib.sha256(key.encode())
    for f in _FIELDS:
        a = np.ascontiguousarray(arrays[f])
        h.update(f"{f}|{a.dtype.str}|{a.shape}".encode())
        h.update(a.tobytes())
    return h.hexdigest()


def load_cached(path: Path, key: str) -> Schedule | None:
    """The schedule in ``path`` if it is intact and designed for ``key``, else None."""
    try:
        with np.load(path, allow_pickle=False) as d:
            arrays = {f: d[f] for f in _FIELDS}
            stored_key, stored_sum = str(d["key"]), str(d["checksum"])
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile):
        return None  # absent, truncated, not an npz, or written before the checksum
    if stored_key != key or stored_sum != schedule_checksum(key, arrays):
        return None
    return Schedule(*(arrays[f] for f in _FIELDS))


def disk_cached_design(sim) -> Schedule:
    """``controller.design(sim)`` through the disk cache (module docstring)."""
    key = design_cache_key(sim)
    path = cache_dir() / f"controller-{key}.npz"
    hit = load_cached(path, key)
    if hit is not None:
        return hit
    sched = controller.design(sim)
    arrays = {f: getattr(sched, f) for f in _FIELDS}
    try:
        with atomic_path(path) as tmp, open(tmp, "wb") as fh:
            np.savez(fh, key=np.array(key), checksum=np.array(schedule_checksum(key, arrays)),
                     **arrays)
    except OSError:
        pass  # no writable cache: the in-process cache still serves this process
    return sched


def design_schedule(sim) -> Schedule:
    """The controller of ``sim``: in-process cache, then disk cache, then design."""
    return controller.design_schedule(sim, designer=disk_cached_design)


_TRIMS: dict[str, TrimPoint] = {}
_TABLES: dict[str, tuple[np.ndarray, np.ndarray]] = {}
_BOOMS: dict[str, boom.BoomPack] = {}
_TRIMS_MAX, _TABLES_MAX, _BOOMS_MAX = 64, 16, 16  # entries before a cache clears


def _cache_key(*parts) -> str:
    """The in-process cache key of the config parts a cached result depends on."""
    return json.dumps([dataclasses.asdict(p) if dataclasses.is_dataclass(p) else p
                       for p in parts], sort_keys=True, default=str)


def _cached(store: dict, limit: int, key: str, build):
    """A deep copy of ``store[key]``, built by ``build()`` on a miss (the store cleared when it
    holds ``limit`` entries): no caller shares arrays with the cache or with another caller."""
    if key not in store:
        if len(store) >= limit:
            store.clear()
        store[key] = build()
    return copy.deepcopy(store[key])


def rotor_tables(sim) -> tuple[np.ndarray, np.ndarray]:
    """``quasi_steady.rotor_tables(sim)`` (the rotor's packed parameters and quadrature tables,
    7–8 ms to build) from the in-process cache when this rotor and air density were built
    before."""
    return _cached(_TABLES, _TABLES_MAX, _cache_key(sim.rotor, float(sim.vehicle.rho)),
                   lambda: quasi_steady.rotor_tables(sim))


def boom_pack(sim) -> boom.BoomPack:
    """``boom.pack_boom`` of ``sim``'s booms at its step (Ritz modes and their exact
    discretisation, about 18 ms) from the in-process cache when these booms, this vehicle and
    this step were packed before."""
    dt = float(sim.integrator.dt)
    return _cached(_BOOMS, _BOOMS_MAX, _cache_key(sim.boom, sim.vehicle, dt),
                   lambda: boom.pack_boom(boom.BoomParams.from_config(sim.boom, sim.vehicle), dt,
                                          VehicleLayout.from_config(sim.vehicle)))


def trim_point(sim) -> TrimPoint:
    """The trim of ``sim`` (what ``pack.pack_model`` solves), from the in-process cache when this
    vehicle, rotor and flight state were trimmed before."""
    f = sim.flight
    key = _cache_key(sim.vehicle, sim.rotor, float(f.weight), float(f.speed), float(f.heading))
    return _cached(_TRIMS, _TRIMS_MAX, key, lambda: solve_trim(
        QuasiSteadyVehicle(sim, float(f.weight), tables=rotor_tables(sim)),
        float(f.speed), float(f.heading)))


# ------------------------------------------------------------------------------------------------
# the stage
# ------------------------------------------------------------------------------------------------


def run(cfg) -> int:
    """``hexfdi simulate <overrides>``: simulate and write ``paths.output`` (one Parquet; with
    sim.sensors.full_rate also ``<stem>.full.parquet``)."""
    sim = sim_params(cfg)
    # the SimConfig itself (simulate_detailed would convert cfg.sim once more) and its id
    res = simulate_detailed(sim, str(cfg.scenario.id), schedule=design_schedule(sim),
                            trim=trim_point(sim), tables=rotor_tables(sim),
                            booms=boom_pack(sim))
    out = Path(str(cfg.paths.output))
    meta = scenario_metadata(cfg)
    meta["status"] = res.status
    if res.status != "ok":
        print(f"hexfdi simulate: WARNING {res.status}; record truncated to "
              f"{len(res.record) / float(cfg.sim.sensors.fs):g} s", file=sys.stderr)
    config = to_dict(cfg)
    write_record(out, res.record, meta, config)
    if res.full is not None:
        write_record(out.with_name(out.stem + ".full.parquet"), res.full, meta, config)
    print(f"hexfdi simulate: wrote {out} ({len(res.record)} samples at "
          f"{cfg.sim.sensors.fs:g} Hz)")
    return 0

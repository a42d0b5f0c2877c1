"""Parquet records of hexfdi: schema, units, scenario metadata and atomic writes.

One simulated scenario is one Parquet file (zstd, float32 signals, float64 time) whose schema
metadata carries the scenario (``hexfdi.scenario``), the resolved configuration (``hexfdi.config``),
the unit of every column (``hexfdi.units``) and ``hexfdi.schema_version`` (docs/architecture.md,
"Simulation record"). Files are written to a hidden temporary file in the target directory and
renamed into place, so a reader (or a resumed Snakemake run) never sees a truncated record, and a
dataset scan of the folder skips unfinished files (pyarrow ignores names starting with ``.``).
"""

from __future__ import annotations

import functools
import json
import os
import re
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.dataset as ds
import pyarrow.parquet as pq

from hexfdi.atomic import atomic_path, sweep_stale

SCHEMA_VERSION = "1"
KEY_SCENARIO = "hexfdi.scenario"
KEY_CONFIG = "hexfdi.config"
KEY_UNITS = "hexfdi.units"
KEY_SCHEMA_VERSION = "hexfdi.schema_version"
COMPRESSION = "zstd"
COMPRESSION_LEVEL = 3
TIME_COLUMN = "t"
ID_COLUMN = "scenario_id"

# column-name pattern -> unit (architecture.md, "Simulation record"); first match wins
_UNIT_RULES: tuple[tuple[str, str], ...] = (
    (r"t", "s"),
    (r"strain_(out|in)_\d+", "1"),  # strain itself, not µε
    (r"acc_[xyz]", "m/s^2"),  # IMU specific force
    (r"tip_acc_[xyz]_\d+", "m/s^2"),
    (r"gyro_[pqr]", "rad/s"),
    (r"[XYZ]", "m"),
    (r"phi|theta|psi", "rad"),
    (r"[uvw]", "m/s"),
    (r"[pqr]", "rad/s"),
    (r"omega_\d+", "rad/s"),
    (r"thrust_\d+", "N"),
    (r"wind_[uvw]", "m/s"),
    (r"fault_active", "bool"),
    (r"scenario_id", ""),
)
_UNIT_PATTERNS = tuple((re.compile(p + r"\Z"), u) for p, u in _UNIT_RULES)


@functools.lru_cache(maxsize=4096)
def column_unit(name: str) -> str:
    """SI unit of a record column from its name ('1' = dimensionless, '' = unknown/label)."""
    for pattern, unit in _UNIT_PATTERNS:
        if pattern.match(name):
            return unit
    return ""


def units_for(columns: Iterable[str]) -> dict[str, str]:
    return {c: column_unit(c) for c in columns}


def _jsonable(x: Any) -> Any:
    """Plain JSON types for numpy scalars/arrays and OmegaConf containers."""
    if isinstance(x, Mapping):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return _jsonable(x.tolist())
    if isinstance(x, np.generic):
        return x.item()
    try:
        from omegaconf import DictConfig, ListConfig, OmegaConf

        if isinstance(x, (DictConfig, ListConfig)):
            return _jsonable(OmegaConf.to_container(x, resolve=True))
    except ImportError:  # pragma: no cover
        pass
    return x


def _dumps(x: Any) -> bytes:
    return json.dumps(_jsonable(x), sort_keys=True, allow_nan=True).encode()


def to_table(df: pd.DataFrame, scenario: Mapping[str, Any], config: Any) -> pa.Table:
    """The Arrow table of a record: dtypes of the contract and hexfdi metadata merged in."""
    if TIME_COLUMN not in df.columns:
        raise ValueError(f"record: column '{TIME_COLUMN}' is missing (columns: {list(df.columns)})")
    dtypes = df.dtypes.to_dict()  # once: each df[c] builds a Series
    casts: dict[str, Any] = {TIME_COLUMN: np.float64}
    for c, dt in dtypes.items():
        if c != TIME_COLUMN and pd.api.types.is_float_dtype(dt):
            casts[c] = np.float32
    casts = {c: d for c, d in casts.items() if dtypes[c] != d}
    if casts:
        # one frame built from the cast columns: the same table as df.astype(casts), without
        # its per-column Series (a third of writing a record)
        df = pd.DataFrame({c: df[c].to_numpy(casts[c]) if c in casts else df[c]
                           for c in df.columns}, index=df.index)
    tbl = pa.Table.from_pandas(df, preserve_index=False)
    sid = scenario.get("id")
    if sid is not None and ID_COLUMN not in tbl.column_names:
        # a dataset scan of many records needs the id in the rows too (framework conventions §4)
        ids = pa.DictionaryArray.from_arrays(pa.array(np.zeros(len(tbl), np.int32)),
                                             pa.array([str(sid)]))
        tbl = tbl.append_column(ID_COLUMN, ids)
    meta = dict(tbl.schema.metadata or {})  # keep the pandas key
    meta[KEY_SCENARIO.encode()] = _dumps(scenario)
    meta[KEY_CONFIG.encode()] = _dumps(config if config is not None else {})
    meta[KEY_UNITS.encode()] = _dumps(units_for(tbl.column_names))
    meta[KEY_SCHEMA_VERSION.encode()] = SCHEMA_VERSION.encode()
    return tbl.replace_schema_metadata(meta)


def atomic_write_table(path: str | os.PathLike, tbl: pa.Table) -> None:
    """Write ``tbl`` to ``path`` via a hidden temp file in the same directory and ``os.replace``.

    The rename is atomic on POSIX within one file system, so ``path`` is either absent, the old
    file, or the complete new file; the temp file is removed on any exception.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    floats = [f.name for f in tbl.schema if pa.types.is_floating(f.type)]
    others = [f.name for f in tbl.schema if not pa.types.is_floating(f.type)]
    # leftovers of a writer of this target that was killed (kill -9 cannot run the cleanup);
    # a concurrent live writer's temp file is locked and kept (hexfdi.atomic)
    sweep_stale(path.parent, target=path.name)
    with atomic_path(path) as tmp, open(tmp, "wb") as fh:
        pq.write_table(tbl, fh, compression=COMPRESSION, compression_level=COMPRESSION_LEVEL,
                       use_dictionary=others or False, use_byte_stream_split=floats or False)
        fh.flush()
        os.fsync(fh.fileno())


def write_record(path: str | os.PathLike, df: pd.DataFrame, scenario: dict, config: Any) -> None:
    """Write one scenario record: Parquet/zstd, float32 signals, float64 ``t``, hexfdi metadata.

    ``scenario`` is the dict of :func:`hexfdi.scenarios.scenario_metadata`; ``config`` the resolved
    configuration (dict or DictConfig). Atomic: never leaves a partial file at ``path``.
    """
    atomic_write_table(path, to_table(df, scenario, config))


def _decode(meta: Mapping[bytes, bytes] | None, path: Any) -> dict[str, Any]:
    if not meta or KEY_SCENARIO.encode() not in meta:
        raise ValueError(f"{path}: not a hexfdi record (no '{KEY_SCENARIO}' schema metadata)")
    return json.loads(meta[KEY_SCENARIO.encode()])


def read_scenario_meta(path: str | os.PathLike) -> dict[str, Any]:
    """The ``hexfdi.scenario`` metadata of a record, from the footer only (no data pages read)."""
    return _decode(pq.read_schema(path).metadata, path)


def read_metadata(path: str | os.PathLike) -> dict[str, Any]:
    """All hexfdi metadata of a record: scenario, config, units and schema_version, decoded."""
    meta = pq.read_schema(path).metadata or {}
    out: dict[str, Any] = {"scenario": _decode(meta, path)}
    for key, name in ((KEY_CONFIG, "config"), (KEY_UNITS, "units")):
        raw = meta.get(key.encode())
        out[name] = json.loads(raw) if raw is not None else None
    raw = meta.get(KEY_SCHEMA_VERSION.encode())
    out["schema_version"] = raw.decode() if raw is not None else None
    return out


def read_record(path: str | os.PathLike,
                columns: Sequence[str] | None = None) -> tuple[pd.DataFrame, dict[str, Any]]:
    """(data, scenario metadata) of one record; ``columns`` restricts the columns read."""
    tbl = pq.read_table(path, columns=list(columns) if columns is not None else None)
    scenario = _decode(tbl.schema.metadata, path)
    return tbl.to_pandas(), scenario


def open_dataset(paths: Sequence[str | os.PathLike] | str | os.PathLike) -> ds.Dataset:
    """A pyarrow dataset over records: an explicit list of files (preferred: exactly the inputs
    of a rule, so no stale file is read) or a folder (hidden temp files are skipped)."""
    if isinstance(paths, (str, os.PathLike)):
        return ds.dataset(str(paths), format="parquet")
    return ds.dataset([str(p) for p in paths], format="parquet")


def write_table_atomic(path: str | os.PathLike, df: pd.DataFrame,
                       metadata: Mapping[str, Any] | None = None) -> None:
    """Atomically write a plain table (index, features) with optional JSON metadata keys."""
    tbl = pa.Table.from_pandas(df, preserve_index=False)
    if metadata:
        meta = dict(tbl.schema.metadata or {})
        meta.update({k.encode(): _dumps(v) for k, v in metadata.items()})
        tbl = tbl.replace_schema_metadata(meta)
    atomic_write_table(path, tbl)

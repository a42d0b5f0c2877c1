"""Flight-log readers of the monitor stage: CSV, Parquet and PX4 ULog into one table.

Public API::

    read_log(path, ulog_topic='') -> (DataFrame, scenario metadata)
    write_ulog(path, topic, t_us, fields, start_us=0) -> None   a minimal one-topic ULog writer

- CSV: a header line, then one row per sample (pandas.read_csv).
- Parquet: a hexfdi record (hexfdi.io.read_record, its scenario metadata kept) or any table.
- PX4 ULog (``.ulg``) through ``pyulog`` (optional extra ``hexfdi[ulog]``): the topic named by
  ``monitor.ulog_topic``, instance 0 (a multi-instance topic's other instances are ignored, and
  said so in the error when the topic is missing); its fields become columns under their ULog
  names (an array field ``float32[6] strain`` gives ``strain[0]`` … ``strain[5]``), the time is
  its ``timestamp`` (µs since boot: ``monitor.time_column=timestamp monitor.time_unit=us``).

A file that cannot be read (missing, empty, truncated, not the format its suffix says) is one
ConfigError line naming ``monitor.input`` and the reader's reason, never a traceback.

``write_ulog`` writes the ULog file format (docs.px4.io "ULog File Format": header, flag bits,
format, add-logged and data messages) for one topic of uint64 ``timestamp`` plus float32 /
uint64 fields, as PX4's logger lays it out; it exists so that the example log and the tests
have a real ``.ulg`` to read, and is checked by reading its files back with pyulog.

They open and write files, so they sit with the stages (formerly hexfdi/monitor/readers.py); the
monitor itself only sees the table they return.
"""

from __future__ import annotations

import os
import struct
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from hexfdi.config import ConfigError

SUFFIXES = (".csv", ".parquet", ".pq", ".ulg")


def _reason(e: BaseException) -> str:
    s = " ".join(str(e).split()) or type(e).__name__
    return s[:160]


def read_log(path: str | os.PathLike, ulog_topic: str = "") -> tuple[pd.DataFrame, dict[str, Any]]:
    """(table, scenario metadata: {} unless a hexfdi record) of a log file (module docstring)."""
    path = Path(path)
    key = f"monitor.input = {str(path)!r}"
    if not path.is_file():
        raise ConfigError(f"{key} does not exist or is not a file")
    suffix = path.suffix.lower()
    if suffix not in SUFFIXES:
        raise ConfigError(f"{key} is not one of {'|'.join(SUFFIXES)}|- (stdin)")
    if path.stat().st_size == 0:
        raise ConfigError(f"{key} is empty")
    if suffix == ".csv":
        try:
            return pd.read_csv(path), {}
        except (ValueError, UnicodeDecodeError, pd.errors.ParserError) as e:
            raise ConfigError(f"{key} is not a readable CSV file: {_reason(e)}") from None
    if suffix == ".ulg":
        return _read_ulog(path, ulog_topic, key), {}
    import pyarrow as pa

    from hexfdi.io import read_record

    try:
        return read_record(path)
    except ValueError:  # a plain Parquet table without hexfdi metadata
        pass
    except (pa.ArrowException, OSError) as e:
        raise ConfigError(f"{key} is not a readable Parquet file (truncated or not Parquet: "
                          f"{_reason(e)})") from None
    try:
        return pd.read_parquet(path), {}
    except (pa.ArrowException, OSError, ValueError) as e:
        raise ConfigError(f"{key} is not a readable Parquet file: {_reason(e)}") from None


def _read_ulog(path: Path, topic: str, key: str) -> pd.DataFrame:
    if not topic:
        raise ConfigError(f"{key} is a ULog file: set monitor.ulog_topic to the topic holding "
                          "the boom strains")
    try:
        from pyulog import ULog
    except ImportError:
        raise ConfigError("reading a .ulg log needs the optional 'pyulog' package "
                          "(pip install 'hexfdi[ulog]' or pip install pyulog)") from None
    try:
        log = ULog(str(path), message_name_filter_list=[topic])
    except Exception as e:  # pyulog raises assorted errors on corrupt files
        raise ConfigError(f"{key} is not a readable ULog file: {_reason(e)}") from None
    found = [d for d in log.data_list if d.name == topic]
    if not found:
        try:
            names = sorted({d.name for d in ULog(str(path)).data_list})
        except Exception:  # pragma: no cover - the first read succeeded
            names = []
        raise ConfigError(f"monitor.ulog_topic = {topic!r} is not logged in {str(path)!r} "
                          f"(topics: {names[:20]})")
    data = min(found, key=lambda d: d.multi_id).data
    return pd.DataFrame({k: np.asarray(v) for k, v in data.items()})


# ------------------------------------------------------------------------------------------
# a minimal ULog writer (PX4 ULog file format, version 1)
# ------------------------------------------------------------------------------------------

_MAGIC = b"ULog\x01\x12\x35"
_TYPES = {"float": ("<f4", "f"), "uint64_t": ("<u8", "Q"), "double": ("<f8", "d")}


def _msg(kind: bytes, payload: bytes) -> bytes:
    return struct.pack("<HB", len(payload), kind[0]) + payload


def write_ulog(path: str | os.PathLike, topic: str, t_us: np.ndarray,
               fields: Mapping[str, tuple[str, np.ndarray]], start_us: int = 0) -> None:
    """One topic as a ULog file: ``fields`` {name: (ulog type, values (n,) or (n, m))}; a 2-D
    value is an array field ``type[m] name``. Types: float, double, uint64_t."""
    t_us = np.asarray(t_us, dtype=np.uint64)
    n = t_us.size
    spec = ["uint64_t timestamp"]
    cols = [("timestamp", "<u8", t_us.reshape(n, 1))]
    for name, (typ, values) in fields.items():
        if typ not in _TYPES:
            raise ValueError(f"ULog field type {typ!r} is not one of {sorted(_TYPES)}")
        v = np.asarray(values)
        v2 = v.reshape(n, -1)
        spec.append(f"{typ}[{v2.shape[1]}] {name}" if v.ndim == 2 else f"{typ} {name}")
        cols.append((name, _TYPES[typ][0], v2))
    dtype = np.dtype([(f"c{i}", d, (a.shape[1],)) for i, (_, d, a) in enumerate(cols)])
    rows = np.zeros(n, dtype=dtype)
    for i, (_, d, a) in enumerate(cols):
        rows[f"c{i}"] = a.astype(d)
    msg_id = 0
    out = bytearray(_MAGIC + b"\x01" + struct.pack("<Q", int(start_us)))
    out += _msg(b"B", bytes(16) + struct.pack("<3Q", 0, 0, 0))
    out += _msg(b"F", f"{topic}:{';'.join(spec)};".encode())
    out += _msg(b"A", struct.pack("<BH", 0, msg_id) + topic.encode())
    head = struct.pack("<H", msg_id)
    for i in range(n):
        r = rows[i : i + 1].tobytes()
        out += _msg(b"D", head + r)
    from hexfdi.atomic import atomic_path

    with atomic_path(path) as tmp:
        Path(tmp).write_bytes(bytes(out))

"""The ``hexfdi monitor`` stage: the online monitor over a record file or a live CSV stream.

``hexfdi monitor input=<file> model=<model.json | runs:/… | run id | models:/…> [output=<file>]``

Input (``monitor.input``), checked against the input contract (hexfdi.monitor.contract; README
"Use the monitor on your own flight data") before any decision, every violation one ConfigError
line (exit code 2, nothing written):
- a log file (hexfdi.stages.readers): a hexfdi record or any Parquet table, a CSV file with a
  header line, or a PX4 ULog file (``monitor.ulog_topic``). ``monitor.time_column`` in
  ``monitor.time_unit``; the six strains from ``monitor.channels`` (a list in boom order or a
  mapping {column: model channel}) in ``monitor.strain_unit``.
- ``-``: CSV lines on standard input (header line first) as a live stream: each decision is
  printed as one JSON line (NaN as null) and flushed; the decisions Parquet (no plot: the
  stream's samples are not kept) only if ``output`` is set.

The log's rate is inferred from its median time step; with ``monitor.resample=auto`` (default) a
log at another rate or with timestamps off the model grid (jitter) is resampled to the model
grid and the stage says so; on a clean log at the model rate nothing changes. Each window passes
the sample checks (hexfdi.monitor.quality) and the plausibility checks
(hexfdi.monitor.plausibility, limits from ``sim.boom``/``sim.sensors``/``monitor``) or its
decision is withheld with the reason code. A log that yields no decision at all is an error
with the reason, never an empty file.

Output: the decisions (architecture.md "Monitor decisions") as Parquet at ``monitor.output``
(default ``hexfdi.names.monitor_default_output``: beside an input under results/, else
``results/monitor/<stem>.decisions.parquet``), zstd, written atomically, with
key-value metadata ``hexfdi.scenario`` (the record's scenario), ``hexfdi.units`` (column units),
``hexfdi.monitor`` (model provenance, rates, window, stride, withheld counts by reason); and, if
``monitor.plot``, a Fig. 11–13 style PNG ``<output stem>.png`` beside it (at most
MAX_PLOT_ROWS decisions drawn, every k-th beyond: memory bounded whatever the log's length).

Model (``monitor.model``): the paper's bundle (format hexfdi.monitor/1: a path or an MLflow
reference, hexfdi.stages.bundles.load_bundle), or the ``model.json`` of another diagnoser, a
path or an MLflow reference too (format hexfdi.diagnoser/1, written by ``hexfdi train
model=<name>``): its windows are formed
and checked exactly as the paper's (one-class carrier, hexfdi.diagnosers.stream) and each
unflagged window is decided by the diagnoser, batch and stdin streaming alike.

Public API::

    run(cfg) -> int
    load_model(source, cfg) -> (model, packed)   a model.json bundle, or a diagnoser document
    read_input(cfg, packed) -> (t, X, meta, fs_in, t0)
    write_decisions(path, decisions, scenario, extra=None) -> None
    read_decisions(path) -> (decisions DataFrame, scenario dict)
    plot_decisions(path, decisions, scenario, t_mean=None, means=None) -> None
"""

from __future__ import annotations

import json
import math
import os
import sys
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any, TextIO

import numpy as np
import pandas as pd

from hexfdi.atomic import atomic_path
from hexfdi.config import ConfigError
from hexfdi.names import monitor_default_output

UNITS = {"t": "s", "label": "class (0 healthy, else rotor; -1 withheld)", "d_hat": "fraction",
         "d_low": "fraction", "d_high": "fraction", "flag": "reason code"}  # p_<class>: "1"
KEY_MONITOR = "hexfdi.monitor"
MAX_PLOT_ROWS = 20_000  # decisions drawn at most (every k-th beyond): the plot's memory bound


# ------------------------------------------------------------------------------------------
# input
# ------------------------------------------------------------------------------------------


def _contract(cfg: Any, packed: Any) -> Any:
    from hexfdi.monitor import contract

    return contract.from_config(cfg.monitor, packed.channels)


def estimate_fs(t: np.ndarray) -> float | None:
    """Input rate from the median positive step of the finite times (None if unknown)."""
    tf = t[np.isfinite(t)]
    dt = np.diff(tf)
    dt = dt[dt > 0]
    return float(1.0 / np.median(dt)) if dt.size else None


def _numeric(col: pd.Series) -> np.ndarray:
    v = col.to_numpy()
    if v.dtype.kind in "iuf":
        return v
    return pd.to_numeric(col, errors="coerce").to_numpy(np.float64)


def read_input(cfg: Any, packed: Any) -> tuple[np.ndarray, np.ndarray, dict[str, Any],
                                               float | None, float]:
    """(t in s from t0, X in strain in the model's channel order, scenario metadata, inferred
    input rate, t0 in s) of ``monitor.input``, checked against the input contract."""
    from hexfdi.monitor import contract, plausibility
    from hexfdi.stages.readers import read_log

    c = _contract(cfg, packed)
    path = Path(str(cfg.monitor.input))
    df, meta = read_log(path, str(cfg.monitor.ulog_topic))
    contract.check_columns(list(df.columns), c, repr(str(path)))
    t, t0 = contract.time_seconds(_numeric(df[c.time_column]), c, packed.fs)
    X = np.empty((t.size, len(c.columns)))
    with np.errstate(over="ignore", invalid="ignore"):
        for j, col in enumerate(c.columns):
            X[:, j] = _numeric(df[col]).astype(np.float64) * c.strain_factor
    lim = plausibility.limits(cfg)
    contract.check_strain_magnitude(X, c, float(lim[plausibility.EPS_MAX]),
                                    float(cfg.sim.sensors.strain_noise))
    if not meta:
        meta = {"id": path.stem.removesuffix(".decisions"), "source": str(path)}
    return t, X, dict(meta), estimate_fs(t), t0


# ------------------------------------------------------------------------------------------
# output
# ------------------------------------------------------------------------------------------


def _dumps(x: Any) -> bytes:
    from hexfdi.io import _jsonable

    return json.dumps(_jsonable(x), sort_keys=True, allow_nan=True).encode()


def write_decisions(path: str | os.PathLike, decisions: pd.DataFrame,
                    scenario: Mapping[str, Any], extra: Mapping[str, Any] | None = None) -> None:
    """Decisions Parquet: zstd, atomic, scenario/units/monitor metadata (module docstring)."""
    import pyarrow as pa

    from hexfdi.io import KEY_SCENARIO, KEY_UNITS, atomic_write_table

    df = decisions.copy()
    df["label"] = df["label"].astype(np.int8)
    df["flag"] = df["flag"].astype(str)
    tbl = pa.Table.from_pandas(df, preserve_index=False)
    i_flag = tbl.schema.get_field_index("flag")
    tbl = tbl.cast(tbl.schema.set(i_flag, pa.field("flag", pa.string())))
    meta = dict(tbl.schema.metadata or {})  # keep the pandas key
    meta[KEY_SCENARIO.encode()] = _dumps(dict(scenario))
    units = {str(c): UNITS.get(str(c), "1") for c in df.columns
             if str(c) in UNITS or str(c).startswith("p_")}
    meta[KEY_UNITS.encode()] = _dumps(units)
    meta[KEY_MONITOR.encode()] = _dumps(dict(extra or {}))
    atomic_write_table(path, tbl.replace_schema_metadata(meta))


def read_decisions(path: str | os.PathLike) -> tuple[pd.DataFrame, dict[str, Any]]:
    """(decisions, scenario metadata) of a decisions file."""
    import pyarrow.parquet as pq

    from hexfdi.io import KEY_SCENARIO

    tbl = pq.read_table(path)
    raw = (tbl.schema.metadata or {}).get(KEY_SCENARIO.encode())
    df = tbl.to_pandas()
    df["flag"] = df["flag"].astype(str)
    return df, (json.loads(raw) if raw else {})




# ------------------------------------------------------------------------------------------
# plot (Fig. 11-13 of the paper)
# ------------------------------------------------------------------------------------------


def plot_decisions(path: str | os.PathLike, decisions: pd.DataFrame,
                   scenario: Mapping[str, Any], t_mean: np.ndarray | None = None,
                   means: np.ndarray | None = None) -> None:
    """Window means (top), class decisions with probability (middle), d̂ with its 95 % interval
    and the true d (bottom); fault onset (black dashed) and detection (brown dashed) lines."""
    from matplotlib.figure import Figure

    from hexfdi.monitor.metrics import detection_time, fault_rotor

    dt_onset = detection_time(decisions, scenario) if scenario.get("health") else math.nan
    step = max(1, -(-len(decisions) // MAX_PLOT_ROWS))  # memory bounded whatever the length
    if step > 1:
        decisions = decisions.iloc[::step]
        if t_mean is not None and means is not None:
            t_mean, means = t_mean[::step], means[::step]
    fig = Figure(figsize=(8.0, 8.0), layout="constrained")
    ax_s, ax_c, ax_d = fig.subplots(3, 1, sharex=True)
    if t_mean is not None and means is not None and len(t_mean):
        for j in range(means.shape[1]):
            ax_s.plot(t_mean, means[:, j] * 1e6, lw=1.2, label=f"boom {j + 1}")
    ax_s.set_ylabel("window-mean strain (µε)")
    ax_s.legend(ncol=6, fontsize=7, loc="best")
    t = decisions["t"].to_numpy(np.float64)
    label = decisions["label"].to_numpy(np.int64)
    flag = decisions["flag"].astype(str).to_numpy()
    from hexfdi.labels import class_name, plot_style, prob_column

    for k in sorted(set(label[label >= 0].tolist())):
        (marker, color), name = plot_style(k), class_name(k)
        sel = (label == k) & (flag == "")
        if sel.any() and prob_column(k) in decisions.columns:
            ax_c.plot(t[sel], decisions[prob_column(k)].to_numpy()[sel], marker, color=color, ms=5,
                      ls="none", label=name)
            if k:
                d = decisions["d_hat"].to_numpy()[sel]
                lo = decisions["d_low"].to_numpy()[sel]
                hi = decisions["d_high"].to_numpy()[sel]
                ax_d.errorbar(t[sel], 100 * d, yerr=[100 * (d - lo), 100 * (hi - d)],
                              fmt=marker, color=color, ms=4, lw=0.8, capsize=1.5,
                              label=f"{name}: d̂ ± 95 %")
    held = flag != ""
    if held.any():
        ax_c.plot(t[held], np.zeros(held.sum()), "|", color="0.5", ms=8,
                  label=f"withheld ({held.sum()})")
    ax_c.set_ylim(-0.05, 1.05)
    ax_c.set_ylabel("probability of the decided class")
    ax_c.legend(fontsize=7, ncol=5, loc="lower right")
    rotor = fault_rotor(scenario) if scenario.get("health") else 0
    onset = scenario.get("onset")
    if rotor and onset is not None:
        onset = float(onset)
        true_d = 100 * float(scenario.get("degradation") or 0.0)
        tt = np.array([onset, max(onset, float(t.max()) if t.size else onset)])
        ax_d.plot(tt, [true_d, true_d], color="0.55", lw=2, label=f"true d = {true_d:g} %")
        for ax in (ax_s, ax_c, ax_d):
            ax.axvline(onset, color="k", ls="--", lw=1)
        dt = dt_onset
        if math.isfinite(dt):
            for ax in (ax_c, ax_d):
                ax.axvline(onset + dt, color="tab:brown", ls="--", lw=1,
                           label=f"detected +{dt:.1f} s" if ax is ax_d else None)
    ax_d.set_ylabel("rotor degradation (%)")
    ax_d.set_xlabel("time t (s), window end")
    ax_d.legend(fontsize=7, loc="best")
    title = str(scenario.get("id", ""))
    if scenario.get("health"):
        title += f" — {scenario.get('health')}"
        if rotor:
            title += f" d = {100 * float(scenario.get('degradation') or 0):g} %"
        if scenario.get("speed") is not None:
            title += f", {scenario.get('speed')} m/s, {scenario.get('weight')} kg"
    fig.suptitle(title, fontsize=10)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=110)


# ------------------------------------------------------------------------------------------
# stage
# ------------------------------------------------------------------------------------------


def resample_record(t: np.ndarray, X: np.ndarray, fs: float
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A record on the model grid through the streaming Resampler: (t_k, X_k, event bits)."""
    from hexfdi.monitor.streaming import Resampler

    rs = Resampler(fs)
    items = [it for i in range(t.size) for it in rs.push(t[i], X[i])]
    return (np.array([it[0] for it in items], dtype=np.float64),
            np.array([it[1] for it in items], dtype=np.float64).reshape(-1, X.shape[1]),
            np.array([it[2] for it in items], dtype=np.int64))


def _json_line(d: Any, classes: tuple[int, ...]) -> str:
    def num(v: float) -> float | None:
        return None if not math.isfinite(v) else v

    from hexfdi.labels import prob_column

    row: dict[str, Any] = {"t": round(d.t, 9), "label": d.label}
    for k, p in zip(classes, d.p, strict=True):
        row[prob_column(k)] = num(p)
    row.update(d_hat=num(d.d_hat), d_low=num(d.d_low), d_high=num(d.d_high), flag=d.flag)
    return json.dumps(row)


def _parse(line: str, index: dict[str, int], c: Any) -> tuple[float, np.ndarray]:
    fields = line.rstrip("\r\n").split(",")

    def val(name: str) -> float:
        i = index.get(name)
        if i is None or i >= len(fields):
            return math.nan
        try:
            return float(fields[i])
        except ValueError:
            return math.nan

    return (val(c.time_column) * c.time_factor,
            np.array([val(col) * c.strain_factor for col in c.columns]))


def stream(cfg: Any, bundle: Any, lines: Iterable[str], out: TextIO,
           limits: np.ndarray | None = None) -> list[Any]:
    """The live path: CSV lines (header first) in, one JSON line per decision out (flushed).

    The contract's columns and units apply; the rate cannot be inferred before the samples
    arrive, so ``monitor.resample=auto`` resamples (the identity for samples on the model grid).
    """
    from hexfdi.monitor import contract
    from hexfdi.monitor.batch import pack_bundle
    from hexfdi.monitor.streaming import OnlineMonitor

    diag = _is_diagnoser(bundle)
    if diag:
        from hexfdi.diagnosers.stream import DiagnoserMonitor, carrier

        packed = carrier(bundle.channels, bundle.fs, bundle.window_s, bundle.stride_s)
    else:
        packed = pack_bundle(bundle)
    c = _contract(cfg, packed)
    it = iter(lines)
    header = next(it, None)
    if header is None:
        raise ConfigError("monitor.input = '-': standard input is empty (expected a CSV header)")
    names = [h.strip() for h in header.rstrip("\r\n").split(",")]
    contract.check_columns(names, c, "the CSV header on standard input")
    index = {n: i for i, n in enumerate(names)}
    if diag:
        mon = DiagnoserMonitor(bundle, stride=float(cfg.features.stride),
                               dead_channel_window=float(cfg.monitor.dead_channel_window),
                               resample=c.resample != "false", limits=limits)
    else:
        mon = OnlineMonitor(bundle, stride=float(cfg.features.stride),
                            dead_channel_window=float(cfg.monitor.dead_channel_window),
                            resample=c.resample != "false", packed=packed, limits=limits)
    decisions = []
    for line in it:
        if not line.strip():
            continue
        t, x = _parse(line, index, c)
        d = mon.push(t, x)
        if d is not None:
            decisions.append(d)
            out.write(_json_line(d, mon.classes) + "\n")
            out.flush()
    return decisions


def _no_decisions(cfg: Any, t: np.ndarray, packed: Any) -> ConfigError:
    fin = t[np.isfinite(t)]
    span = float(fin.max() - fin.min()) if fin.size else 0.0
    return ConfigError(f"monitor.input = {str(cfg.monitor.input)!r}: 0 decisions: its "
                       f"{fin.size} timed samples span {span:.6g} s, less than one "
                       f"{packed.window_s:g} s window of the model's {packed.fs:g} Hz grid "
                       "without a gap; no output written")


def load_model(source: str, cfg: Any) -> tuple[Any, Any]:
    """(model, packed): the paper's Bundle and its packed arrays, or a diagnoser's Decider and
    the carrier that windows for it (module docstring). A malformed diagnoser bundle is one
    ConfigError line naming the field."""
    from hexfdi.monitor.batch import pack_bundle
    from hexfdi.stages.bundles import load_bundle

    # a file or an MLflow reference; another diagnoser's bundle comes back as its document
    bundle = load_bundle(str(source), cfg)
    if not isinstance(bundle, dict):
        return bundle, pack_bundle(bundle)
    doc = bundle
    from hexfdi import diagnosers
    from hexfdi.diagnosers.stream import carrier

    try:
        dec = diagnosers.load(doc)
    except ValueError as e:  # BundleError, or a class set the labels refuse
        raise ConfigError(f"monitor.model = {str(source)!r} is not a valid diagnoser bundle: "
                          f"{' '.join(str(e).split())[:200]}") from None
    return dec, carrier(dec.channels, dec.fs, dec.window_s, dec.stride_s)


def _is_diagnoser(model: Any) -> bool:
    from hexfdi.models.bundle import Bundle

    return model is not None and not isinstance(model, Bundle) and hasattr(model, "step")


def decide_log(cfg: Any, bundle: Any, packed: Any, lim: Any
               ) -> tuple[pd.DataFrame, np.ndarray, dict[str, Any], dict[str, Any]]:
    """Decisions on the log file at ``monitor.input``, made as the monitor stage makes them:
    the input contract, resampling (``monitor.resample``), plausibility flags (``lim``, from
    :func:`hexfdi.monitor.plausibility.limits`). Returns (decisions with times in the log's
    clock, the window means, the log's scenario metadata, facts for the output's metadata).
    The report's figure-only scenarios call it too, so they are decided exactly as here."""
    from hexfdi.monitor import contract
    from hexfdi.monitor.batch import decide_record

    c = _contract(cfg, packed)
    t, X, meta, fs_in, t0 = read_input(cfg, packed)
    info: dict[str, Any] = {"fs_input": fs_in, "t0": t0}
    resampled = (c.resample == "true" or (
        c.resample == "auto" and contract.needs_resampling(t, float(fs_in), packed.fs)))
    row_bits = None
    if resampled:
        t, X, row_bits = resample_record(t, X, packed.fs)
        info["resampled_from_hz"] = fs_in
        print(f"hexfdi monitor: input at {fs_in:.6g} Hz (median step) resampled to the model's "
              f"{packed.fs:g} Hz grid (monitor.resample={c.resample})")
    diag = _is_diagnoser(bundle)
    decisions, means = decide_record(
        None if diag else bundle, t, X, fs=packed.fs if resampled else fs_in,
        stride=float(cfg.features.stride),
        dead_channel_window=float(cfg.monitor.dead_channel_window), row_bits=row_bits,
        packed=packed, limits=lim, with_means=True)
    if diag:  # the carrier's windows and flags, decided by the diagnoser
        from hexfdi.diagnosers.stream import decide_windows

        decisions = decide_windows(bundle, decisions["t"].to_numpy(np.float64), means,
                                   decisions["flag"].astype(str).to_numpy())
    if len(decisions) == 0:
        raise _no_decisions(cfg, t, packed)
    if t0:
        decisions["t"] = decisions["t"].to_numpy() + t0
    return decisions, means, meta, info


def run(cfg: Any) -> int:
    """The ``monitor`` stage (module docstring)."""
    from hexfdi.monitor import plausibility
    mc = cfg.monitor
    if not str(mc.input):
        raise ConfigError("monitor.input is empty: give a Parquet/CSV/ULog log or '-' for stdin")
    bundle, packed = load_model(str(mc.model), cfg)
    c = _contract(cfg, packed)
    lim = plausibility.limits(cfg)
    stride = float(cfg.features.stride)
    info: dict[str, Any] = {"model": str(mc.model), "provenance": dict(bundle.provenance),
                            "fs_model": packed.fs, "window_s": packed.window_s,
                            "stride_s": stride, "strain_unit": c.strain_factor,
                            "time_unit": c.time_unit, "channels": list(c.columns),
                            "resample": c.resample,
                            "limits": {"yield_strain": float(lim[plausibility.EPS_MAX]),
                                       "max_positive_strain": float(lim[plausibility.EPS_POS]),
                                       "spike_z": float(lim[plausibility.SPIKE_Z]),
                                       "stuck_variance": float(lim[plausibility.STUCK_VAR])}}
    if str(mc.input) == "-":
        ds = stream(cfg, bundle, sys.stdin, sys.stdout, lim)
        if not ds:
            raise ConfigError("monitor.input = '-': 0 decisions: the stream ended before one "
                              f"{packed.window_s:g} s window was complete")
        if not str(mc.output):
            return 0
        from hexfdi.monitor.streaming import OnlineMonitor, decisions_to_frame

        df = (decisions_to_frame(ds, tuple(int(k) for k in bundle.classes))
              if _is_diagnoser(bundle) else OnlineMonitor(bundle, stride=stride,
                                                          packed=packed).frame(ds))
        write_decisions(mc.output, df, {"id": "stdin"}, info)
        return 0
    decisions, means, meta, extra = decide_log(cfg, bundle, packed, lim)
    info.update(extra)
    flags = decisions["flag"].astype(str)
    info["n_decisions"] = int(len(decisions))
    info["withheld"] = {str(k): int(v) for k, v in flags[flags != ""].value_counts().items()}
    out = Path(str(mc.output)) if str(mc.output) else monitor_default_output(cfg)
    write_decisions(out, decisions, meta, info)
    if bool(mc.plot):
        plot_decisions(out.with_suffix(".png"), decisions, meta,
                       decisions["t"].to_numpy(), means)
    labels = decisions.loc[flags == "", "label"].value_counts().sort_index()
    n_held = int((flags != "").sum())
    why = ""
    if n_held:
        top = flags[flags != ""].value_counts().head(3)
        why = " — " + ", ".join(f"{k}: {v}" for k, v in top.items())
    print(f"hexfdi monitor: {len(decisions)} decisions ({n_held} withheld{why}; "
          f"classes {({int(k): int(v) for k, v in labels.items()})}) -> {out}")
    return 0

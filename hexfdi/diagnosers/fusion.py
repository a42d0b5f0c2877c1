"""Local + remote fusion (issue 14, variant 2), measured: does the paper's classifier do better on
the boom strains (local), on the IMU (remote), on both, or on the boom-tip accelerometers?

``python -m hexfdi.diagnosers.fusion [overrides]`` (default study ``default``) reads every train
and test record of the study, forms the disjoint 1 s windows of the training table
(hexfdi.features.record_windows, straddling windows dropped) for each feature set, trains the
paper's perceptron on each (``model.perceptron`` settings, balanced windows, 50:25:25 stratified
split, early stopping: exactly the train stage's recipe) and writes the share of correctly
classified test windows per health kind to ``<paths.reports>/diagnosers/fusion.csv`` and
``fusion.md``.

Feature sets (window means; ``tip_std`` adds window standard deviations):
- ``local``: ``strain_out_1..6`` (the paper);
- ``remote``: IMU specific force ``acc_x acc_y acc_z``, rates ``gyro_p gyro_q gyro_r`` and the
  attitude ``phi theta``;
- ``both``: local + remote;
- ``tip``: boom-tip vertical accelerations ``tip_acc_z_1..6``, window means and standard
  deviations (a mean acceleration carries little about a boom's static load, its vibration
  may).

Simplifications, stated: (1) the attitude is the simulator's truth (``phi``, ``theta``), not an
estimate with its own errors, so ``remote`` is if anything flattered; (2) the figure is per
disjoint window, not Table 4's decisions every 0.1 s with the monitor's checks: the monitor's
input contract and plausibility checks are strain-only, so these sets are not yet diagnosers
the stages can select (a ``model=<name>`` for them needs per-channel-kind checks first);
(3) one fit per set, no hyper-parameter (the paper's settings).
"""

from __future__ import annotations

import logging
import sys
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

log = logging.getLogger("hexfdi.diagnosers.fusion")
STRAIN = tuple(f"strain_out_{i}" for i in range(1, 7))
IMU = ("acc_x", "acc_y", "acc_z", "gyro_p", "gyro_q", "gyro_r", "phi", "theta")
TIP = tuple(f"tip_acc_z_{i}" for i in range(1, 7))
SETS: Mapping[str, tuple[tuple[str, ...], tuple[str, ...]]] = {  # (means of, stds of)
    "local": (STRAIN, ()),
    "remote": (IMU, ()),
    "both": (STRAIN + IMU, ()),
    "tip": (TIP, TIP),
}


def windows(df: pd.DataFrame, meta: Mapping[str, Any], window: float) -> pd.DataFrame:
    """Disjoint labelled windows of one record with the mean of every channel any set uses and
    the standard deviation (``std_<ch>``) of the tip channels."""
    from hexfdi.features import record_windows

    chans = tuple(dict.fromkeys(STRAIN + IMU + TIP))
    out = record_windows(df, meta, window=window, channels=chans)
    sq = df[list(TIP)].to_numpy(np.float64) ** 2
    d2 = pd.DataFrame(sq, columns=[f"sq_{c}" for c in TIP])
    d2["t"] = df["t"].to_numpy()
    w2 = record_windows(d2, meta, window=window, channels=tuple(f"sq_{c}" for c in TIP))
    for c in TIP:
        var = w2[f"mean_sq_{c}"].to_numpy() - out[f"mean_{c}"].to_numpy() ** 2
        out[f"std_{c}"] = np.sqrt(np.maximum(var, 0.0))
    return out


def columns(name: str) -> list[str]:
    means, stds = SETS[name]
    return [f"mean_{c}" for c in means] + [f"std_{c}" for c in stds]


def _fit_set(train: pd.DataFrame, cfg: Any, name: str, classes: Sequence[int]
             ) -> tuple[Any, int]:
    """The train stage's perceptron recipe on set ``name``'s columns: the training windows in
    record order, class-balanced with the grid seed, Table 2's split and training. Returns the
    fitted perceptron and the number of balanced windows."""
    from hexfdi.features import balance
    from hexfdi.models import perceptron as pmod

    cols = columns(name)
    tr = train.sort_values(["scenario_id", "t_end"], kind="stable").reset_index(drop=True)
    bal = tr[balance(tr["label"].to_numpy(), int(cfg.grid.seed))]
    X, y = bal[cols].to_numpy(np.float64), bal["label"].to_numpy(np.int64)
    res, _ = pmod.train_on_split(X, y, cfg.model.perceptron, classes, tuple(cols))
    return res, int(len(bal))


def fit_and_score(train: pd.DataFrame, test: pd.DataFrame, cfg: Any, name: str
                  ) -> dict[str, Any]:
    """Train the paper's perceptron on set ``name`` (train stage recipe) and score its window
    classification % on ``test`` per health kind (healthy, gust, fault) and overall."""
    from hexfdi import labels
    from hexfdi.models import perceptron as pmod

    cols = columns(name)
    res, _ = _fit_set(train, cfg, name, labels.from_config(cfg).classes)
    pred = pmod.predict_labels(res, test[cols].to_numpy(np.float64))
    ok = pred == test["label"].to_numpy(np.int64)
    kind = test["health"].astype(str).map(lambda h: "fault" if h.startswith("rotor") else h)
    row = {"set": name, "n_inputs": len(cols), "epochs": int(res.epochs),
           "cls_all": 100.0 * float(ok.mean())}
    for k in ("healthy", "gust", "fault"):
        m = (kind == k).to_numpy()
        row[f"cls_{k}"] = 100.0 * float(ok[m].mean()) if m.any() else float("nan")
    fa = (kind != "fault").to_numpy()
    row["false_alarm_pct"] = 100.0 * float((pred[fa] != 0).mean()) if fa.any() else float("nan")
    return row


def run(cfg: Any, sets: Sequence[str] = tuple(SETS)) -> pd.DataFrame:
    from hexfdi.atomic import atomic_path
    from hexfdi.io import read_record

    t0 = time.perf_counter()
    idx = pd.read_parquet(cfg.paths.index)
    idx = idx[idx["phase"].isin(["train", "test"])]
    parts: dict[str, list[pd.DataFrame]] = {"train": [], "test": []}
    for r in idx.to_dict("records"):
        df, meta = read_record(Path(cfg.paths.sim_dir) / f"{r['id']}.parquet",
                               columns=["t", *dict.fromkeys(STRAIN + IMU + TIP)])
        parts[str(r["phase"])].append(windows(df, meta, float(cfg.features.window)))
    train, test = (pd.concat(parts[k], ignore_index=True) for k in ("train", "test"))
    log.info("windows: %d train, %d test (%.0f s)", len(train), len(test),
             time.perf_counter() - t0)
    table = pd.DataFrame([fit_and_score(train, test, cfg, s) for s in sets])
    out = Path(cfg.paths.reports) / "diagnosers"
    out.mkdir(parents=True, exist_ok=True)
    with atomic_path(out / "fusion.csv") as tmp:
        Path(tmp).write_text(table.to_csv(index=False, float_format="%.6g"), encoding="utf-8")
    seconds = time.perf_counter() - t0
    lines = ["# Local vs remote signals (the paper's perceptron on each feature set)", "",
             f"`python -m hexfdi.diagnosers.fusion` on the `{cfg.study}` study ({len(train)} "
             f"training and {len(test)} test windows, disjoint 1 s, {seconds:.0f} s). Window "
             "classification % per health kind of the test records; simplifications in "
             "`hexfdi/diagnosers/fusion.py`.", "",
             "| set | inputs | all | healthy | gust | fault | false alarm % (healthy+gust) |",
             "|---|---|---|---|---|---|---|"]
    for r in table.to_dict("records"):
        lines.append(f"| {r['set']} | {r['n_inputs']} | {r['cls_all']:.2f} | "
                     f"{r['cls_healthy']:.2f} | {r['cls_gust']:.2f} | {r['cls_fault']:.2f} | "
                     f"{r['false_alarm_pct']:.2f} |")
    with atomic_path(out / "fusion.md") as tmp:
        Path(tmp).write_text("\n".join(lines) + "\n", encoding="utf-8")
    print("\n".join(lines))
    return table


def main(argv: Sequence[str] | None = None) -> int:
    from hexfdi.config import ConfigError, compose

    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    args = list(sys.argv[1:] if argv is None else argv)
    try:
        cfg = compose(["grid=table1", *args] if not any(a.startswith("grid=") for a in args)
                      else args)
        if not Path(cfg.paths.index).exists():
            raise ConfigError(f"paths.index = {str(cfg.paths.index)!r} does not exist (run the "
                              "study first)")
        run(cfg)
        return 0
    except ConfigError as e:
        print(f"hexfdi diagnosers.fusion: error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())


# ------------------------------------------------------------------------------------------
# fusion sets as rows of the diagnoser table (hexfdi.report.diagnosers)
# ------------------------------------------------------------------------------------------
#
# Each set becomes a diagnoser bundle (hexfdi.diagnosers.base.Composite): the paper's perceptron
# fitted on the set's window features (``classifier.inputs``), the argmax rule and the paper's
# strain regressions as quantifier (every row quantifies from x = (μ_ε − ε_k)/μ_ε: the fusion
# question is the classifier's inputs). It decides on the same 1 s / 0.1 s windows as every
# other row and is scored by the same metrics code (Table 4 columns, ECE, µs per decision).
# Why rows of the report and not ``model=<name>`` methods of the stages: the train stage's
# feature table holds the strain window means only (``features.channels``, hexfdi/config.py, not
# this package's) and the monitor's plausibility limits (hexfdi/monitor/plausibility.py) are one
# strain vector applied to every channel (an accelerometer's −9.8 m/s² is an out-of-range
# strain); a selectable fusion method needs per-channel-kind limits there first.
# Withheld windows: a window is withheld when the monitor's strain path withholds it (the same
# windows as every other row) or the extra channels' sample checks do (NaN, gap, dead channel;
# no plausibility limits on the non-strain channels: the simplification above).

ROWS = {f"fusion_{k}": k for k in SETS}
SQ_TIP = tuple(f"sq_{c}" for c in TIP)
ALL_CHANNELS = STRAIN + IMU + TIP + SQ_TIP


def set_channels(name: str) -> tuple[str, ...]:
    """The bundle channels of set ``name``: the strains (the quantifier's) first, then the
    set's other channels, then ``sq_<c>`` of the channels whose window std it reads."""
    means, stds = SETS[name]
    extra = [c for c in means if c not in STRAIN]
    return STRAIN + tuple(extra) + tuple(f"sq_{c}" for c in stds)


def set_inputs(name: str) -> list[str]:
    """The classifier inputs of set ``name`` (``classifier.inputs`` names)."""
    means, stds = SETS[name]
    return list(means) + [f"std_{c}" for c in stds]


def record_matrix(df: pd.DataFrame) -> np.ndarray:
    """(n, len(ALL_CHANNELS)) samples of a record: its channels, then the squared tip signals."""
    X = df[list(STRAIN + IMU + TIP)].to_numpy(np.float64)
    return np.hstack([X, X[:, len(STRAIN) + len(IMU):] ** 2])


def train_windows(cfg: Any, ids: Sequence[str]) -> pd.DataFrame:
    """Disjoint labelled training windows (means, tip stds) of the records ``ids``."""
    from hexfdi.io import read_record

    parts = []
    for sid in ids:
        df, meta = read_record(Path(cfg.paths.sim_dir) / f"{sid}.parquet",
                               columns=["t", *dict.fromkeys(STRAIN + IMU + TIP)])
        parts.append(windows(df, meta, float(cfg.features.window)))
    return pd.concat(parts, ignore_index=True)


def fit_row(name: str, train: pd.DataFrame, cfg: Any, ctx: Any, quantifier: Mapping[str, Any]
            ) -> dict[str, Any]:
    """The bundle document of row ``fusion_<name>``: the train stage's perceptron recipe (as
    ``fit_and_score``) on the set's features, the paper's quantifier."""
    import dataclasses

    from hexfdi.diagnosers.base import document

    res, n_windows = _fit_set(train, cfg, name, ctx.classes.classes)
    classifier = {"kind": "linear", "features": "raw", "mean": res.scaler.mean.tolist(),
                  "scale": res.scaler.scale.tolist(), "weight": res.weight.tolist(),
                  "bias": res.bias.tolist(), "inputs": set_inputs(name)}
    c = dataclasses.replace(ctx, channels=set_channels(name))
    return document(f"fusion_{name}", c, classifier, quantifier,
                    extra={"epochs": int(res.epochs), "train_windows": n_windows})


def test_streams(cfg: Any, strain_streams: Sequence[Any], fs: float, window_s: float,
                 stride_s: float) -> list[tuple[np.ndarray, np.ndarray, np.ndarray, dict]]:
    """(t_end, means over ALL_CHANNELS, flags, scenario) per test record, on the windows of
    ``strain_streams`` (the monitor stage's: their strain means and flags kept, the other
    channels' window means and sample flags added)."""
    from hexfdi.diagnosers.stream import carrier
    from hexfdi.io import read_record
    from hexfdi.monitor.batch import decide_record as batch_decide

    extra = ALL_CHANNELS[len(STRAIN):]  # windowed apart: the sample checks take <= 24 channels
    packed = carrier(extra, fs, window_s, stride_s)
    out = []
    for t_s, m_s, f_s, meta in strain_streams:
        df, _ = read_record(Path(cfg.paths.sim_dir) / f"{meta['id']}.parquet",
                            columns=["t", *dict.fromkeys(STRAIN + IMU + TIP)])
        dec, means = batch_decide(None, df["t"].to_numpy(np.float64),
                                  record_matrix(df)[:, len(STRAIN):], packed=packed,
                                  limits=np.empty(0), with_means=True)
        t_e = dec["t"].to_numpy(np.float64)
        if not np.array_equal(t_e, t_s):
            raise RuntimeError(f"fusion windows of {meta['id']!r} do not match the monitor's "
                               f"({t_e.size} vs {t_s.size} windows)")
        f_e = dec["flag"].astype(str).to_numpy()
        flags = np.where(f_s != "", f_s, f_e)
        out.append((t_e, np.hstack([np.asarray(m_s, dtype=np.float64),
                                    np.asarray(means, dtype=np.float64)]), flags, meta))
    return out


def select(streams: Sequence[Any], name: str) -> list[tuple[np.ndarray, np.ndarray, np.ndarray,
                                                             dict]]:
    """The streams of ``test_streams`` restricted to set ``name``'s bundle channels."""
    j = [ALL_CHANNELS.index(c) for c in set_channels(name)]
    return [(t, m[:, j], f, meta) for t, m, f, meta in streams]

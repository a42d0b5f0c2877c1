"""Detection logic and the Table 4 metrics of the online monitor (mission.md §5).

Public API (used by the report; every function is pure, inputs are never modified)::

    annotate(decisions, meta) -> DataFrame
        one row per decision row of ``decisions`` (the monitor decision columns) with the truth
        and the bookkeeping the metrics need: scenario_id, health, true_label, true_d, withheld,
        post_onset, after_detection, paper_kept, correct, quantified, in_interval,
        err_pct, ci_width_pct, false_alarm, detection_time
    detection_time(decisions, meta) -> float          s; NaN for a healthy/gust record or a
                                                      fault that was never detected
    scenario_metrics(decisions, meta) -> dict         one record's figures (keys below)
    summarize(annotated, by=()) -> DataFrame          pooled figures per group (keys below)
    evaluate(records, by=()) -> (per_scenario, summary)
        records: iterable of (decisions DataFrame, scenario metadata dict)

``decisions`` has the columns of architecture.md "Monitor decisions": t, label, p_healthy,
p_rotor1, p_rotor2, p_rotor6, d_hat, d_low, d_high, flag. ``meta`` is the ``hexfdi.scenario``
dict (id, health, rotor, degradation, onset, speed, weight, ...).

Definitions (mission.md §5, with the choices it leaves open):
- Withheld decisions (``flag`` not empty) are never scored; they are counted (``n_withheld``).
- Truth: a healthy or gust record is healthy throughout. In a fault record a decision whose
  window ends at or before the onset (t <= onset) is healthy, a later one is the fault class
  (the window then holds post-fault samples; hexfdi.features labels the same way).
- Detection time: time of the first scored decision at or after the onset (t >= onset) whose
  class is not healthy, minus the onset; a multiple of the stride. A fault never detected has
  detection_time NaN and detected False (it stays in every table as such).
- Classification share, strict: share of scored decisions whose class is the true class.
  Paper style: the same, leaving out a fault record's decisions with onset <= t < detection
  (the detection delay is scored by the detection time instead). A never-detected fault keeps
  every decision (its paper share is its strict share), so a miss cannot vanish from the table.
- Quantification set: fault-record decisions at or after detection that carry the true class.
  Quantification share: share of that set whose 95 % interval [d_low, d_high] holds the true d.
  Prediction error |d_hat - d| in % degradation: mean and standard deviation (ddof = 1, the
  sample std, as MATLAB's ``std``) over the set. Interval width d_high - d_low in %: mean and max
  over the set; the raw (unclipped) interval is used, as the monitor reports it.
- False alarms: share of scored decisions with healthy truth (every decision of a healthy or gust
  record, the pre-onset decisions of a fault record) whose class is not healthy.
- Pooled figures (``summarize``) pool decisions across the records of a group, as the paper
  ("averaged over all datasets and decision points"); detection times are averaged over the
  detected records of the group.

Keys of ``scenario_metrics`` (and of the rows of ``evaluate``'s per-scenario table)::

    scenario_id, health, rotor, degradation, n_decisions, n_withheld, detected,
    detection_time, classification_pct, classification_strict_pct, quantification_pct,
    err_mean_pct, err_std_pct, ci_width_mean_pct, ci_width_max_pct, false_alarm_pct,
    n_quantified

Columns of ``summarize`` (one row per group of ``by``, which are columns of ``annotate``'s output
or of the scenario metadata copied into it, e.g. ``health``, ``label``, ``gust_magnitude``)::

    by..., n_scenarios, n_decisions, n_withheld, n_detected, n_not_detected,
    detection_time_mean, detection_time_max, classification_pct, classification_strict_pct,
    quantification_pct, err_mean_pct, err_std_pct, ci_width_mean_pct, ci_width_max_pct,
    false_alarm_pct, n_quantified

Shares are in %, NaN when their denominator is empty; times in s.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import numpy as np
import pandas as pd

DECISION_COLUMNS = ("t", "label", "p_healthy", "p_rotor1", "p_rotor2", "p_rotor6",
                    "d_hat", "d_low", "d_high", "flag")
HEALTHY_KINDS = ("healthy", "gust")
_T_EPS = 1e-9  # s; decision times are k*stride in float: compare with the onset tolerantly
# scenario metadata copied into every annotated row so that the report can group by it
META_KEYS = ("phase", "health", "rotor", "degradation", "onset", "speed", "weight", "turbulence",
             "gust_magnitude")


def fault_rotor(meta: Mapping[str, Any]) -> int:
    """0 for a healthy or gust record, else the faulty rotor number (from ``rotor``/``health``)."""
    from hexfdi.labels import parse_health

    return parse_health(meta.get("health", ""), meta.get("rotor"), f"scenario {meta.get('id')!r}")


def _check(decisions: pd.DataFrame) -> None:
    missing = [c for c in DECISION_COLUMNS if c not in decisions.columns]
    if missing:
        raise ValueError(f"decisions: missing columns {missing}")


def _detection(t: np.ndarray, label: np.ndarray, scored: np.ndarray, onset: float) -> float:
    hit = np.flatnonzero(scored & (t >= onset - _T_EPS) & (label != 0))
    return float(t[hit[0]]) if hit.size else math.nan


def detection_time(decisions: pd.DataFrame, meta: Mapping[str, Any]) -> float:
    """First non-healthy scored decision at or after the onset, minus the onset (s); else NaN."""
    _check(decisions)
    if fault_rotor(meta) == 0:
        return math.nan
    onset = float(meta["onset"])
    t = decisions["t"].to_numpy(np.float64)
    label = decisions["label"].to_numpy(np.int64)
    scored = decisions["flag"].astype(str).to_numpy() == ""
    t_det = _detection(t, label, scored, onset)
    return round(t_det - onset, 9) if math.isfinite(t_det) else math.nan


def annotate(decisions: pd.DataFrame, meta: Mapping[str, Any]) -> pd.DataFrame:
    """Per-decision truth and scoring columns (module docstring); one row per decision."""
    _check(decisions)
    rotor = fault_rotor(meta)
    t = decisions["t"].to_numpy(np.float64)
    label = decisions["label"].to_numpy(np.int64)
    flag = decisions["flag"].astype(str).to_numpy()
    d_hat = decisions["d_hat"].to_numpy(np.float64)
    d_low = decisions["d_low"].to_numpy(np.float64)
    d_high = decisions["d_high"].to_numpy(np.float64)
    scored = flag == ""
    n = t.size
    if rotor == 0:
        onset = math.inf
        true_d = 0.0
    else:
        onset = float(meta["onset"])
        true_d = float(meta.get("degradation") or 0.0)
    post = t > onset + _T_EPS  # window holds post-fault samples (truth = fault class)
    true_label = np.where(post, rotor, 0).astype(np.int64)
    t_det = _detection(t, label, scored, onset) if rotor else math.nan
    detected = math.isfinite(t_det)
    after = (t >= t_det - _T_EPS) if detected else np.zeros(n, dtype=bool)
    if rotor and detected:
        skipped = (t >= onset - _T_EPS) & ~after
    else:
        skipped = np.zeros(n, dtype=bool)
    correct = scored & (label == true_label)
    quantified = correct & post & after
    with np.errstate(invalid="ignore"):
        in_interval = quantified & (d_low <= true_d) & (true_d <= d_high)
    err = np.where(quantified, np.abs(d_hat - true_d) * 100.0, np.nan)
    width = np.where(quantified, (d_high - d_low) * 100.0, np.nan)
    cols: dict[str, Any] = {
        "scenario_id": str(meta.get("id", "")),
        "t": t, "label": label, "flag": flag,
        "true_label": true_label,
        "true_d": np.where(post, true_d, 0.0),
        "withheld": ~scored,
        "post_onset": post,
        "after_detection": after,
        "paper_kept": scored & ~skipped,
        "correct": correct,
        "quantified": quantified,
        "in_interval": in_interval,
        "err_pct": err,
        "ci_width_pct": width,
        "false_alarm": scored & (true_label == 0) & (label != 0),
        "healthy_truth": scored & (true_label == 0),
        "detection_time": round(t_det - onset, 9) if detected else math.nan,
        "detected": detected if rotor else False,
        "fault_record": rotor != 0,
    }
    # one frame from all columns (a scalar column assigned after costs more than the scoring)
    cols.update({key: meta[key] for key in META_KEYS if key in meta})
    # the report groups by the scenario's own label ("modeled"/"unmodeled"); the decision's class
    # is already called ``label``, so the scenario's goes under ``group``
    cols["group"] = str(meta.get("label", "") or "")
    return pd.DataFrame(cols)


def _pct(num: float, den: float) -> float:
    return float(100.0 * num / den) if den else math.nan


def _figures(a: pd.DataFrame) -> dict[str, Any]:
    """Pooled figures of an annotated table (one or many records)."""
    scored = ~a["withheld"].to_numpy()
    paper = a["paper_kept"].to_numpy()
    correct = a["correct"].to_numpy()
    quant = a["quantified"].to_numpy()
    err = a["err_pct"].to_numpy(np.float64)[quant]
    width = a["ci_width_pct"].to_numpy(np.float64)[quant]
    healthy = a["healthy_truth"].to_numpy()
    return {
        "n_decisions": int(a.shape[0]),
        "n_withheld": int((~scored).sum()),
        "classification_pct": _pct((correct & paper).sum(), paper.sum()),
        "classification_strict_pct": _pct(correct.sum(), scored.sum()),
        "quantification_pct": _pct(a["in_interval"].to_numpy().sum(), quant.sum()),
        "err_mean_pct": float(err.mean()) if err.size else math.nan,
        "err_std_pct": float(err.std(ddof=1)) if err.size > 1 else math.nan,
        "ci_width_mean_pct": float(width.mean()) if width.size else math.nan,
        "ci_width_max_pct": float(width.max()) if width.size else math.nan,
        "false_alarm_pct": _pct(a["false_alarm"].to_numpy().sum(), healthy.sum()),
        "n_quantified": int(quant.sum()),
    }


def scenario_metrics(decisions: pd.DataFrame, meta: Mapping[str, Any]) -> dict[str, Any]:
    """One record's figures (keys in the module docstring)."""
    a = annotate(decisions, meta)
    rotor = fault_rotor(meta)
    out: dict[str, Any] = {
        "scenario_id": str(meta.get("id", "")),
        "health": str(meta.get("health", "")),
        "rotor": rotor,
        "degradation": float(meta.get("degradation") or 0.0) if rotor else 0.0,
    }
    dt = detection_time(decisions, meta)
    out["detected"] = bool(rotor and math.isfinite(dt))
    out["detection_time"] = dt
    out.update(_figures(a))
    return out


def summarize(annotated: pd.DataFrame, by: Sequence[str] = ()) -> pd.DataFrame:
    """Figures pooled over the decisions of each group of ``by`` (module docstring)."""
    by = list(by)
    missing = [c for c in by if c not in annotated.columns]
    if missing:
        raise ValueError(f"summarize: group columns {missing} are not in the annotated table")
    groups = annotated.groupby(by, sort=True, dropna=False) if by else [((), annotated)]
    rows = []
    for key, a in groups:
        key = key if isinstance(key, tuple) else (key,)
        per = a.groupby("scenario_id", sort=False).agg(
            fault=("fault_record", "first"), detected=("detected", "first"),
            dt=("detection_time", "first"))
        faults = per[per["fault"]]
        dts = faults["dt"].to_numpy(np.float64)
        dts = dts[np.isfinite(dts)]
        row = dict(zip(by, key, strict=True))
        row.update({
            "n_scenarios": int(per.shape[0]),
            "n_detected": int(faults["detected"].sum()),
            "n_not_detected": int((~faults["detected"].astype(bool)).sum()),
            "detection_time_mean": float(dts.mean()) if dts.size else math.nan,
            "detection_time_max": float(dts.max()) if dts.size else math.nan,
        })
        row.update(_figures(a))
        rows.append(row)
    cols = by + ["n_scenarios", "n_decisions", "n_withheld", "n_detected", "n_not_detected",
                 "detection_time_mean", "detection_time_max", "classification_pct",
                 "classification_strict_pct", "quantification_pct", "err_mean_pct",
                 "err_std_pct", "ci_width_mean_pct", "ci_width_max_pct", "false_alarm_pct",
                 "n_quantified"]
    return pd.DataFrame(rows, columns=cols)


def evaluate(records: Iterable[tuple[pd.DataFrame, Mapping[str, Any]]], by: Sequence[str] = ()
             ) -> tuple[pd.DataFrame, pd.DataFrame]:
    """(per-scenario table, pooled summary by ``by``) over many (decisions, meta) records."""
    per, parts = [], []
    for decisions, meta in records:
        per.append(scenario_metrics(decisions, meta))
        parts.append(annotate(decisions, meta))
    if not parts:
        raise ValueError("evaluate: no records given")
    return pd.DataFrame(per), summarize(pd.concat(parts, ignore_index=True), by)

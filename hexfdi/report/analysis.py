"""The report's analysis: pure functions on the study's frames (index, decisions, scores).

What lives here: the :class:`Study` (index, decisions and a record loader the stage supplies, so
nothing here opens a file), the index's derived columns (states, Table 4 set), the scoring of the
test scenarios, the scenario selection the figure catalogue uses (:func:`find`), the captions'
condition texts, the monitor traces behind the monitoring figures, and the README's honest
analysis (sets and scenarios that miss the paper, with the evidence). Figures are drawn through a
``save`` callback the stage passes in (:mod:`hexfdi.stages.report`), so this module neither
imports a writer nor knows where the report goes.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd

from hexfdi import labels
from hexfdi.config import ConfigError
from hexfdi.report import figures as fg
from hexfdi.report import table4 as t4
from hexfdi.report.rendering import FigureResult

GUST_TRAIN = 5.0 * math.sqrt(3.0)  # 8.66 m/s: 5(±i ±j ±k), mission.md §2
# The paper's gust vectors are the opposite of the air's velocity: its "10(−i)" gust (Fig. 11b,
# 15: less nose-down pitch, rotor 1 faster, rotor 4 slower) is what air moving along +x produces
# here, where sim.gust.direction is the direction the air moves (earth axes).
PAPER_I = (1, 0, 0)
REF_STATE = (5.5, 2.5)  # paper Fig. 11a text: "5.5 m/s and 2.5 kg"; Fig. 15 text: 5.5 m/s
MAX_DIAGNOSTICS = 6
MAX_LISTED = 25

# (figure, name) -> the report-relative files written (PNG first); supplied by the stage
Save = Callable[[Any, str], list[str]]


# --------------------------------------------------------------------------------------------
# the study
# --------------------------------------------------------------------------------------------


def gust_vector(x: Any) -> np.ndarray | None:
    """A gust direction from the index: list, array, or JSON/str '[a, b, c]'."""
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return None
    if isinstance(x, str):
        x = x.strip()
        if not x:
            return None
        x = json.loads(x.replace("(", "[").replace(")", "]"))
    v = np.asarray(x, dtype=np.float64).ravel()
    return v if v.size == 3 and np.any(v != 0) else None


def id_column(index: pd.DataFrame) -> str:
    for c in ("id", "scenario_id"):
        if c in index.columns:
            return c
    raise ConfigError(f"paths.index: the scenario index has no 'id' column "
                      f"(columns: {list(index.columns)})")


def prepare_index(index: pd.DataFrame, source: str) -> pd.DataFrame:
    """The index with an ``id`` column, defaults for optional columns, and the derived ``states``
    (modeled/unmodeled) and ``set`` (Table 4 set key) columns; ``source`` names it in errors."""
    idc = id_column(index)
    index = index.rename(columns={idc: "id"}) if idc != "id" else index.copy()
    index["id"] = index["id"].astype(str)
    for col, default in (("phase", "test"), ("turbulence", "severe"), ("label", ""),
                         ("rotor", 0), ("degradation", 0.0), ("gust_magnitude", 0.0)):
        if col not in index.columns:
            index[col] = default
    for col in ("health", "speed", "weight"):
        if col not in index.columns:
            raise ConfigError(f"paths.index = '{source}' lacks the column '{col}'")
    train = t4.train_states(index)
    index["states"] = [t4.states_of(r, train) for r in index.to_dict("records")]
    index["set"] = [t4.set_key(r, train) for r in index.to_dict("records")]
    return index


def scenario_meta(row: Mapping[str, Any], meta: Mapping[str, Any]) -> dict[str, Any]:
    """The metadata the scoring reads: the index row (without the derived columns) updated by
    the decisions file's own metadata."""
    return {**{k: row[k] for k in row if k not in ("states", "set")}, **meta}


@dataclass
class Study:
    """The index, the decisions of the test scenarios, and lazily loaded records.

    ``load_record(id)`` and ``has_record(id)`` are the stage's (they read the study folder);
    a record is loaded at most once."""

    index: pd.DataFrame  # one row per scenario, 'id' column, 'states' and 'set' added
    decisions: dict[str, pd.DataFrame]
    metas: dict[str, dict[str, Any]]
    load_record: Callable[[str], pd.DataFrame | None]
    has_record: Callable[[str], bool]
    missing_decisions: list[str] = field(default_factory=list)
    _records: dict[str, pd.DataFrame | None] = field(default_factory=dict)

    def record(self, sid: str) -> pd.DataFrame | None:
        if sid not in self._records:
            self._records[sid] = self.load_record(sid) if self.has_record(sid) else None
        return self._records[sid]

    def row(self, sid: str) -> dict[str, Any]:
        return self.index.loc[self.index["id"] == sid].iloc[0].to_dict()


def score_all(study: Study) -> t4.Scored:
    """Scores of every test scenario that has decisions (hexfdi.monitor.metrics); training and
    figure-only scenarios are never scored."""
    records = [(study.decisions[r["id"]], study.metas[r["id"]], r["set"])
               for r in study.index.to_dict("records")
               if r["phase"] == "test" and r["id"] in study.decisions]
    return t4.score(records)


# --------------------------------------------------------------------------------------------
# scenario selection for the figures
# --------------------------------------------------------------------------------------------


def parallel(a: np.ndarray | None, b: Sequence[float]) -> bool:
    if a is None:
        return False
    b = np.asarray(b, dtype=np.float64)
    return float(a @ b) / (np.linalg.norm(a) * np.linalg.norm(b)) > 1 - 1e-6


def find(study: Study, *, health: str, turbulence: str | None = None,
         degradation: float | None = None, gust_magnitude: float | None = None,
         directions: Sequence[Sequence[float]] | None = None, states: str | None = None,
         state: tuple[float, float] = REF_STATE, phases: Sequence[str] = ("test", "train"),
         need_decisions: bool = False, need_record: bool = True,
         exclude: Sequence[str] = (), phase_first: bool = True) -> dict[str, Any] | None:
    """The scenario that best matches a figure's conditions, or None.

    Categorical conditions must hold exactly (degradation within 1e-6, gust magnitude within
    0.05 m/s, direction parallel); among the candidates the earliest listed phase, direction and
    then the flight state nearest to ``state`` (speed m/s, weight kg) wins (``phase_first=False``:
    the nearest state first); ties by id.
    """
    ix = study.index
    sel = (ix["health"] == health) & ix["phase"].isin(list(phases)) & ~ix["id"].isin(exclude)
    if turbulence is not None:
        sel &= ix["turbulence"] == turbulence
    if degradation is not None:
        sel &= (ix["degradation"].astype(float) - degradation).abs() < 1e-6
    if gust_magnitude is not None:
        sel &= (ix["gust_magnitude"].astype(float) - gust_magnitude).abs() < 0.05
    if states is not None:
        sel &= ix["states"] == states
    cand = ix[sel]
    best, best_key = None, None
    for r in cand.to_dict("records"):
        if need_decisions and r["id"] not in study.decisions:
            continue
        if need_record and not study.has_record(r["id"]):
            continue
        rank_dir = 0
        if directions is not None:
            v = gust_vector(r.get("gust_direction"))
            hits = [i for i, d in enumerate(directions) if parallel(v, d)]
            if not hits:
                continue
            rank_dir = hits[0]
        dist = math.hypot(float(r["speed"]) - state[0], float(r["weight"]) - state[1])
        ph = list(phases).index(r["phase"])
        key = ((ph, rank_dir, round(dist, 9)) if phase_first else (round(dist, 9), ph, rank_dir),
               r["id"])
        if best_key is None or key < best_key:
            best, best_key = r, key
    return best


# --------------------------------------------------------------------------------------------
# texts and events of a scenario (captions, tables)
# --------------------------------------------------------------------------------------------


def state_text(r: Mapping[str, Any]) -> str:
    return f"{float(r['speed']):g} m/s, {float(r['weight']):g} kg"


def gust_text(r: Mapping[str, Any]) -> str:
    v = gust_vector(r.get("gust_direction"))
    mag = float(r.get("gust_magnitude") or 0.0)
    if v is None:
        return f"{mag:g} m/s gust"
    u = v / np.linalg.norm(v)
    comps = " ".join(f"{c:+.2g}{a}" for c, a in zip(u, "ijk", strict=True) if abs(c) > 1e-9)
    return f"{mag:.3g} m/s gust along ({comps})"


def conditions(r: Mapping[str, Any]) -> str:
    parts = [f"`{r['id']}` ({r['phase']})", state_text(r), f"{r['states']} states"]
    if r["health"] == "gust":
        parts.append(gust_text(r))
    elif str(r["health"]).startswith("rotor"):
        parts.append(f"{r['health']} d = {float(r['degradation']) * 100:g} %")
    parts.append(f"{r['turbulence']} turbulence")
    return ", ".join(parts)


def gust_events(r: Mapping[str, Any], meta: Mapping[str, Any] | None = None) -> tuple[float, ...]:
    """Gust start and end (s): 1-cosine from 2 s, 2 s rise, 2 s hold, 2 s fall (mission.md §1)."""
    if r["health"] != "gust":
        return ()
    cfg = (meta or {}).get("gust") if isinstance((meta or {}).get("gust"), Mapping) else None
    start = float(cfg.get("start", 2.0)) if cfg else 2.0
    length = sum(float(cfg.get(k, 2.0)) for k in ("rise", "hold", "fall")) if cfg else 6.0
    return (start, start + length)


def onset_of(r: Mapping[str, Any], meta: Mapping[str, Any] | None) -> float | None:
    if not str(r["health"]).startswith("rotor"):
        return None
    for src in (meta or {}, r):
        v = src.get("onset")
        if v is not None and not (isinstance(v, float) and math.isnan(v)):
            return float(v)
    return 2.0  # mission.md §1: faults begin at t = 2 s


# --------------------------------------------------------------------------------------------
# monitor traces (window means + decisions of one scenario)
# --------------------------------------------------------------------------------------------


def window_means(record: pd.DataFrame, window: float, stride: float) -> pd.DataFrame:
    """Trailing window means of the 6 strains at the monitor's decision times (features)."""
    from hexfdi.features import infer_fs, window_features

    t = record["t"].to_numpy(np.float64)
    cols = [c for c in record.columns if str(c).startswith("strain_out_")]  # every boom
    w = window_features(t, record[cols].to_numpy(np.float64), window, stride, infer_fs(t))
    out = pd.DataFrame(w.mean, columns=cols)
    out.insert(0, "t", w.t_end)
    return out


def monitor_trace(study: Study, r: Mapping[str, Any], window: float, stride: float,
                  score: t4.ScenarioScore | None, title: str) -> fg.MonitorTrace | None:
    rec = study.record(r["id"])
    dec = study.decisions.get(r["id"])
    if rec is None or dec is None:
        return None
    meta = study.metas.get(r["id"], {})
    onset = onset_of(r, meta)
    det = None
    if score is not None and score.detected and onset is not None:
        det = onset + score.detection_time
    return fg.MonitorTrace(window_means(rec, window, stride), dec, title, onset=onset,
                          true_d=float(r["degradation"]) if onset is not None else None,
                          detection=det, events=gust_events(r, meta))


def confusion_classes(annotated: pd.DataFrame) -> list[int]:
    """The paper's classes and every other class the decisions hold, true or decided (a study
    with every rotor a class, another vehicle), in label order."""
    if annotated.empty:
        return list(fg.CLASSES)
    return sorted({*fg.CLASSES, *(int(v) for v in annotated["true_label"].unique()),
                   *(int(v) for v in annotated["label"].unique() if int(v) >= 0)})


def confusion_counts(annotated: pd.DataFrame) -> tuple[np.ndarray, int]:
    """Counts[true, decided] over ``confusion_classes`` and the number of withheld decisions."""
    classes = confusion_classes(annotated)
    counts = np.zeros((len(classes), len(classes)), dtype=np.int64)
    if annotated.empty:
        return counts, 0
    scored = annotated[~annotated["withheld"].astype(bool)]
    pairs = scored.groupby(["true_label", "label"]).size()
    for (tk, dk), n in pairs.items():
        if int(tk) in classes and int(dk) in classes:
            counts[classes.index(int(tk)), classes.index(int(dk))] += int(n)
    return counts, int(annotated["withheld"].astype(bool).sum())


# --------------------------------------------------------------------------------------------
# honest analysis
# --------------------------------------------------------------------------------------------

_WORSE_IF_LOWER = ("classification", "quantification")


def set_misses(table: pd.DataFrame) -> list[str]:
    """One line per set metric that is worse than the paper's value."""
    lines = []
    for _, r in table.iterrows():
        for m in t4.COMPARED:
            p, ours = r[f"paper_{m}"], r[m]
            if not (np.isfinite(p) and np.isfinite(ours)):
                continue
            worse = ours < p - 1e-9 if m in _WORSE_IF_LOWER else ours > p + 1e-9
            if worse:
                lines.append(f"- **{r['title']}** — {t4.LABELS[m]}: {ours:.3g} vs paper "
                             f"{p:.3g} ({ours - p:+.3g})")
        if r["n_undetected"]:
            lines.append(f"- **{r['title']}** — {int(r['n_undetected'])} of "
                         f"{int(r['n_scenarios'])} faults never detected")
    return lines


def scenario_misses(scores: Sequence[t4.ScenarioScore]
                    ) -> list[tuple[float, t4.ScenarioScore, str]]:
    """(severity, score, reasons) of every scenario that misses a target, worst first."""
    out = []
    for s in scores:
        ref = t4.PAPER_TABLE4.get(s.set_key, {})
        target = ref.get("classification", 100.0)
        reasons, sev = [], 0.0
        if s.detected is False:
            reasons.append("never detected")
            sev += 1000.0
        if s.detected and s.detection_time > fg.DETECTION_LIMIT_S + 1e-9:
            reasons.append(f"detection {s.detection_time:.1f} s > 0.3 s")
            sev += 100.0 * s.detection_time
        c = s.classification
        if math.isfinite(c) and c < target - 1e-9:
            reasons.append(f"classification {c:.1f} % < {target:g} %")
            sev += target - c
        if math.isfinite(s.err_mean) and s.err_mean > t4.PAPER_OVERALL["err_mean"]:
            reasons.append(f"mean error {s.err_mean:.2f} > 4.7 % deg.")
            sev += (s.err_mean - t4.PAPER_OVERALL["err_mean"]) / 10
        q, qt = s.quantification, ref.get("quantification", math.nan)
        if math.isfinite(q) and math.isfinite(qt) and q < qt - 1e-9:
            reasons.append(f"quantification {q:.1f} % < {qt:g} %")
            sev += (qt - q) / 10
        if reasons:
            out.append((sev, s, "; ".join(reasons)))
    out.sort(key=lambda x: (-x[0], x[1].id))
    return out


def why(study: Study, scored: t4.Scored, s: t4.ScenarioScore, window: float = 1.0) -> str:
    """The evidence behind a miss: wrong decisions, the class they chose and its probability,
    when they happened, and the bias of d̂."""
    a = scored.decisions_of(s.id)
    meta = study.metas[s.id]
    row = study.row(s.id)
    wrong = ~a["withheld"].astype(bool) & ~a["correct"].astype(bool)
    parts = []
    if wrong.any():
        w = a[wrong]
        t = w["t"].to_numpy(np.float64)
        chosen = w["label"].astype(int).value_counts()
        k = int(chosen.index[0])
        pcol = labels.prob_column(k)
        p = float(w.loc[w["label"] == k, pcol].mean()) if pcol in w.columns else math.nan
        span = f"at {t[0]:.1f} s" if t.size == 1 else f"in {t.min():.1f}–{t.max():.1f} s"
        parts.append(f"{int(wrong.sum())} wrong decision{'s' if t.size > 1 else ''} {span}, "
                     f"{'mostly ' if len(chosen) > 1 else ''}'{labels.class_name(k)}' "
                     f"({int(chosen.iloc[0])}, mean P = {p:.2f})")
        onset = onset_of(row, meta)
        ev = gust_events(row, meta)
        if ev:
            inside = ((t >= ev[0]) & (t <= ev[1] + window)).sum()  # window means lag the gust
            parts.append(f"{int(inside)} of them during the gust or the window after it")
        elif onset is not None:
            pre = int((t <= onset + 1e-9).sum())
            trans = int(((t > onset + 1e-9) & (t <= onset + window + 1e-9)).sum())
            parts.append(f"{pre} before the onset (false alarms), {trans} in the first window "
                         f"after it (transient), {int(t.size) - pre - trans} later")
    q = a[a["quantified"].astype(bool)]
    if len(q) and "d_hat" in q.columns:
        dh = float(q["d_hat"].mean())
        parts.append(f"mean d̂ = {dh * 100:.1f} % vs d = {s.degradation * 100:g} % "
                     f"(bias {(dh - s.degradation) * 100:+.1f} %)")
    if s.n_withheld:
        parts.append(f"{s.n_withheld} withheld")
    return "; ".join(parts) if parts else "—"


def miss_summary(misses: Sequence[tuple[float, t4.ScenarioScore, str]]) -> list[str]:
    """Counts of the misses by kind, and the undetected / slow faults by rotor and degradation."""
    if not misses:
        return []
    names = {"never": "never detected", "detection": "detection > 0.3 s",
             "classification": "classification below target", "mean": "mean error > 4.7 %",
             "quantification": "quantification below target"}
    kinds: dict[str, int] = {}
    for _, _, reasons in misses:
        for r in reasons.split("; "):
            k = names.get(r.split(" ")[0], r)
            kinds[k] = kinds.get(k, 0) + 1
    out = ["Misses by kind: " + ", ".join(f"{k} {n}" for k, n in sorted(kinds.items())) + "."]
    for label, pick in (("Never detected", lambda s: s.detected is False),
                        ("Detected after more than 0.3 s", lambda s: bool(s.detected) and
                         s.detection_time > fg.DETECTION_LIMIT_S + 1e-9)):
        cells: dict[tuple[int, float], int] = {}
        for _, s, _ in misses:
            if pick(s):
                cells[(s.rotor, s.degradation)] = cells.get((s.rotor, s.degradation), 0) + 1
        if cells:
            out.append(f"{label} (rotor, d: scenarios): " + ", ".join(
                f"rotor {r} d = {d * 100:g} %: {n}" for (r, d), n in sorted(cells.items())) + ".")
    return [*out, ""]


def analysis(study: Study, table: pd.DataFrame, scored: t4.Scored, save: Save,
             window: float, stride: float, lost: Sequence[tuple[str, str]] = ()
             ) -> tuple[str, list[FigureResult]]:
    """The README's honest-analysis section and its diagnostic figures (drawn via ``save``);
    ``lost``: (id, message) of the scenarios whose vehicle was lost (record metadata)."""
    lines = ["## Honest analysis: where this study misses the paper", ""]
    if lost:
        lines += ["### Lost vehicles", "",
                  f"{len(lost)} scenario(s) left controlled flight; their records end at the loss "
                  "(sim.on_divergence = truncate) and are scored on what was recorded:", ""]
        lines += [f"- `{sid}`: {msg}" for sid, msg in lost] + [""]
    sm = set_misses(table)
    lines += ["### Sets", ""] + (sm or ["- no set is worse than the paper on any reported "
                                        "metric"]) + [""]
    scores = scored.scenarios
    misses = scenario_misses(scores)
    by_id = {s.id: s for s in scores}
    diag: list[FigureResult] = []
    lines += ["### Scenarios", ""] + miss_summary(misses)
    if not misses:
        lines += ["- every scenario meets its set's targets", ""]
        return "\n".join(lines) + "\n", diag
    lines += [f"{len(misses)} of {len(scores)} test scenarios miss a target "
              f"(worst first{', first ' + str(MAX_LISTED) if len(misses) > MAX_LISTED else ''}).",
              "", "| scenario | set | conditions | misses | evidence | diagnostic |",
              "|---|---|---|---|---|---|"]
    for i, (_, s, reasons) in enumerate(misses[:MAX_LISTED]):
        r = study.row(s.id)
        link = ""
        if i < MAX_DIAGNOSTICS:
            tr = monitor_trace(study, r, window, stride, by_id.get(s.id),
                               f"{s.id}: {reasons}")
            if tr is not None:
                name = f"diag_{s.id}"
                files = save(fg.fig_diagnostic(tr), name)
                diag.append(FigureResult(name, f"Diagnostic {s.id}",
                                         f"Why {s.id} misses ({reasons}): window-mean strains, "
                                         f"class probabilities and decisions. "
                                         f"{conditions(r)}.", files))
                link = f"[{name}]({files[0]})"
        lines.append(f"| `{s.id}` | {t4.set_title(s.set_key)} | {state_text(r)}, "
                     f"d = {s.degradation * 100:g} % | {reasons} | {why(study, scored, s, window)} "
                     f"| {link} |")
    return "\n".join(lines) + "\n", diag

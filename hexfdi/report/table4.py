"""Table 4 of the paper from the monitor decisions of a study: sets, pooling, references, output.

The per-scenario numbers come from :mod:`hexfdi.monitor.metrics` (the §5 definitions live there
and only there); this module groups test scenarios into the paper's sets, pools them, puts the
paper's values beside ours with the differences (ours − paper), and renders Markdown and CSV.

Pooling is :func:`hexfdi.monitor.metrics.summarize` over the decisions of a set (paper §IV.B:
"averaged over all datasets and decision points"): shares are Σ correct / Σ counted over the set,
|d̂ − d| and interval widths pool the individual decisions, detection time is averaged over the
detected scenarios and undetected faults are counted in their own column, never dropped. The
overall line pools every fault scenario of the study.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
import pandas as pd

PCT = 100.0

# Paper Table 4 (a) and (b) (Dutta et al., SciTech 2022, paper 2022-2083).
# Columns: classification %, quantification %, mean |d̂ − d| (% deg.), std (% deg.), mean detection s
PAPER_TABLE4: dict[str, dict[str, float]] = {
    "healthy/unmodeled/severe": {"classification": 100.0},
    "healthy/modeled/light": {"classification": 100.0},
    "gust5/unmodeled": {"classification": 99.3},
    "gust10/unmodeled": {"classification": 99.6},
    "rotor1/modeled": {"classification": 100.0, "quantification": 99.1, "err_mean": 4.34,
                       "err_std": 2.39, "det_mean": 0.280},
    "rotor2/modeled": {"classification": 100.0, "quantification": 99.1, "err_mean": 5.14,
                       "err_std": 3.45, "det_mean": 0.198},
    "rotor6/modeled": {"classification": 99.9, "quantification": 99.3, "err_mean": 4.18,
                       "err_std": 4.29, "det_mean": 0.236},
    "rotor1/unmodeled": {"classification": 100.0, "quantification": 99.1, "err_mean": 4.58,
                         "err_std": 2.55, "det_mean": 0.237},
    "rotor2/unmodeled": {"classification": 100.0, "quantification": 99.2, "err_mean": 5.50,
                         "err_std": 2.97, "det_mean": 0.152},
    "rotor6/unmodeled": {"classification": 99.9, "quantification": 99.2, "err_mean": 4.34,
                         "err_std": 3.83, "det_mean": 0.190},
}
# Paper §IV.B text under Table 4 (mission.md §5 "Overall"): all fault sets together.
PAPER_OVERALL: dict[str, float] = {"err_mean": 4.7, "err_std": 3.2, "ci_mean": 18.0,
                                   "ci_max": 28.0, "det_max": 0.3}
OVERALL_KEY = "overall/faults"

# Table 1 training flight states (mission.md §2), used only when the index has no train rows and
# no modeled/unmodeled label to say which test states were seen in training.
MODELED_SPEEDS = (4.0, 5.0, 6.0, 7.0, 8.0)
MODELED_WEIGHTS = (2.0, 3.0, 4.0)

METRIC_COLUMNS = ("classification", "classification_strict", "quantification", "err_mean",
                  "err_std", "det_mean", "det_max", "ci_mean", "ci_max")
COUNT_COLUMNS = ("n_scenarios", "n_decisions", "n_withheld", "n_detected", "n_undetected",
                 "n_quantified", "false_alarm_pct")
PROB_COLUMNS = ("p_healthy", "p_rotor1", "p_rotor2", "p_rotor6")
COMPARED = ("classification", "quantification", "err_mean", "err_std", "det_mean", "det_max",
            "ci_mean", "ci_max")
LABELS = {
    "classification": "classification % (paper style)",
    "classification_strict": "classification % (strict)",
    "quantification": "quantification %",
    "err_mean": "mean |d̂−d| (% deg.)",
    "err_std": "std |d̂−d| (% deg.)",
    "det_mean": "mean detection (s)",
    "det_max": "max detection (s)",
    "ci_mean": "mean CI width (% deg.)",
    "ci_max": "max CI width (% deg.)",
}


@dataclass(frozen=True)
class ScenarioScore:
    """One test scenario's §5 figures (from :func:`hexfdi.monitor.metrics.scenario_metrics`)."""

    id: str
    set_key: str
    rotor: int  # 0 for healthy and gust records
    degradation: float  # fraction
    speed: float
    weight: float
    n_decisions: int
    n_withheld: int
    detected: bool | None  # None for healthy and gust records
    detection_time: float  # s; NaN when undetected or healthy
    classification: float  # %, paper style
    classification_strict: float  # %
    quantification: float  # %
    err_mean: float  # % degradation
    err_std: float
    ci_mean: float
    ci_max: float
    false_alarm_pct: float
    n_quantified: int


@dataclass
class Scored:
    """Scores of a study: per-decision annotations (metrics.annotate + 'set' + the decision
    columns d_hat d_low d_high p_*) and per-scenario figures."""

    annotated: pd.DataFrame
    scenarios: list[ScenarioScore]

    def decisions_of(self, sid: str) -> pd.DataFrame:
        return self.annotated[self.annotated["scenario_id"] == sid]


def score(records: Iterable[tuple[pd.DataFrame, Mapping[str, Any], str]]) -> Scored:
    """Annotate and score (decisions, scenario meta, set key) triples with hexfdi.monitor.metrics.

    The metadata must carry id, health, rotor, degradation, onset (fault records), speed, weight.
    """
    from hexfdi.monitor import metrics

    parts, scenarios = [], []
    for decisions, meta, key in records:
        a = metrics.annotate(decisions, meta)
        a["set"] = key
        probs = [c for c in decisions.columns if str(c).startswith("p_")]  # hexfdi.labels
        for c in ("d_hat", "d_low", "d_high", *probs):
            if c in decisions.columns:
                a[c] = decisions[c].to_numpy(np.float64)
        parts.append(a)
        m = metrics.scenario_metrics(decisions, meta)
        rotor = int(m["rotor"])
        scenarios.append(ScenarioScore(
            id=str(m["scenario_id"]), set_key=key, rotor=rotor,
            degradation=float(m["degradation"]), speed=float(meta.get("speed", math.nan)),
            weight=float(meta.get("weight", math.nan)), n_decisions=int(m["n_decisions"]),
            n_withheld=int(m["n_withheld"]), detected=bool(m["detected"]) if rotor else None,
            detection_time=float(m["detection_time"]),
            classification=float(m["classification_pct"]),
            classification_strict=float(m["classification_strict_pct"]),
            quantification=float(m["quantification_pct"]), err_mean=float(m["err_mean_pct"]),
            err_std=float(m["err_std_pct"]), ci_mean=float(m["ci_width_mean_pct"]),
            ci_max=float(m["ci_width_max_pct"]), false_alarm_pct=float(m["false_alarm_pct"]),
            n_quantified=int(m["n_quantified"])))
    annotated = pd.concat(parts, ignore_index=True) if parts else pd.DataFrame()
    return Scored(annotated, scenarios)


# --------------------------------------------------------------------------------------------
# sets
# --------------------------------------------------------------------------------------------


def _is_modeled_state(speed: float, weight: float, train_states: set[tuple[float, float]]) -> bool:
    key = (round(float(speed), 6), round(float(weight), 6))
    if train_states:
        return key in train_states
    return key[0] in MODELED_SPEEDS and key[1] in MODELED_WEIGHTS


def train_states(index: pd.DataFrame) -> set[tuple[float, float]]:
    """Flight states (speed, weight) flown by the study's training scenarios."""
    if "phase" not in index.columns:
        return set()
    tr = index[index["phase"] == "train"]
    return {(round(float(s), 6), round(float(w), 6)) for s, w in zip(tr["speed"], tr["weight"],
                                                                      strict=True)}


def states_of(row: Mapping[str, Any], train: set[tuple[float, float]]) -> str:
    """'modeled' / 'unmodeled' flight states: the grid label when given, else from the states."""
    label = str(row.get("label") or "").strip()
    if label in ("modeled", "unmodeled"):
        return label
    return "modeled" if _is_modeled_state(row["speed"], row["weight"], train) else "unmodeled"


def set_key(row: Mapping[str, Any], train: set[tuple[float, float]] = frozenset()) -> str:
    """The Table 4 set of one scenario, e.g. 'rotor2/unmodeled' or 'healthy/modeled/light'.

    Sets outside the paper's (other turbulence levels, gust sizes) get keys of the same form and
    are reported without reference values.
    """
    health = str(row["health"])
    states = states_of(row, train)
    turb = str(row.get("turbulence") or "severe")
    if health == "healthy":
        return f"healthy/{states}/{turb}"
    suffix = "" if turb == "severe" else f"/{turb}"  # gusts and faults fly in severe turbulence
    if health == "gust":
        return f"gust{float(row['gust_magnitude']):g}/{states}{suffix}"
    from hexfdi.labels import health_string, parse_health

    k = parse_health(health, where=f"scenario {row.get('id')!r}")
    return f"{health_string(k)}/{states}{suffix}"


def set_table(key: str) -> str:
    return "4b" if key.startswith("rotor") or key == OVERALL_KEY else "4a"


def set_title(key: str) -> str:
    """Human name of a set key, worded like the paper's table."""
    if key == OVERALL_KEY:
        return "all fault sets"
    parts = key.split("/")
    head, states = parts[0], parts[1]
    extra = f", {parts[2]} turbulence" if len(parts) > 2 else ""
    if head == "healthy":
        return f"healthy, {states} states{extra}"
    if head.startswith("gust"):
        return f"gust {head[4:]} m/s, {states} states{extra}"
    return f"rotor {head[5:]} faults, {states} states{extra}"


def _order(key: str) -> tuple:
    """Paper row order (healthy, gusts, faults by states and rotor); other sets after theirs."""
    head = key.split("/")[0]
    rank = 0 if head == "healthy" else 1 if head.startswith("gust") else 2
    if key == OVERALL_KEY:
        return (3, 0, 0.0, key)
    paper = list(PAPER_TABLE4)
    pos = paper.index(key) if key in paper else len(paper)
    num = float("".join(c for c in head if c.isdigit() or c == ".") or 0)
    states = 0 if "/modeled" in key else 1
    return (rank, pos, (states, num), key)


# --------------------------------------------------------------------------------------------
# pooling
# --------------------------------------------------------------------------------------------


# metrics.summarize column -> Table 4 column
_SUMMARY = {
    "n_scenarios": "n_scenarios", "n_decisions": "n_decisions", "n_withheld": "n_withheld",
    "n_detected": "n_detected", "n_not_detected": "n_undetected",
    "false_alarm_pct": "false_alarm_pct", "n_quantified": "n_quantified",
    "classification_pct": "classification",
    "classification_strict_pct": "classification_strict",
    "quantification_pct": "quantification", "err_mean_pct": "err_mean",
    "err_std_pct": "err_std", "detection_time_mean": "det_mean",
    "detection_time_max": "det_max", "ci_width_mean_pct": "ci_mean",
    "ci_width_max_pct": "ci_max",
}


def aggregate(scored: Scored) -> pd.DataFrame:
    """One row per set (and the overall fault line): counts, metrics, paper values, differences.

    Pooling is :func:`hexfdi.monitor.metrics.summarize` over the set's decisions. Columns: table,
    set, title, COUNT_COLUMNS, METRIC_COLUMNS, paper_<m> and diff_<m> for m in COMPARED
    (diff = ours − paper; NaN where the paper gives no value).
    """
    from hexfdi.monitor import metrics

    cols = (["table", "set", "title", *COUNT_COLUMNS, *METRIC_COLUMNS]
            + [f"paper_{m}" for m in COMPARED] + [f"diff_{m}" for m in COMPARED])
    a = scored.annotated
    if a.empty:
        return pd.DataFrame(columns=cols)
    per_set = metrics.summarize(a, by=["set"]).rename(columns=_SUMMARY)
    faults = a[a["fault_record"].astype(bool)]
    if not faults.empty:
        overall = metrics.summarize(faults).rename(columns=_SUMMARY)
        overall.insert(0, "set", OVERALL_KEY)
        per_set = pd.concat([per_set, overall], ignore_index=True)
    rows = []
    for r in per_set.to_dict("records"):
        key = str(r["set"])
        row: dict[str, Any] = {"table": set_table(key), "set": key, "title": set_title(key),
                               **{c: r[c] for c in (*COUNT_COLUMNS, *METRIC_COLUMNS)}}
        ref = PAPER_OVERALL if key == OVERALL_KEY else PAPER_TABLE4.get(key, {})
        for m in COMPARED:
            p = ref.get(m, math.nan)
            ours = float(row[m])
            row[f"paper_{m}"] = p
            row[f"diff_{m}"] = ours - p if math.isfinite(p) and math.isfinite(ours) else math.nan
        rows.append(row)
    rows.sort(key=lambda r: _order(r["set"]))
    return pd.DataFrame(rows, columns=cols)


def scenario_table(scored: Scored) -> pd.DataFrame:
    """One row per scenario with its own figures (the analysis section and scenarios.csv)."""
    return pd.DataFrame([asdict(s) for s in scored.scenarios])


# --------------------------------------------------------------------------------------------
# rendering
# --------------------------------------------------------------------------------------------


def _fmt(x: Any, digits: int) -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return ""
    if isinstance(x, (int, np.integer)):
        return str(int(x))
    return f"{float(x):.{digits}f}"


_DIGITS = {"classification": 1, "classification_strict": 1, "quantification": 1, "err_mean": 2,
           "err_std": 2, "det_mean": 3, "det_max": 1, "ci_mean": 1, "ci_max": 1}


def _cell(row: Mapping[str, Any], m: str) -> str:
    """'ours (paper, Δ)' when the paper has the value, else 'ours'."""
    d = _DIGITS[m]
    ours = _fmt(row[m], d)
    p = row.get(f"paper_{m}", math.nan)
    if m in COMPARED and isinstance(p, float) and math.isfinite(p):
        diff = row[f"diff_{m}"]
        delta = f"{diff:+.{d}f}" if math.isfinite(diff) else "n/a"
        return f"{ours or '—'} ({_fmt(p, d)}, {delta})"
    return ours


def _md(text: str) -> str:
    return str(text).replace("|", "\\|")  # a bare pipe would end a Markdown table cell


def to_markdown(table: pd.DataFrame) -> str:
    """Table 4a and 4b as Markdown; each cell reads 'ours (paper, ours − paper)'."""
    out = ["## Table 4a — healthy aircraft under turbulence and gusts", "",
           "Cells: ours (paper, ours − paper). Classification % pools every decision of the set.",
           ""]
    a = table[table["table"] == "4a"]
    hdr = ["set", "scenarios", "decisions", "withheld", LABELS["classification"],
           "false alarms %"]
    out += ["| " + " | ".join(hdr) + " |", "|" + "---|" * len(hdr)]
    for _, r in a.iterrows():
        out.append("| " + " | ".join([r["title"], _fmt(r["n_scenarios"], 0),
                                      _fmt(r["n_decisions"], 0), _fmt(r["n_withheld"], 0),
                                      _cell(r, "classification"),
                                      _fmt(r["false_alarm_pct"], 2)]) + " |")
    if a.empty:
        out.append("| (no healthy or gust test scenarios in this study) |" + " |" * 5)
    b = table[table["table"] == "4b"]
    out += ["", "## Table 4b — faulty aircraft", "",
            "Cells: ours (paper, ours − paper). Paper-style classification leaves out the "
            "decisions between onset and detection; strict keeps them. Errors and widths in % "
            "degradation; detection times in s (mean over detected scenarios).", ""]
    ms = ["classification", "classification_strict", "quantification", "err_mean", "err_std",
          "det_mean", "det_max", "ci_mean", "ci_max"]
    hdr = ["set", "scenarios", "undetected", *[LABELS[m] for m in ms]]
    out += ["| " + " | ".join(_md(h) for h in hdr) + " |", "|" + "---|" * len(hdr)]
    for _, r in b.iterrows():
        title = f"**{r['title']}**" if r["set"] == OVERALL_KEY else r["title"]
        out.append("| " + " | ".join([title, _fmt(r["n_scenarios"], 0),
                                      _fmt(r["n_undetected"], 0),
                                      *[_cell(r, m) for m in ms]]) + " |")
    if b.empty:
        out.append("| (no fault test scenarios in this study) |" + " |" * (len(hdr) - 1))
    return "\n".join(out) + "\n"


def to_csv(table: pd.DataFrame) -> str:
    return table.to_csv(index=False, float_format="%.6g")


def metrics_for_logging(table: pd.DataFrame) -> dict[str, float]:
    """Flat finite metrics for MLflow: '<set>.<metric>' with '/' replaced by '.'."""
    out: dict[str, float] = {}
    for _, r in table.iterrows():
        base = str(r["set"]).replace("/", ".")
        for m in (*METRIC_COLUMNS, "n_undetected", "false_alarm_pct"):
            v = r[m]
            if v is not None and np.isfinite(float(v)):
                out[f"table4.{base}.{m}"] = float(v)
    return out

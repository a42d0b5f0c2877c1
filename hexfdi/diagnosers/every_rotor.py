"""Every rotor a class (issue 14): the paper's method on the 7-class problem (healthy + rotors
1–6) and what the paper's symmetry argument for the class set {healthy, 1, 2, 6} costs or saves.

``python -m hexfdi.diagnosers.every_rotor [study7=<s>] [study4=<s>] [overrides]`` reads

- the 7-class study (default ``diag3-every-rotor``: ``grid=table1_every_rotor``, Table 1 plus
  rotors 3, 4, 5 at Table 1's fault levels, trained with ``model.regression.rotors=[1,2,3,4,5,6]``,
  so ``hexfdi.labels.from_config`` gives 7 classes and 6 quantifiers), its monitor decisions;
- the 4-class study (default ``default``: Table 1, the paper's class set), its monitor
  decisions; and its ``model.json`` decided in memory on the 7-class study's rotor 3–5 test
  records (the monitor stage's windows: hexfdi.diagnosers.stream.study_streams);

and writes ``<paths.reports>/diagnosers/every_rotor.md`` and ``every_rotor.csv``:

1. rows with the columns of ``table.csv`` (hexfdi.report.diagnosers.score_method, the code of
   Table 4): the 4-class paper model on Table 1's test grid; the 7-class model on the same
   Table 1 test records (its rotor 3–5 records left out: like for like); the 7-class model on
   the whole every-rotor test grid;
2. Table 4 sets of the 7-class model per rotor (modeled / unmodeled states) beside the 4-class
   model's for rotors 1, 2, 6;
3. the confusion matrix of the 7-class model (scored post-onset decisions of the fault
   records, share of each true rotor's decisions per decided class), with the mirror pairs of
   the left–right symmetry (2 ↔ 6, 3 ↔ 5; rotor 1 at the nose, rotor 4 at the tail, rotors
   numbered clockwise from above, hexfdi/sim/layout.py) and the fore–aft pairs (1 ↔ 4, 2 ↔ 3,
   6 ↔ 5) summed;
4. what the 4-class model decides on faults of rotors 3, 4, 5, which its class set leaves out.

Simplification, stated: the mirror image of a PNPNPN hexacopter is not the same vehicle (the
spin directions swap), so "symmetric rotors" is the paper's geometric reading; the confusion
figures measure how far it holds in the simulated flights.
"""

from __future__ import annotations

import json
import logging
import math
import re
import sys
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

log = logging.getLogger("hexfdi.diagnosers.every_rotor")
MIRROR = ((2, 6), (3, 5))  # left-right mirror pairs (rotor 1 nose, 4 tail)
FORE_AFT = ((1, 4), (2, 3), (6, 5))  # front-back pairs
OPPOSITE = ((1, 4), (2, 5), (3, 6))  # diametrically opposite booms (opposite spin directions)
STUDY7, STUDY4 = "diag3-every-rotor", "default"


def study_paths(root: Path, study: str) -> dict[str, Path]:
    d = root / study
    return {"index": d / "scenarios.parquet", "monitor": d / "monitor", "sim": d / "sim",
            "model": d / "model" / "model.json"}


def scored_study(paths: Mapping[str, Path], keep: Any = None) -> tuple[Any, pd.DataFrame]:
    """(Scored, test index) of a study's monitor decisions (test phase; ``keep(row)`` filters)."""
    from hexfdi.report import table4 as t4
    from hexfdi.stages.report import load_study

    st = load_study(paths["index"], paths["monitor"], paths["sim"])
    idx = st.index[st.index["phase"] == "test"]
    if keep is not None:
        idx = idx[idx.apply(keep, axis=1)]
    idx = idx[idx["id"].isin(list(st.decisions))]
    recs = [(st.decisions[i], st.metas[i], k) for i, k in zip(idx["id"], idx["set"],
                                                               strict=True)]
    return t4.score(recs), idx


def row_of(scored: Any, stride: float, window: float) -> dict[str, Any]:
    """The table.csv figures of one scored set of decisions (report.diagnosers.score_method's
    aggregation, on decisions already made)."""
    from hexfdi.monitor import metrics
    from hexfdi.report import diagnosers as rd
    from hexfdi.report import table4 as t4

    table = t4.aggregate(scored)
    a = scored.annotated
    row: dict[str, Any] = {f"cls_{r['set']}": r["classification"]
                           for r in table.to_dict("records") if r["set"] != t4.OVERALL_KEY}
    ov = table[table["set"] == t4.OVERALL_KEY].iloc[0]
    allsum = metrics.summarize(a).iloc[0]
    n_ep, hours = rd.false_alarm_episodes(a, stride)
    row.update({"false_alarm_pct": float(allsum["false_alarm_pct"]),
                "false_alarms_per_hour": n_ep / hours if hours else math.nan,
                "quantification_pct": float(ov["quantification"]),
                "quant_held_pct": rd.held_back_quantification(a, window),
                "err_mean": float(ov["err_mean"]), "err_std": float(ov["err_std"]),
                "det_mean": float(ov["det_mean"]), "det_max": float(ov["det_max"]),
                "n_undetected": int(ov["n_undetected"]),
                "ci_mean": float(ov["ci_mean"]), "ci_max": float(ov["ci_max"]),
                "ece_pct": rd.calibration(a)[0]})
    return row


def confusion(a: pd.DataFrame, classes: Sequence[int]) -> pd.DataFrame:
    """Share % of each true fault class's scored post-onset decisions per decided class."""
    s = a[a["fault_record"].astype(bool) & a["post_onset"].astype(bool)
          & ~a["withheld"].astype(bool)]
    rows = {}
    for k in sorted(set(s["true_label"].astype(int))):
        lab = s.loc[s["true_label"] == k, "label"].astype(int).to_numpy()
        rows[k] = {c: 100.0 * float(np.mean(lab == c)) for c in classes}
        rows[k]["n"] = int(lab.size)
    return pd.DataFrame.from_dict(rows, orient="index")


def pair_confusion(cm: pd.DataFrame, pairs: Sequence[tuple[int, int]]) -> list[dict[str, Any]]:
    """Per pair (i, j): share % of i's decisions decided j and of j's decided i."""
    out = []
    for i, j in pairs:
        if i in cm.index and j in cm.index and i in cm.columns and j in cm.columns:
            out.append({"pair": f"{i}-{j}", "i_as_j": float(cm.loc[i, j]),
                        "j_as_i": float(cm.loc[j, i])})
    return out


def any_fault_delays(a: pd.DataFrame) -> np.ndarray:
    """Per fault record, s from onset to the first scored post-onset decision of *any* fault
    class (NaN: none), the detection a diagnoser without the record's class can still give."""
    out = []
    for _, g in a[a["fault_record"].astype(bool)].groupby("scenario_id", sort=False):
        hit = g[g["post_onset"].astype(bool) & ~g["withheld"].astype(bool)
                & (g["label"].astype(int) != 0)]
        out.append(float(hit["t"].iloc[0] - g["onset"].iloc[0]) if len(hit) else math.nan)
    return np.asarray(out, dtype=np.float64)


def four_class_on(cfg: Any, paths7: Mapping[str, Path], model4: Path, ids: Sequence[str]
                  ) -> tuple[Any, list[dict[str, Any]]]:
    """(Scored, metas) of the 4-class model decided on records ``ids`` of the 7-class study."""
    from omegaconf import OmegaConf

    from hexfdi.diagnosers import load
    from hexfdi.diagnosers.stream import decide_windows, study_streams
    from hexfdi.models.bundle import read_bundle
    from hexfdi.report import table4 as t4

    doc = json.loads(model4.read_text())
    dec = load(doc)
    b = read_bundle(model4)
    c = OmegaConf.merge(cfg, {"paths": {"sim_dir": str(paths7["sim"])}})
    streams = study_streams(c, ids, b.channels, b.fs, b.window_s, float(cfg.features.stride))
    recs = [(decide_windows(dec, t, m, f), meta, t4.set_key(meta, frozenset()))
            for t, m, f, meta in streams]
    return t4.score(recs), [r[1] for r in recs]


def run(cfg: Any, study7: str = STUDY7, study4: str = STUDY4) -> int:
    from hexfdi import labels
    from hexfdi.atomic import atomic_path
    from hexfdi.config import ConfigError
    from hexfdi.report import table4 as t4

    t0 = time.perf_counter()
    root = Path(cfg.paths.results)
    p7, p4 = study_paths(root, study7), study_paths(root, study4)
    for p in (p7, p4):
        for k in ("index", "model", "monitor"):
            if not p[k].exists():
                raise ConfigError(f"{k}: {str(p[k])!r} does not exist (run that study first)")
    window, stride = float(cfg.features.window), float(cfg.features.stride)
    classes7 = labels.from_labels(json.loads(p7["model"].read_text())["classes"]).classes
    if tuple(classes7) != labels.every_rotor(6).classes:
        raise ConfigError(f"{study7}: model classes {list(classes7)} are not healthy + rotors "
                          "1-6 (train it with model.regression.rotors=[1,2,3,4,5,6])")

    def table1(r: Mapping[str, Any]) -> bool:
        return labels.parse_health(r["health"]) in labels.PAPER.classes

    sc4, idx4 = scored_study(p4)
    sc7_t1, _ = scored_study(p7, table1)
    sc7, idx7 = scored_study(p7)
    rows = [{"method": "paper (4 classes)", "test_grid": "table1", "n_test": len(idx4),
             **row_of(sc4, stride, window)},
            {"method": "paper (7 classes)", "test_grid": "table1",
             "n_test": int(idx7.apply(table1, axis=1).sum()), **row_of(sc7_t1, stride, window)},
            {"method": "paper (7 classes)", "test_grid": "table1_every_rotor",
             "n_test": len(idx7), **row_of(sc7, stride, window)}]
    df = pd.DataFrame(rows)
    sets7 = t4.aggregate(sc7)
    sets4 = t4.aggregate(sc4)
    cm = confusion(sc7.annotated, classes7)
    new_ids = idx7.loc[~idx7.apply(table1, axis=1), "id"].tolist()
    sc4_new, _ = four_class_on(cfg, p7, p4["model"], new_ids)
    cm4 = confusion(sc4_new.annotated, labels.PAPER.classes)
    det4 = any_fault_delays(sc4_new.annotated)
    seconds = time.perf_counter() - t0
    out = Path(cfg.paths.reports) / "diagnosers"
    out.mkdir(parents=True, exist_ok=True)
    with atomic_path(out / "every_rotor.csv") as tmp:
        Path(tmp).write_text(df.to_csv(index=False, float_format="%.6g"), encoding="utf-8")
    text = readme(df, sets7, sets4, cm, cm4, det4, study7, study4, seconds)
    with atomic_path(out / "every_rotor.md") as tmp:
        Path(tmp).write_text(text, encoding="utf-8")
    print(text)
    return 0


def _f(v: Any, d: int = 2) -> str:
    return "—" if v is None or (isinstance(v, float) and not math.isfinite(v)) else f"{v:.{d}f}"


def readme(df: pd.DataFrame, sets7: pd.DataFrame, sets4: pd.DataFrame, cm: pd.DataFrame,
           cm4: pd.DataFrame, det4: np.ndarray, study7: str, study4: str,
           seconds: float) -> str:
    key = ["false_alarm_pct", "false_alarms_per_hour", "quantification_pct", "quant_held_pct",
           "err_mean", "err_std", "det_mean", "det_max", "n_undetected", "ci_mean", "ece_pct"]
    L = ["# Every rotor a class: the 7-class problem and the paper's symmetry argument", "",
         f"`python -m hexfdi.diagnosers.every_rotor` ({seconds:.0f} s): the paper's method "
         f"(perceptron + per-rotor Scheffé lines, `model=paper`) trained on the `{study7}` study "
         "(`grid=table1_every_rotor`: Table 1 plus rotors 3, 4, 5 at Table 1's fault levels, "
         "flight states, durations and phases; `model.regression.rotors=[1,2,3,4,5,6]`) "
         f"against the same method with the paper's class set on `{study4}` (Table 1). "
         "Decisions are the monitor stage's; figures by hexfdi.monitor.metrics / "
         "hexfdi.report.table4 (the code of Table 4); method in "
         "`hexfdi/diagnosers/every_rotor.py`.", "",
         "## Key figures (same columns as `table.csv`)", "",
         "| method | test grid | test records | " + " | ".join(key) + " |",
         "|" + "---|" * (len(key) + 3)]
    for r in df.to_dict("records"):
        L.append(f"| {r['method']} | {r['test_grid']} | {r['n_test']} | " + " | ".join(
            str(int(r[k])) if k == "n_undetected" else _f(r[k], 3 if k.startswith("det")
                                                           else 2) for k in key) + " |")
    L += ["", "## Table 4 sets, 7 classes beside 4 classes", "",
          "| set | cls % (7) | cls % (4) | quant % (7) | quant % (4) | err mean (7) | "
          "err mean (4) | det mean s (7) | det mean s (4) | det max s (7) | det max s (4) | "
          "undetected (7) | undetected (4) |", "|" + "---|" * 13]
    s4 = {r["set"]: r for r in sets4.to_dict("records")}
    for r in sets7.to_dict("records"):
        o = s4.get(r["set"], {})
        L.append(f"| {r['set']} | {_f(r['classification'])} | {_f(o.get('classification'))} | "
                 f"{_f(r['quantification'])} | {_f(o.get('quantification'))} | "
                 f"{_f(r['err_mean'])} | {_f(o.get('err_mean'))} | {_f(r['det_mean'], 3)} | "
                 f"{_f(o.get('det_mean'), 3)} | {_f(r['det_max'], 1)} | "
                 f"{_f(o.get('det_max'), 1)} | {int(r['n_undetected'])} | "
                 f"{int(o['n_undetected']) if o else '—'} |")
    cls = [c for c in cm.columns if c != "n"]
    L += ["", "## Confusions of the 7-class model", "",
          "Share % of each true rotor's scored post-onset decisions (all fault test records) "
          "per decided class.", "",
          "| true \\ decided | " + " | ".join("healthy" if c == 0 else f"r{c}" for c in cls)
          + " | decisions |", "|" + "---|" * (len(cls) + 2)]
    for k, r in cm.iterrows():
        L.append(f"| rotor {k} | " + " | ".join(_f(r[c]) for c in cls) + f" | {int(r['n'])} |")
    L += ["", "| pair | i decided j % | j decided i % |", "|---|---|---|"]
    for what, pairs in (("mirror", MIRROR), ("fore-aft", FORE_AFT), ("opposite", OPPOSITE)):
        for p in pair_confusion(cm, pairs):
            L.append(f"| {what} {p['pair']} | {_f(p['i_as_j'])} | {_f(p['j_as_i'])} |")
    L += ["", summary(cm, cm4, df), ""]
    cls4 = [c for c in cm4.columns if c != "n"]
    ok = np.isfinite(det4)
    L += ["", "## The 4-class model on faults of rotors 3, 4, 5", "",
          "The paper's class set has no class for these rotors: every decision on them is "
          "wrong by construction; what matters is whether they are at least flagged as *a* "
          "fault, and as which rotor.", "",
          "| true \\ decided | " + " | ".join("healthy" if c == 0 else f"r{c}" for c in cls4)
          + " | decisions |", "|" + "---|" * (len(cls4) + 2)]
    for k, r in cm4.iterrows():
        L.append(f"| rotor {k} | " + " | ".join(_f(r[c]) for c in cls4)
                 + f" | {int(r['n'])} |")
    mean4 = float(np.mean(det4[ok])) if ok.any() else math.nan
    max4 = float(np.max(det4[ok])) if ok.any() else math.nan
    L += ["", f"Records with a fault decision (any rotor) after onset: {int(ok.sum())} of "
          f"{det4.size}; delay from onset to the first: mean {_f(mean4, 3)} s, max "
          f"{_f(max4, 1)} s.", ""]
    return "\n".join(L) + "\n"


def summary(cm: pd.DataFrame, cm4: pd.DataFrame, df: pd.DataFrame) -> str:
    """The reading of the confusions, generated from the figures (no number typed in)."""
    def pooled(pairs: Sequence[tuple[int, int]]) -> float:
        v = [x for p in pair_confusion(cm, pairs) for x in (p["i_as_j"], p["j_as_i"])]
        return float(np.mean(v)) if v else math.nan

    right = [float(cm.loc[k, k]) for k in cm.index if k in cm.columns]
    as_opp = [float(cm4.loc[k, j]) for i, j in OPPOSITE for k in (i,) if k in cm4.index
              and j in cm4.columns] + [float(cm4.loc[k, i]) for i, j in OPPOSITE for k in (j,)
                                       if k in cm4.index and i in cm4.columns]
    t1 = df[(df["method"] == "paper (7 classes)") & (df["test_grid"] == "table1")]
    t4 = df[df["method"] == "paper (4 classes)"]
    q7 = float(t1["quantification_pct"].iloc[0]) if len(t1) else math.nan
    q4 = float(t4["quantification_pct"].iloc[0]) if len(t4) else math.nan
    q = (f" On Table 1's records the 7-class model quantifies {_f(q7)} % "
         f"against {_f(q4)} % (4 classes): only correctly "
         "classified windows are quantified, and the ambiguous ones are the ones it gets wrong, "
         "so this is a selection effect, not a better quantifier.") if len(t1) and len(t4) else ""
    return ("**Reading.** The 7-class model decides the true rotor in "
            f"{_f(min(right))}–{_f(max(right))} % of the post-onset decisions; the rest go "
            "almost all to the diametrically opposite rotor (1 ↔ 4, 2 ↔ 5, 3 ↔ 6: "
            f"{_f(pooled(OPPOSITE))} % of a rotor's decisions on average), while the "
            f"left–right mirror pairs the paper's argument is about are confused in "
            f"{_f(pooled(MIRROR))} %. So the window-mean strains of a degraded rotor and of "
            "its opposite rotor look alike to a linear classifier (a plausible cause, not "
            "measured here: to keep roll and pitch balanced the mixer off-loads the opposite "
            "rotor as well, and with thrust-only boom loads both booms lose strain). The "
            "paper's set {1, 2, 6} holds no opposite pair, consistent with its 100 % "
            "classification: "
            "the 4-class model reads a fault of rotor 3, 4 or 5 as its opposite rotor 6, 1 or 2 "
            f"({_f(min(as_opp)) if as_opp else '—'}–{_f(max(as_opp)) if as_opp else '—'} % of "
            "the decisions), so its 'rotor k' means 'rotor k or the rotor opposite k'. The "
            "symmetry argument thus saves the 4-class problem from an ambiguity the strain means "
            "cannot resolve, at the cost of not knowing which of two opposite rotors failed."
            + q)


def main(argv: Sequence[str] | None = None) -> int:
    from hexfdi.config import ConfigError, compose

    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    args = list(sys.argv[1:] if argv is None else argv)
    kw = {}
    for a in list(args):
        k, _, v = a.partition("=")
        if k in ("study7", "study4"):
            if not re.fullmatch(r"[A-Za-z0-9][A-Za-z0-9._-]*", v) or ".." in v:
                print(f"hexfdi diagnosers.every_rotor: error: {k} = {v!r} is not a plain "
                      "study name (letters, digits, '.', '_', '-'; no '..')", file=sys.stderr)
                return 2
            kw[k] = v
            args.remove(a)
    try:
        cfg = compose(["grid=table1", *args])
        return run(cfg, **kw)
    except ConfigError as e:
        print(f"hexfdi diagnosers.every_rotor: error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())

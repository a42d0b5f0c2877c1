"""The diagnoser comparison (issue 14): every registered method (hexfdi.diagnosers) fitted on the
study's training table, decided on the same test windows, scored by the same metrics code as
Table 4, one row per method.

``python -m hexfdi.report.diagnosers [overrides]`` (default study ``default``; ``tracking.*``,
``paths.*`` as for every stage) writes ``reports/diagnosers/`` (or ``<paths.reports>/diagnosers``
for another study: ``diagnosers-<study>``): ``table.csv``, ``README.md`` (the table, which
methods meet the paper's targets, the generated notes), ``figures/reliability.png``,
``figures/sequential.png``; and per method ``<paths.results>/<study>/diagnosers/<name>.json``
(its bundle) and one MLflow run ``diagnoser <study> <name>``.

Windows: every train and test record is read and windowed once, through the monitor stage's own
input path (hexfdi.monitor.stage.decide_log: input contract, resampling, sample and
plausibility checks) with a one-class carrier bundle (hexfdi.diagnosers.stream.carrier), and
every method decides on those windows (hexfdi.diagnosers.stream.decide_windows). The paper's row
is the study's own model.json; the report checks that its decisions equal the monitor stage's
files (``results/<study>/monitor``) bit for bit where those exist, so the paper row is Table 4.

Columns (``table.csv``): ``method``; ``cls_<set>`` paper-style classification % of each Table 4
set; ``false_alarm_pct`` (share of healthy-truth decisions with a fault class) and
``false_alarms_per_hour`` (false-alarm episodes, maximal runs of consecutive fault decisions on
healthy truth, per hour of healthy-truth decisions at the stride); ``quantification_pct``,
``quant_held_pct`` (the same share over the decisions whose window lies wholly after detection,
t − window ≥ onset + detection time: the paper's "accurately quantified within 1 s"),
``err_mean``/``err_std`` (|d̂ − d| % deg.), ``det_mean``/``det_max`` (s), ``n_undetected``,
``ci_mean``/``ci_max`` (% deg.) — all from hexfdi.monitor.metrics via hexfdi.report.table4;
``ece_pct`` (expected calibration error of the decided class's probability, 15 equal bins);
``p95_right_pct``, ``p_wrong_mean_pct``, ``n_wrong`` (the paper's reading of its
probabilities, :func:`confidence_claim`);
``us_per_decision`` (streaming, hexfdi.diagnosers.stream.DiagnoserMonitor on one test record,
wall time per decision, best of 3, on this shared machine); ``model_bytes`` (bundle JSON),
``n_params``; ``meets_*`` (the paper's targets, README).

Size (≈630 lines, one concern, kept whole this session): the comparison's windowing, scoring,
figures, README and tracking are each used only by this report, and a third of the module is
its generated README and the column definitions above; it is also being extended in parallel
(diagnoser studies), so a split waits for that work to land.
"""

from __future__ import annotations

import json
import logging
import math
import sys
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from hexfdi.report import table4 as t4

log = logging.getLogger("hexfdi.report.diagnosers")
ECE_BINS = 15
TARGETS = {"classification": 99.9, "gusts": 99.6, "quantification": 99.0, "det_max": 0.3}
# the curve of the sequential rules: thresholds swept on the test grid (the operating points
# themselves are chosen on the validation scenarios, hexfdi/diagnosers/sequential.py)
SWEEP = {"kofn": [{"kind": "k_of_n", "k": k, "n": n} for n in (1, 2, 3, 4, 5, 6)
                  for k in range(1, n + 1) if k == n or k == n - 1],
         "cusum": [{"kind": "cusum", "h": h, "clip": 10.0}
                   for h in (0.5, 1.0, 2.0, 4.0, 8.0, 16.0, 32.0, 64.0)]}


# ------------------------------------------------------------------------------------------
# windows of every record, once
# ------------------------------------------------------------------------------------------


def window_streams(cfg: Any, ids: Sequence[str], channels: Sequence[str], fs: float,
                   window: float, stride: float) -> list[tuple[np.ndarray, np.ndarray,
                                                               np.ndarray, dict[str, Any]]]:
    """(t_end, means, flags, scenario) of each record, windowed as the monitor stage does
    (hexfdi.diagnosers.stream.study_streams)."""
    from hexfdi.diagnosers.stream import study_streams

    return study_streams(cfg, ids, channels, fs, window, stride)


# ------------------------------------------------------------------------------------------
# figures of merit beyond Table 4
# ------------------------------------------------------------------------------------------


def false_alarm_episodes(a: pd.DataFrame, stride: float) -> tuple[int, float]:
    """(episodes, healthy hours): runs of consecutive false alarms per record, over the time of
    its healthy-truth decisions (n · stride)."""
    n_ep, n_h = 0, 0
    for _, g in a.groupby("scenario_id", sort=False):
        fa = g["false_alarm"].to_numpy(bool)
        n_ep += int(fa[0]) + int(np.sum(fa[1:] & ~fa[:-1])) if fa.size else 0
        n_h += int(g["healthy_truth"].sum())
    return n_ep, n_h * stride / 3600.0


def held_back_quantification(a: pd.DataFrame, window: float) -> float:
    """Interval coverage % over the quantified decisions whose window lies wholly after the
    detection (t − window ≥ onset + detection time)."""
    q = a[a["quantified"].astype(bool)]
    if q.empty:
        return math.nan
    t_det = q["onset"].astype(float) + q["detection_time"].astype(float)
    sel = q[q["t"].to_numpy(np.float64) - window >= t_det.to_numpy() - 1e-9]
    return float(100.0 * sel["in_interval"].mean()) if len(sel) else math.nan


def decided_confidence(a: pd.DataFrame) -> tuple[np.ndarray, np.ndarray]:
    """(probability of the decided class, whether the decision is right) of every scored
    decision."""
    from hexfdi.labels import prob_column

    s = a[~a["withheld"].astype(bool)]
    lab = s["label"].to_numpy(np.int64)
    conf = np.full(lab.size, np.nan)
    for k in np.unique(lab):
        col = prob_column(int(k))
        m = lab == k
        conf[m] = s[col].to_numpy(np.float64)[m]
    ok = np.isfinite(conf)
    return conf[ok], (lab == s["true_label"].to_numpy(np.int64))[ok]


def confidence_claim(a: pd.DataFrame) -> dict[str, float]:
    """The paper's reading of its probabilities (§IV: about 50 % where classes are confused,
    above 95 % otherwise), measured: ``p95_right_pct`` (% of right decisions whose class
    probability exceeds 95 %), ``p_wrong_mean_pct`` (mean class probability of the wrong
    decisions, %; NaN without any) and ``n_wrong``."""
    conf, corr = decided_confidence(a)
    right, wrong = conf[corr], conf[~corr]
    return {"p95_right_pct": float(100.0 * np.mean(right > 0.95)) if right.size else math.nan,
            "p_wrong_mean_pct": float(100.0 * wrong.mean()) if wrong.size else math.nan,
            "n_wrong": int(wrong.size)}


def calibration(a: pd.DataFrame, bins: int = ECE_BINS
                ) -> tuple[float, np.ndarray, np.ndarray, np.ndarray]:
    """(ECE %, bin confidence, bin accuracy, bin count) of the decided class's probability over
    the scored decisions: ECE = Σ_b n_b/N · |acc_b − conf_b| (equal-width bins on [0, 1])."""
    conf, corr = decided_confidence(a)
    idx = np.minimum((conf * bins).astype(int), bins - 1)
    n = np.bincount(idx, minlength=bins)
    with np.errstate(invalid="ignore"):
        c_b = np.bincount(idx, conf, bins) / n
        a_b = np.bincount(idx, corr.astype(float), bins) / n
    ece = float(np.nansum(n * np.abs(a_b - c_b)) / max(n.sum(), 1)) * 100.0
    return ece, c_b, a_b, n


def n_params(doc: Mapping[str, Any]) -> int:
    """Number of fitted numbers in a bundle document (classifier, rule, quantifier)."""
    def count(x: Any) -> int:
        if isinstance(x, Mapping):
            return sum(count(v) for k, v in x.items() if k not in ("kind", "features",
                                                                   "activation", "interval"))
        if isinstance(x, (list, tuple)):
            return sum(count(v) for v in x)
        return 1 if isinstance(x, (int, float)) and not isinstance(x, bool) else 0

    if doc.get("format") == "hexfdi.monitor/1":
        return count(doc.get("scaler")) + count(doc.get("perceptron")) + sum(
            count({k: r[k] for k in ("beta", "xtx_inv", "s2", "multiplier")})
            for r in doc.get("regressions", {}).values())
    return sum(count(doc.get(k)) for k in ("classifier", "rule", "quantifier"))


def decision_cost(decider: Any, t: np.ndarray, X: np.ndarray, lim: np.ndarray,
                  repeats: int = 3) -> float:
    """µs of wall time per streaming decision (best of ``repeats``) over one record."""
    from hexfdi.diagnosers.stream import DiagnoserMonitor

    best = math.inf
    for _ in range(repeats):
        mon = DiagnoserMonitor(decider, limits=lim)
        t0 = time.perf_counter()
        n = len(mon.push_many(t, X))
        best = min(best, (time.perf_counter() - t0) / max(n, 1))
    return best * 1e6


# ------------------------------------------------------------------------------------------
# scoring one method
# ------------------------------------------------------------------------------------------


def decide_all(decider: Any, streams: Sequence[Any]) -> list[pd.DataFrame]:
    from hexfdi.diagnosers.stream import decide_windows

    return [decide_windows(decider, t, m, f) for t, m, f, _ in streams]


def score_method(decisions: Sequence[pd.DataFrame], streams: Sequence[Any], set_keys:
                 Sequence[str], window: float, stride: float) -> tuple[dict[str, Any],
                                                                       pd.DataFrame]:
    """(row of figures, annotated decisions) of one method on the test streams."""
    from hexfdi.monitor import metrics

    scored = t4.score([(d, s[3], k) for d, s, k in zip(decisions, streams, set_keys,
                                                        strict=True)])
    table = t4.aggregate(scored)
    a = scored.annotated
    row: dict[str, Any] = {}
    for r in table.to_dict("records"):
        if r["set"] != t4.OVERALL_KEY:
            row[f"cls_{r['set']}"] = r["classification"]
    ov = table[table["set"] == t4.OVERALL_KEY].iloc[0]
    allsum = metrics.summarize(a).iloc[0]
    n_ep, hours = false_alarm_episodes(a, stride)
    row.update({
        "false_alarm_pct": float(allsum["false_alarm_pct"]),
        "false_alarms_per_hour": n_ep / hours if hours else math.nan,
        "quantification_pct": float(ov["quantification"]),
        "quant_held_pct": held_back_quantification(a, window),
        "err_mean": float(ov["err_mean"]), "err_std": float(ov["err_std"]),
        "det_mean": float(ov["det_mean"]), "det_max": float(ov["det_max"]),
        "n_undetected": int(ov["n_undetected"]),
        "ci_mean": float(ov["ci_mean"]), "ci_max": float(ov["ci_max"]),
    })
    row["ece_pct"] = calibration(a)[0]
    row.update(confidence_claim(a))
    return row, a


def targets(row: Mapping[str, Any]) -> dict[str, bool]:
    """The paper's Table 4 targets: every healthy and fault set ≥ 99.9 %, every gust set
    ≥ 99.6 %, overall quantification ≥ 99 %, max detection ≤ 0.3 s."""
    cls = {k[4:]: v for k, v in row.items() if k.startswith("cls_")}
    main = [v for k, v in cls.items() if not k.startswith("gust")]
    gust = [v for k, v in cls.items() if k.startswith("gust")]
    return {
        "meets_classification": bool(main) and min(main) >= TARGETS["classification"],
        "meets_gusts": bool(gust) and min(gust) >= TARGETS["gusts"],
        "meets_quantification": row["quantification_pct"] >= TARGETS["quantification"],
        "meets_detection": row["det_max"] <= TARGETS["det_max"] + 1e-9,
    }


# ------------------------------------------------------------------------------------------
# figures
# ------------------------------------------------------------------------------------------


def fig_reliability(curves: Mapping[str, tuple[float, np.ndarray, np.ndarray, np.ndarray]]):
    from matplotlib.figure import Figure

    n = len(curves)
    cols = 4
    rows = -(-n // cols)
    fig = Figure(figsize=(3.0 * cols, 3.0 * rows), layout="constrained")
    axes = np.atleast_1d(fig.subplots(rows, cols, squeeze=False)).ravel()
    for ax, (name, (ece, c, a, cnt)) in zip(axes, curves.items(), strict=False):
        ax.plot([0, 1], [0, 1], color="0.6", lw=1)
        ok = cnt > 0
        ax.plot(c[ok], a[ok], "o-", ms=3)
        ax.set_title(f"{name}: ECE {ece:.2f} %", fontsize=9)
        ax.set_xlim(0, 1)
        ax.set_ylim(0, 1.02)
        ax.set_xlabel("probability of the decided class", fontsize=8)
        ax.set_ylabel("share correct", fontsize=8)
    for ax in axes[n:]:
        ax.set_visible(False)
    fig.suptitle("Reliability of the decided class's probability (test grid, scored decisions)")
    return fig


def fig_sequential(points: Mapping[str, list[dict[str, Any]]],
                   chosen: Mapping[str, Mapping[str, Any]], paper: Mapping[str, float]):
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6.5, 4.5), layout="constrained")
    ax = fig.add_subplot()
    for i, (name, pts) in enumerate(points.items()):
        x = [p["false_alarms_per_hour"] for p in pts]
        y = [p["det_mean"] for p in pts]
        ax.plot(x, y, "o-", color=f"C{i}", ms=4, label=f"{name} (threshold swept)")
        c = chosen.get(name)
        if c:
            ax.plot(c["false_alarms_per_hour"], c["det_mean"], "*", color=f"C{i}", ms=14,
                    label=f"{name}: chosen on validation scenarios")
    ax.plot(paper["false_alarms_per_hour"], paper["det_mean"], "ks", ms=9,
            label="paper (argmax per window)")
    ax.set_xscale("symlog", linthresh=1.0)
    ax.set_xlabel("false alarms per healthy hour (episodes, test grid)")
    ax.set_ylabel("mean detection delay (s)")
    ax.legend(fontsize=7)
    ax.set_title("Sequential rules on the paper's probabilities")
    return fig


# ------------------------------------------------------------------------------------------
# the command
# ------------------------------------------------------------------------------------------


def _fmt(v: Any, d: int = 2) -> str:
    if isinstance(v, (bool, np.bool_)):
        return "yes" if v else "no"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, float) and not math.isfinite(v):
        return "—"
    return f"{float(v):.{d}f}"


def merge_rows(new: pd.DataFrame, old: pd.DataFrame | None, order: Sequence[str]
               ) -> pd.DataFrame:
    """``new``'s rows replacing the same methods' rows of ``old`` (an earlier table.csv), in
    registry order; rows of ``old`` without a ``computed_at`` keep an empty one."""
    if old is None or old.empty:
        return new.reset_index(drop=True)
    keep = old[~old["method"].isin(new["method"])]
    both = pd.concat([keep, new], ignore_index=True)
    rank = {m: i for i, m in enumerate(order)}
    both["computed_at"] = both.get("computed_at", pd.Series(index=both.index)).fillna("")
    return both.sort_values("method", key=lambda c: c.map(lambda m: rank.get(m, len(rank))),
                            kind="stable").reset_index(drop=True)


# Rows of the paper's method trained on another study's feature table (same training grid
# plus extra training scenarios), decided on this study's test windows: data, not a method, so
# a row here rather than a ``model=<name>`` (for the stages it is ``grid=table1_gust_aug``).
TRAINED_ON = {"paper_gust_aug": "gust-aug"}  # row -> study (conf/grid/table1_gust_aug.yaml)


def row_names() -> tuple[str, ...]:
    """The rows of the table in order: every registered method, the paper's method trained on
    augmented grids (``TRAINED_ON``), then the fusion sets (hexfdi.diagnosers.fusion.ROWS: rows
    of this report, not methods of the stages)."""
    from hexfdi import diagnosers as registry
    from hexfdi.diagnosers import fusion

    return (*registry.names(), *TRAINED_ON, *fusion.ROWS)


def _digest(path: Path) -> str:
    import hashlib

    return hashlib.sha1(path.read_bytes()).hexdigest()[:8]


def run(cfg: Any, methods: Sequence[str] | None = None, only: bool = False) -> int:
    from hexfdi import diagnosers as registry
    from hexfdi import labels, tracking
    from hexfdi.config import ConfigError
    from hexfdi.diagnosers import fusion
    from hexfdi.diagnosers.base import FitContext
    from hexfdi.diagnosers.fitting import linear_from_bundle, poly_from_bundle
    from hexfdi.io import read_record
    from hexfdi.models.bundle import read_bundle, write_json_atomic
    from hexfdi.monitor import plausibility
    from hexfdi.stages.report import load_study

    t_start = time.perf_counter()
    methods = list(methods or row_names())
    paths = cfg.paths
    study = str(cfg.study)
    name = "diagnosers" if study == "default" else f"diagnosers-{study}"
    out = Path(paths.reports) / name
    fig_dir = out / "figures"
    res_dir = Path(paths.study_dir) / "diagnosers"
    model_path = Path(paths.model_dir) / "model.json"
    for p, what in ((Path(paths.features), "paths.features"), (model_path, "paths.model_dir"),
                    (Path(paths.index), "paths.index")):
        if not p.exists():
            raise ConfigError(f"{what}: {str(p)!r} does not exist (run the study's train "
                              "stage first)")
    table = pd.read_parquet(paths.features)
    paper = read_bundle(model_path)
    st = load_study(paths.index, paths.monitor_dir, paths.sim_dir)
    idx = st.index
    test = idx[idx["phase"] == "test"]
    train_ids = idx.loc[idx["phase"] == "train", "id"].tolist()
    window, stride, fs = paper.window_s, float(cfg.features.stride), paper.fs
    need_train = any(getattr(registry.get(m), "needs_streams", False) for m in methods
                     if m in registry.names())
    log.info("windowing %d train and %d test records", len(train_ids) if need_train else 0,
             len(test))
    tr_streams = (window_streams(cfg, train_ids, paper.channels, fs, window, stride)
                  if need_train else [])
    te_streams = window_streams(cfg, test["id"].tolist(), paper.channels, fs, window, stride)
    set_keys = test["set"].tolist()
    lim = plausibility.limits(cfg)
    probe = next(s for s in test.to_dict("records") if str(s["health"]).startswith("rotor"))
    rec, _ = read_record(Path(paths.sim_dir) / f"{probe['id']}.parquet",
                         columns=["t", *paper.channels])
    t_probe = rec["t"].to_numpy(np.float64)
    X_probe = rec[list(paper.channels)].to_numpy(np.float64)

    ctx = FitContext(classes=labels.from_labels(paper.classes), channels=tuple(paper.channels),
                     window_s=window, stride_s=stride, fs=fs, seed=int(cfg.grid.seed),
                     train_records=tr_streams, cfg=cfg, paper=paper,
                     provenance={"study": study, "git_commit": tracking.git_commit()})
    stamp = f"{tracking.git_commit()[:7]} features {_digest(Path(paths.features))}"
    rows, curves, docs, annotated = [], {}, {}, {}
    fu: dict[str, Any] = {}  # fusion rows: training windows and test streams, made once
    stamps: dict[str, str] = {}  # rows trained on another study's table say so
    for m in methods:
        t0 = time.perf_counter()
        if m in fusion.ROWS:
            if not fu:
                fu["train"] = fusion.train_windows(cfg, train_ids)
                fu["test"] = fusion.test_streams(cfg, te_streams, fs, window, stride)
                rec_all, _ = read_record(Path(paths.sim_dir) / f"{probe['id']}.parquet",
                                         columns=["t", *dict.fromkeys(
                                             fusion.STRAIN + fusion.IMU + fusion.TIP)])
                fu["probe"] = fusion.record_matrix(rec_all)
            name = fusion.ROWS[m]
            doc = fusion.fit_row(name, fu["train"], cfg, ctx, poly_from_bundle(paper))
            dec = registry.load(doc)
            streams = fusion.select(fu["test"], name)
            decisions = decide_all(dec, streams)
            j = [fusion.ALL_CHANNELS.index(c) for c in fusion.set_channels(name)]
            cost = decision_cost(dec, t_probe, fu["probe"][:, j], np.empty(0))
        elif m in TRAINED_ON:
            aug = Path(paths.results) / TRAINED_ON[m] / "features" / "train.parquet"
            if not aug.exists():
                raise ConfigError(f"row {m}: {str(aug)!r} does not exist (run `snakemake -j2 "
                                  f"features --config study={TRAINED_ON[m]} "
                                  "grid=table1_gust_aug` first)")
            from hexfdi.models.bundle import bundle_to_dict
            from hexfdi.train import train_models

            doc = bundle_to_dict(train_models(pd.read_parquet(aug), cfg, {
                **ctx.provenance, "features": str(aug)}).bundle)
            dec = registry.load(doc)
            decisions = decide_all(dec, te_streams)
            cost = decision_cost(dec, t_probe, X_probe, lim)
            stamps[m] = f"{stamp} trained on {TRAINED_ON[m]} features {_digest(aug)}"
        else:
            mc = registry.method_config(m)
            doc = (json.loads(model_path.read_text()) if m == "paper"
                   else registry.get(m).fit(table, mc["params"], ctx))
            dec = registry.load(doc)
            decisions = decide_all(dec, te_streams)
            cost = decision_cost(dec, t_probe, X_probe, lim)
        if m == "paper":
            same, n = _check_paper(decisions, te_streams, Path(paths.monitor_dir))
            log.info("paper: %d of %d test records decided bit for bit as the monitor stage",
                     same, n)
            if same != n:
                raise RuntimeError(f"paper row: {n - same} of {n} records differ from the "
                                   "monitor stage's decisions")
        row, a = score_method(decisions, te_streams, set_keys, window, stride)
        res_dir.mkdir(parents=True, exist_ok=True)
        write_json_atomic(res_dir / f"{m}.json", doc)
        text = json.dumps(doc, allow_nan=False)
        row = {"method": m, **row, "us_per_decision": cost,
               "model_bytes": len(text.encode()), "n_params": n_params(doc)}
        row.update(targets(row))
        row["computed_at"] = stamps.get(m, stamp)
        rows.append(row)
        curves[m] = calibration(a)
        docs[m] = doc
        annotated[m] = a
        log.info("%s: %.1f s", m, time.perf_counter() - t0)
    rank = {m: i for i, m in enumerate(row_names())}
    df = pd.DataFrame(rows).sort_values("method", key=lambda c: c.map(rank), kind="stable")
    df = df.reset_index(drop=True)  # table order whatever order the rows were computed in

    # delay vs false alarms of the sequential rules as their threshold moves
    from hexfdi.diagnosers.base import Composite, document

    sweep, chosen = {}, {}
    for m, grid in SWEEP.items():
        if m not in docs:
            continue
        pts = []
        for rule in grid:
            d = Composite(document(m, ctx, linear_from_bundle(paper), poly_from_bundle(paper),
                                   rule))
            r, _ = score_method(decide_all(d, te_streams), te_streams, set_keys, window,
                                stride)
            pts.append({**rule, **r})
        sweep[m] = pts
        chosen[m] = df[df["method"] == m].iloc[0].to_dict()
    paper_row = df[df["method"] == "paper"].iloc[0].to_dict() if "paper" in docs else None

    fig_dir.mkdir(parents=True, exist_ok=True)
    for m, c in curves.items():  # one per method, so that --only keeps the others' figures
        _save(fig_reliability({m: c}), fig_dir / f"reliability_{m}.png")
    if not only:
        _save(fig_reliability(curves), fig_dir / "reliability.png")
    if sweep and paper_row:
        _save(fig_sequential(sweep, chosen, paper_row), fig_dir / "sequential.png")
    out.mkdir(parents=True, exist_ok=True)
    if only:  # the other methods' rows, bundles and sweep of the earlier run, as they were
        old = pd.read_csv(out / "table.csv") if (out / "table.csv").exists() else None
        df = merge_rows(df, old, row_names())
        for m in df["method"]:
            b = out / "bundles" / f"{m}.json"
            if m not in docs and b.exists():
                docs[m] = json.loads(b.read_text())
        if not sweep and (out / "sweep.csv").exists():
            sw = pd.read_csv(out / "sweep.csv")
            sweep = {m: [{k: v for k, v in r.items() if k != "method" and not (
                isinstance(v, float) and math.isnan(v))} for r in g.to_dict("records")]
                for m, g in sw.groupby("method", sort=False)}
    (out / "bundles").mkdir(parents=True, exist_ok=True)
    for m in curves:
        write_json_atomic(out / "bundles" / f"{m}.json", docs[m])
    csv = df.to_csv(index=False, float_format="%.6g")
    _write(out / "table.csv", csv)
    seconds = time.perf_counter() - t_start
    _write(out / "README.md", readme(df, docs, sweep, study, seconds, len(test),
                                     len(train_ids), stamp))
    if sweep:
        _write(out / "sweep.csv", pd.DataFrame([{"method": m, **p} for m, ps in sweep.items()
                                                for p in ps]).to_csv(index=False,
                                                                     float_format="%.6g"))
    _track(cfg, df[df["method"].isin(list(curves))], docs, res_dir, out)
    print(f"hexfdi report.diagnosers: {len(df)} methods on {len(test)} test records in "
          f"{seconds:.0f} s -> {out}")
    return 0


def _check_paper(decisions: Sequence[pd.DataFrame], streams: Sequence[Any], mdir: Path
                 ) -> tuple[int, int]:
    """(records equal to the monitor stage's decision file, records that have one)."""
    from hexfdi.monitor.stage import read_decisions

    same = n = 0
    for d, s in zip(decisions, streams, strict=True):
        p = mdir / f"{s[3].get('id')}.parquet"
        if not p.exists():
            continue
        ref, _ = read_decisions(p)
        n += 1
        same += int(d.reset_index(drop=True).equals(ref[list(d.columns)].reset_index(drop=True)))
    return same, n


def _save(fig: Any, path: Path) -> None:
    from hexfdi.atomic import atomic_path

    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=110)


def _write(path: Path, text: str) -> None:
    from hexfdi.atomic import atomic_path

    with atomic_path(path) as tmp:
        Path(tmp).write_text(text, encoding="utf-8")


def _track(cfg: Any, df: pd.DataFrame, docs: Mapping[str, Any], res_dir: Path,
           out: Path) -> None:
    if not bool(cfg.tracking.enabled):
        return
    from hexfdi import tracking

    for r in df.to_dict("records"):
        m = r["method"]
        with tracking.start_run(cfg, "diagnosers", run_name=f"diagnoser {cfg.study} {m}") as tr:
            fit = docs[m].get("fit", {}) if isinstance(docs[m], Mapping) else {}
            tr.log_params({"diagnoser.method": m, **{f"diagnoser.chosen.{k}": v for k, v in
                                                     (fit.get("chosen") or {}).items()}})
            tr.log_metrics({tracking.clean_key(k): float(v) for k, v in r.items()
                            if k != "method" and isinstance(v, (int, float, np.number))
                            and not isinstance(v, (bool, np.bool_))
                            and math.isfinite(float(v))})
            tr.log_artifacts([res_dir / f"{m}.json"], "diagnoser")
    log.info("MLflow: %d runs (stage 'diagnosers')", len(df))


def readme(df: pd.DataFrame, docs: Mapping[str, Any], sweep: Mapping[str, Any], study: str,
           seconds: float, n_test: int, n_train: int, stamp: str = "") -> str:
    key = ["method", "false_alarm_pct", "false_alarms_per_hour", "quantification_pct",
           "quant_held_pct", "err_mean", "err_std", "det_mean", "det_max", "n_undetected",
           "ci_mean", "ci_max", "ece_pct", "us_per_decision", "model_bytes"]
    sets = [c for c in df.columns if c.startswith("cls_")]
    lines = [f"# Diagnosers compared on the `{study}` study", "",
             GENERATED_NOTE.format(n_test=n_test, n_train=n_train, seconds=seconds), ""]
    now = df["computed_at"].fillna("").str.startswith(stamp) if "computed_at" in df.columns \
        else None
    if now is not None and not now.all():
        cur = df.loc[now, "method"].tolist()
        feats = {str(v).split(" trained on ")[0].partition(" features ")[2]
                 for v in df["computed_at"].fillna("")}
        same = (f"all on the feature table `{feats.pop()}`, so on the same records"
                if len(feats) == 1 and "" not in feats else
                "possibly on other records: compare rows only within one feature table")
        lines += [f"**Rows of different runs** (`--only`): {', '.join(cur)} computed now "
                  f"(`{stamp}`: commit, sha1 of the feature table); the others are kept from "
                  "an earlier run (`computed_at` in `table.csv`; empty: before the column "
                  f"existed), {same}.", ""]
    lines += [
             "## Key figures (test grid)", "",
             "| " + " | ".join(key) + " |", "|" + "---|" * len(key)]
    for r in df.to_dict("records"):
        lines.append("| " + " | ".join(r["method"] if k == "method" else _fmt(r[k], 3 if k in (
            "det_mean", "det_max") else 2) for k in key) + " |")
    lines += ["", "## Classification % per Table 4 set (paper style)", "",
              "| method | " + " | ".join(c[4:] for c in sets) + " |",
              "|" + "---|" * (len(sets) + 1)]
    for r in df.to_dict("records"):
        lines.append(f"| {r['method']} | " + " | ".join(_fmt(r[c], 2) for c in sets) + " |")
    lines += ["", "## The paper's targets", "",
              "Classification ≥ 99.9 % in every healthy and fault set, ≥ 99.6 % in every gust "
              "set, quantification ≥ 99 % (all fault sets), max detection ≤ 0.3 s.", "",
              "| method | classification (min healthy/fault set) | gusts (min) | "
              "quantification | max detection (s) | meets all |", "|---|---|---|---|---|---|"]
    for r in df.to_dict("records"):
        main = min(r[c] for c in sets if not c.startswith("cls_gust"))
        gust = min(r[c] for c in sets if c.startswith("cls_gust"))
        ok = all(r[k] for k in ("meets_classification", "meets_gusts", "meets_quantification",
                                "meets_detection"))
        lines.append(f"| {r['method']} | {main:.2f} ({_fmt(r['meets_classification'])}) | "
                     f"{gust:.2f} ({_fmt(r['meets_gusts'])}) | {r['quantification_pct']:.2f} "
                     f"({_fmt(r['meets_quantification'])}) | {r['det_max']:.1f} "
                     f"({_fmt(r['meets_detection'])}) | {_fmt(ok)} |")
    lines += ["", "## Choices made on the validation scenarios", ""]
    for m, d in docs.items():
        fit = d.get("fit", {}) if isinstance(d, Mapping) else {}
        if fit.get("chosen"):
            lines.append(f"- `{m}`: chosen {json.dumps(fit['chosen'])}")
        sel = fit.get("selection")
        if sel and m in ("quad", "huber"):
            picks = [s for s in sel if "degree" in s]
            lines.append(f"- `{m}`: held-out-degradation-level RMSE by degree " + "; ".join(
                f"r{s['rotor']} d{s['degree']}: " + (f"{100 * s['val_rmse']:.2f} %" if
                                                     s.get("val_rmse") is not None
                                                     else "not chosen") for s in picks))
            cov = [s for s in sel if "level" in s]
            if cov:
                lines.append(f"- `{m}`: held-out-level coverage by level a " + "; ".join(
                    f"r{s['rotor']} a={s['level']:g}: {100 * s['val_coverage']:.1f} %"
                    for s in cov))
    if sweep:
        lines += ["", "## Sequential rules: the threshold swept (test grid)", "",
                  "![delay vs false alarms](figures/sequential.png)", "",
                  "| rule | threshold | false alarms / healthy h | false alarm % | mean "
                  "detection (s) | max detection (s) | undetected |",
                  "|---|---|---|---|---|---|---|"]
        for m, pts in sweep.items():
            for p in pts:
                th = f"k={p['k']}, n={p['n']}" if "k" in p else f"h={p['h']:g}"
                lines.append(f"| {m} | {th} | {p['false_alarms_per_hour']:.1f} | "
                             f"{p['false_alarm_pct']:.2f} | {_fmt(p['det_mean'], 3)} | "
                             f"{_fmt(p['det_max'], 1)} | {p['n_undetected']} |")
    claim = [c for c in ("ece_pct", "p95_right_pct", "p_wrong_mean_pct", "n_wrong")
             if c in df.columns]
    lines += ["", "## Calibration", "", "![reliability](figures/reliability.png)", "",
              "The paper reads its probabilities as about 50 % where classes are confused and "
              "above 95 % otherwise. Measured per row: the share of right decisions whose class "
              "probability exceeds 95 % (`p95_right_pct`) and the mean class probability of the "
              "wrong ones (`p_wrong_mean_pct`, over `n_wrong` decisions); empty: a row kept "
              "from a run before these columns.", "",
              "| method | " + " | ".join(claim) + " |", "|---" * (len(claim) + 1) + "|"]
    for _, r in df.iterrows():
        cells = [("" if pd.isna(r.get(c)) else (f"{int(r[c])}" if c == "n_wrong"
                                                else f"{float(r[c]):.2f}")) for c in claim]
        lines.append(f"| {r['method']} | " + " | ".join(cells) + " |")
    lines += ["",
              "Files: `table.csv` (every column, hexfdi/report/diagnosers.py docstring), "
              "`sweep.csv`, `figures/`.", "", LEFT_OUT, ""]
    return "\n".join(lines) + "\n"


LEFT_OUT = """## How to use, and what is left out

- **Interface.** A diagnoser is classifier -> rule -> quantifier on the window means
  (`hexfdi/diagnosers/base.py`); a method is one module in `hexfdi/diagnosers/` plus
  `conf/model/<name>.yaml`, found by the name they share (`hexfdi.diagnosers`). Batch
  (`hexfdi.diagnosers.stream.decide_record`) and streaming (`DiagnoserMonitor`) call the same
  per-window step on the monitor's own windows and checks, so they agree bit for bit
  (`tests/diagnosers/test_contract.py`). `model=paper` (`conf/model/paper.yaml`; `default.yaml`
  is its alias) is the train stage's model.json and the monitor's fused kernel.
- **Selecting a method in the stages**: `hexfdi train model=<name>` fits it on the study's
  feature table and writes its bundle as `model.json` (format `hexfdi.diagnoser/1`);
  `hexfdi monitor` decides with it (batch and stdin streaming), so
  `snakemake all --config 'overrides=[model=kofn]' study=<s>` gives that method's Table 4.
  An unknown name is one line, exit 2. This report fits every method itself on the default
  study's table (same code: `hexfdi.train.fit_diagnoser` is the stage's).
- **Local + remote fusion as rows** (`fusion_local`, `fusion_remote`, `fusion_both`,
  `fusion_tip`; `hexfdi/diagnosers/fusion.py`): the paper's perceptron fitted on each feature
  set (strains; IMU accelerations, rates and attitude; both; boom-tip accelerations, window
  means and standard deviations), the argmax rule and the paper's strain quantifier, decided on
  the same windows and scored by the same code as every row. They are rows of this report, not
  `model=<name>` methods of the stages: the train stage's feature table holds strain means only
  (`features.channels`) and the monitor's plausibility limits are one strain vector applied to
  every channel (an accelerometer's -9.8 m/s² is an out-of-range strain to them), so a
  stage-selectable fusion method needs per-channel-kind limits first. Their non-strain channels
  get the sample checks only (NaN, gap, dead channel), and a window the strain path withholds
  is withheld for them too. `python -m hexfdi.diagnosers.fusion` keeps the older
  per-window figure (`fusion.md`).
- **Every rotor a class** and **gust augmentation**: `every_rotor.md`
  (`python -m hexfdi.diagnosers.every_rotor`, the 7-class study on
  `grid=table1_every_rotor`) and the `paper_gust_aug` row (the paper's method trained on
  `grid=table1_gust_aug`, decided on the same test records), README sections below the table.
- **Hyper-parameters** are chosen on a 25 % split of the *training* scenarios by health kind
  (`hexfdi/diagnosers/fitting.py`); the test grid is used for the table and the threshold
  sweep of the sequential rules only (the sweep is a characteristic, its operating point is the
  validation choice).
"""

GENERATED_NOTE = (
    "Generated by `python -m hexfdi.report.diagnosers` ({seconds:.0f} s on a shared 2-core "
    "machine): every method fitted on the study's training table ({n_train} training "
    "records), hyper-parameters chosen on a validation split of the training scenarios only, "
    "decided on the windows of the {n_test} test records as the monitor stage forms them, "
    "scored by hexfdi.monitor.metrics / hexfdi.report.table4 (the code of Table 4). The "
    "`paper` row is the study's model.json and its decisions equal the monitor stage's bit for "
    "bit (checked on every record).")


def main(argv: Sequence[str] | None = None) -> int:
    from hexfdi.config import ConfigError, compose
    from hexfdi.models.bundle import BundleError

    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    args = list(sys.argv[1:] if argv is None else argv)
    methods, only = None, False
    if args and args[0].startswith(("--methods=", "--only=")):
        only = args[0].startswith("--only=")
        methods = [m for m in args.pop(0).split("=", 1)[1].split(",") if m]
    try:
        from hexfdi import diagnosers as registry

        for m in methods or ():
            if m not in row_names():  # an unknown name: one line, exit 2, before any work
                registry.get(m)
        cfg = compose(["grid=table1", *args] if not any(a.startswith("grid=") for a in args)
                      else args)
        return run(cfg, methods, only)
    except (ConfigError, BundleError) as e:
        print(f"hexfdi report.diagnosers: error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())

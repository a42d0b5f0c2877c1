"""The ``report`` stage: Table 4, the paper's figures and an honest analysis of one study.

The only part of the report that reads or writes files or talks to MLflow; what it writes is
computed by :mod:`hexfdi.report` (``table4``/``training``: the tables, ``catalogue``: the figures,
``analysis``: scores, selections and the analysis text, ``rendering``: the files' contents).

Reads (architecture.md, "Study folder"): the index ``paths.index``, every test scenario's
decisions ``paths.monitor_dir/<id>.parquet``, the train stage's ``metrics.json`` and, for the
figures, the records ``paths.sim_dir/<id>.parquet``. Writes into ``paths.report_dir``:

- ``table4.md``, ``table4.csv`` (one row per set: ours, paper, ours − paper) and
  ``scenarios.csv`` (per-scenario numbers);
- ``figures/<name>.png`` and ``.pdf`` for every figure whose scenarios exist, and
  ``figures/captions.json`` ({name: {"figure", "caption"}}) for the Snakemake report labels;
- ``README.md``: the table, the figures with captions, what was skipped and why, and the generated
  honest analysis (sets and scenarios that miss the paper, with numbers and diagnostic figures).

A figure whose scenario is absent (e.g. in the smoke grid) is skipped with a logged note.

Figure-only scenarios (grid phase ``figure``, e.g. Fig. 12a's 5(−i −j +k) gust at an unmodeled
state) are drawn but never scored: Table 4, the analysis and the summary figures use phase
``test`` only (:func:`hexfdi.report.analysis.score_all`). The workflow monitors test records
only, so their decisions are computed here (:func:`figure_decisions`) with the monitor stage's
own functions and the study's trained ``model.json``, exactly as ``hexfdi monitor`` would.
"""

from __future__ import annotations

import json
import logging
import os
import pickle
import signal
import sys
import time
import traceback
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import pandas as pd

from hexfdi.atomic import atomic_path
from hexfdi.config import ConfigError
from hexfdi.io import read_record, read_scenario_meta
from hexfdi.report import catalogue
from hexfdi.report import rendering as rd
from hexfdi.report import table4 as t4
from hexfdi.report import training as tr
from hexfdi.report.analysis import Study, analysis, prepare_index, scenario_meta, score_all

log = logging.getLogger("hexfdi.report")


# --------------------------------------------------------------------------------------------
# reading the study folder
# --------------------------------------------------------------------------------------------


def load_study(index_path: str | os.PathLike, monitor_dir: str | os.PathLike,
               sim_dir: str | os.PathLike) -> Study:
    """Read the index and the decisions of every test scenario (records are read on demand)."""
    index_path = Path(index_path)
    if not index_path.exists():
        raise ConfigError(f"paths.index = '{index_path}' does not exist "
                          "(run `hexfdi scenarios` and the monitor stage first)")
    index = prepare_index(pd.read_parquet(index_path), str(index_path))
    decisions: dict[str, pd.DataFrame] = {}
    metas: dict[str, dict[str, Any]] = {}
    missing = []
    mdir = Path(monitor_dir)
    for r in index.to_dict("records"):
        path = mdir / f"{r['id']}.parquet"
        if not path.exists():
            if r["phase"] == "test":
                missing.append(r["id"])
            continue
        df, meta = read_record(path)
        decisions[r["id"]] = df
        metas[r["id"]] = scenario_meta(r, meta)
    if missing:
        log.warning("%d test scenarios have no decisions in %s (first: %s)", len(missing), mdir,
                    ", ".join(missing[:5]))
    sdir = Path(sim_dir)
    return Study(index, decisions, metas,
                 load_record=lambda sid: read_record(sdir / f"{sid}.parquet")[0],
                 has_record=lambda sid: (sdir / f"{sid}.parquet").exists(),
                 missing_decisions=missing)


def figure_decisions(study: Study, cfg: Any, model_path: str | os.PathLike,
                     sim_dir: str | os.PathLike) -> list[str]:
    """Decisions of the figure-only scenarios (phase ``figure``) that have a record but no
    decisions file, computed in memory as ``hexfdi monitor`` computes them (its
    ``decide_log`` with ``cfg.monitor`` and ``features.stride``); the ids
    added. Nothing happens without a trained model (the figures are then skipped)."""
    from omegaconf import OmegaConf

    from hexfdi.monitor import plausibility
    from hexfdi.monitor import stage as mstage

    sdir = Path(sim_dir)
    rows = [r for r in study.index.to_dict("records")
            if r["phase"] == "figure" and r["id"] not in study.decisions
            and study.has_record(r["id"])]
    if not rows or not Path(model_path).exists():
        return []
    bundle, packed = mstage.load_model(str(model_path), cfg)  # any diagnoser (model=<name>)
    lim = plausibility.limits(cfg)
    added = []
    for r in rows:
        c = OmegaConf.merge(cfg, {"monitor": {"input": str(sdir / f"{r['id']}.parquet")}})
        study.decisions[r["id"]], _, meta, _ = mstage.decide_log(c, bundle, packed, lim)
        study.metas[r["id"]] = scenario_meta(r, meta)
        added.append(str(r["id"]))
    return added


def lost_vehicles(study: Study, sim_dir: str | os.PathLike) -> list[tuple[str, str]]:
    """(id, message) of every scenario whose simulation diverged (metadata ``status``)."""
    out = []
    for sid in study.index["id"]:
        path = Path(sim_dir) / f"{sid}.parquet"
        if path.exists():
            status = read_scenario_meta(path).get("status", "ok")
            if status not in ("ok", None):
                out.append((str(sid), str(status)))
    return out


def benchmarks(study_dir: Path) -> pd.DataFrame:
    """Job counts and wall time per rule from the Snakemake benchmark TSVs
    (``<study_dir>/benchmarks/<rule>/<name>.tsv``, column ``s``); empty if there are none."""
    rows = []
    for f in sorted(Path(study_dir).glob("benchmarks/*/*.tsv")):
        try:
            df = pd.read_csv(f, sep="\t")
        except (OSError, ValueError, pd.errors.ParserError):
            continue
        if "s" in df.columns and len(df):
            rows.append({"rule": f.parent.name, "s": float(df["s"].iloc[-1])})
    if not rows:
        return pd.DataFrame(columns=["rule", "jobs", "total_s", "max_s"])
    g = pd.DataFrame(rows).groupby("rule")["s"]
    return pd.DataFrame({"jobs": g.size(), "total_s": g.sum(), "max_s": g.max()}).reset_index()


def read_metrics(model_dir: str | os.PathLike) -> dict[str, Any] | None:
    """The train stage's metrics.json of a study, or None when the model was not trained."""
    path = Path(model_dir) / "metrics.json"
    if not path.exists():
        return None
    return json.loads(path.read_text(encoding="utf-8"))


def figure_labels(report_dir: str | os.PathLike, name: str) -> dict[str, str]:
    """Labels of one figure for Snakemake's ``report(..., labels=...)`` (from captions.json)."""
    path = Path(report_dir) / "figures" / "captions.json"
    caps = json.loads(path.read_text()) if path.exists() else {}
    c = caps.get(name, {})
    return {"figure": c.get("figure", name), "caption": c.get("caption", "")}


# --------------------------------------------------------------------------------------------
# writing the report
# --------------------------------------------------------------------------------------------


def _write_text(path: Path, text: str) -> None:
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")


def _clear_figures(fig_dir: Path) -> None:
    """Remove the previous run's figures, so no stale diagnostic outlives the miss it showed."""
    if fig_dir.is_dir():
        for f in fig_dir.iterdir():
            if f.is_file() and f.suffix in (".png", ".pdf", ".json"):
                f.unlink()


def figure_saver(report_dir: Path) -> catalogue.Save:
    """The ``save`` of the catalogue and the analysis: a figure's PNG and PDF written
    atomically into ``report_dir/figures/``; returns the report-relative files."""
    def save(fig: Any, name: str) -> list[str]:
        (report_dir / "figures").mkdir(parents=True, exist_ok=True)
        files = rd.figure_files(name)
        for rel, (_, data) in zip(files, rd.figure_bytes(fig), strict=True):
            with atomic_path(report_dir / rel) as tmp:  # a killed run's temp is swept at start
                tmp.write_bytes(data)
        return files
    return save


def _die_with(parent: int) -> None:
    """In a forked child: be killed when ``parent`` dies (Linux ``PR_SET_PDEATHSIG``), so a
    report killed mid-run (kill -9, a cancelled job) leaves no child drawing beside its rerun;
    elsewhere an orphan only finishes writing the same files, atomically."""
    try:
        import ctypes

        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(1, int(signal.SIGKILL), 0, 0, 0)  # 1 = PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        return
    if os.getppid() != parent:  # the parent died before the request took effect
        os._exit(1)


class _Done:
    """The result of ``fn()`` run in this process (:func:`in_child` without a fork)."""

    def __init__(self, value: Any) -> None:
        self.value = value

    def __call__(self) -> Any:
        return self.value

    def cancel(self) -> None:
        pass


class _Child:
    """A forked child running ``fn()`` (:func:`in_child`): call it to wait for the result,
    ``cancel()`` it when the parent gives up (it is killed and reaped)."""

    def __init__(self, pid: int, fd: int) -> None:
        self.pid, self.fd = pid, fd

    def _reap(self) -> int:
        os.close(self.fd)
        return os.waitpid(self.pid, 0)[1]

    def cancel(self) -> None:
        try:
            os.kill(self.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        self._reap()

    def __call__(self) -> Any:
        with os.fdopen(os.dup(self.fd), "rb") as fh:
            data = fh.read()
        code = self._reap()
        try:
            ok, *value = pickle.loads(data)
        except Exception:  # nothing, or a partial payload: the child died
            raise RuntimeError(f"report: the figure process ended without a result (wait "
                               f"status {code})") from None
        if ok:
            return value[0]
        kind, message, trace = value
        log.error("the figure process failed:\n%s", trace)
        if kind == "ConfigError":
            raise ConfigError(message)
        raise RuntimeError(f"report: drawing in the figure process failed: {kind}: {message}")


def in_child(fn: Callable[[], Any]) -> _Child | _Done:
    """Start ``fn()`` in a forked child process; the returned object, called, waits for it and
    returns its (pickled) result, or raises its error (a ConfigError as itself, anything else
    as a RuntimeError naming it; the child's traceback is logged). ``cancel()`` kills and
    reaps the child when the parent fails before waiting. The child writes its own files
    (atomically, as the parent would), dies with the parent (:func:`_die_with`) and leaves by
    ``os._exit``, so nothing of the parent's runs twice. Forks on Linux only (macOS's system
    libraries are not fork-safe); elsewhere, or with ``HEXFDI_REPORT_PROCESSES=1``, ``fn``
    runs here, at once."""
    if not sys.platform.startswith("linux") or os.environ.get("HEXFDI_REPORT_PROCESSES") == "1":
        return _Done(fn())
    r, w = os.pipe()
    parent = os.getpid()
    pid = os.fork()
    if pid == 0:  # the child
        status = 0
        try:
            os.close(r)
            _die_with(parent)
            try:
                payload = pickle.dumps((True, fn()))
            except BaseException as e:  # noqa: BLE001 - reported to the parent, which raises
                payload = pickle.dumps((False, type(e).__name__, str(e), traceback.format_exc()))
                status = 1
            with os.fdopen(w, "wb") as fh:
                fh.write(payload)
        finally:
            os._exit(status)
    os.close(w)
    return _Child(pid, r)


def run(cfg: Any) -> int:
    """``hexfdi report``: Table 4, figures, README for the study named by ``cfg.study``."""
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    t0 = time.perf_counter()
    paths = cfg.paths
    out = Path(paths.report_dir)
    fig_dir = out / "figures"
    study = load_study(paths.index, paths.monitor_dir, paths.sim_dir)
    figure_decisions(study, cfg, Path(paths.model_dir) / "model.json", paths.sim_dir)
    scored = score_all(study)
    if not scored.scenarios:
        raise ConfigError(f"paths.monitor_dir = '{paths.monitor_dir}': no decisions of any test "
                          "scenario (run the monitor stage first)")
    _clear_figures(fig_dir)
    table = t4.aggregate(scored)
    table_md = t4.to_markdown(table)
    _write_text(out / "table4.md", table_md)
    _write_text(out / "table4.csv", t4.to_csv(table))
    _write_text(out / "scenarios.csv", rd.scenarios_csv(scored))
    window, stride = float(cfg.features.window), float(cfg.features.stride)
    by_id = {s.id: s for s in scored.scenarios}
    save = figure_saver(out)
    # the paper's figures in a second process while this one draws the rest: the report is the
    # study's last job, alone on the machine, and drawing is most of it (docs/timings.md)
    paper = in_child(lambda: catalogue.paper_figures(study, by_id, save, window, stride))
    try:
        summary = catalogue.summary_figures(scored, save)
        analysis_md, diag = analysis(study, table, scored, save, window, stride,
                                     lost=lost_vehicles(study, paths.sim_dir))
    except BaseException:
        paper.cancel()  # no child left drawing into a report that failed
        raise
    figs = paper() + summary + diag
    _write_text(fig_dir / "captions.json", rd.captions_json(figs))
    seconds = time.perf_counter() - t0
    command = f"hexfdi report study={cfg.study}"
    text = rd.readme(str(cfg.study), table_md, figs, analysis_md, study.missing_decisions,
                     command, seconds, rd.benchmark_md(benchmarks(Path(paths.study_dir))),
                     tr.to_markdown(read_metrics(paths.model_dir)))
    _write_text(out / "README.md", text)
    log.info("report: %d scenarios, %d sets, %d figures (%d skipped) in %.1f s -> %s",
             len(scored.scenarios), len(table), sum(bool(f.files) for f in figs),
             sum(not f.files for f in figs), seconds, out)
    _track(cfg, out, figs, t4.metrics_for_logging(table))
    return 0


def _track(cfg: Any, out: Path, figs: Sequence[rd.FigureResult], metrics: dict[str, float]
           ) -> None:
    if not bool(cfg.tracking.enabled):
        return
    try:
        from hexfdi import tracking
    except ImportError:
        log.warning("hexfdi.tracking is not available: the report is not logged to MLflow")
        return
    files = [out / "table4.md", out / "table4.csv", out / "scenarios.csv", out / "README.md"]
    files += [out / f for fr in figs for f in fr.files]
    # counts (undetected scenarios) are params, not metric bars
    counts = {k: int(v) for k, v in metrics.items() if k.endswith(".n_undetected")}
    metrics = {k: v for k, v in metrics.items() if k not in counts}
    try:  # the train run that made the scored model (model.json provenance): the report's parent
        model = json.loads((Path(cfg.paths.model_dir) / "model.json").read_text())
        train_run = (model.get("provenance") or {}).get("mlflow_run_id") or None
    except (OSError, ValueError):
        train_run = None
    tracking.log_report(cfg, files, metrics, params=counts, train_run_id=train_run)

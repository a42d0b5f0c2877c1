"""The ``report`` stage: Table 4, the paper's figures and an honest analysis of one study.

Reads (architecture.md, "Study folder"): the index ``paths.index``, every test scenario's
decisions ``paths.monitor_dir/<id>.parquet`` and, for the figures, the records
``paths.sim_dir/<id>.parquet``. Writes into ``paths.report_dir``:

- ``table4.md``, ``table4.csv`` (one row per set: ours, paper, ours − paper) and
  ``scenarios.csv`` (per-scenario numbers);
- ``figures/<name>.png`` and ``.pdf`` for every figure whose scenarios exist, and
  ``figures/captions.json`` ({name: {"figure", "caption"}}) for the Snakemake report labels;
- ``README.md``: the table, the figures with captions, what was skipped and why, and the generated
  honest analysis (sets and scenarios that miss the paper, with numbers and diagnostic figures).

A figure whose scenario is absent (e.g. in the smoke grid) is skipped with a logged note.

Figure-only scenarios (grid phase ``figure``, e.g. Fig. 12a's 5(−i −j +k) gust at an unmodeled
state) are drawn but never scored: Table 4, the analysis and the summary figures use phase
``test`` only (:func:`score_all`). The workflow monitors test records only, so their decisions
are computed here (:func:`figure_decisions`) with the monitor stage's own functions and the
study's trained ``model.json``, exactly as ``hexfdi monitor`` would.
"""

from __future__ import annotations

import json
import logging
import math
import os
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from hexfdi.atomic import atomic_path
from hexfdi.config import ConfigError
from hexfdi.report import figures as fg
from hexfdi.report import table4 as t4
from hexfdi.report import training as tr

log = logging.getLogger("hexfdi.report")

GUST_TRAIN = 5.0 * math.sqrt(3.0)  # 8.66 m/s: 5(±i ±j ±k), mission.md §2
# The paper's gust vectors are the opposite of the air's velocity: its "10(−i)" gust (Fig. 11b,
# 15: less nose-down pitch, rotor 1 faster, rotor 4 slower) is what air moving along +x produces
# here, where sim.gust.direction is the direction the air moves (earth axes).
PAPER_I = (1, 0, 0)
REF_STATE = (5.5, 2.5)  # paper Fig. 11a text: "5.5 m/s and 2.5 kg"; Fig. 15 text: 5.5 m/s
MAX_DIAGNOSTICS = 6
MAX_LISTED = 25


# --------------------------------------------------------------------------------------------
# the study on disk
# --------------------------------------------------------------------------------------------


def _vec(x: Any) -> np.ndarray | None:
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


def _id_column(index: pd.DataFrame) -> str:
    for c in ("id", "scenario_id"):
        if c in index.columns:
            return c
    raise ConfigError(f"paths.index: the scenario index has no 'id' column "
                      f"(columns: {list(index.columns)})")


@dataclass
class Study:
    """The index, the decisions of the test scenarios, and lazily read records."""

    index: pd.DataFrame  # one row per scenario, 'id' column, 'states' and 'set' added
    decisions: dict[str, pd.DataFrame]
    metas: dict[str, dict[str, Any]]
    sim_dir: Path
    missing_decisions: list[str] = field(default_factory=list)
    _records: dict[str, pd.DataFrame | None] = field(default_factory=dict)

    def record(self, sid: str) -> pd.DataFrame | None:
        if sid not in self._records:
            path = self.sim_dir / f"{sid}.parquet"
            self._records[sid] = _read(path)[0] if path.exists() else None
        return self._records[sid]

    def row(self, sid: str) -> dict[str, Any]:
        return self.index.loc[self.index["id"] == sid].iloc[0].to_dict()


def _read(path: Path) -> tuple[pd.DataFrame, dict[str, Any]]:
    from hexfdi.io import read_record

    return read_record(path)


def load_study(index_path: str | os.PathLike, monitor_dir: str | os.PathLike,
               sim_dir: str | os.PathLike) -> Study:
    """Read the index and the decisions of every test scenario (records are read on demand)."""
    index_path = Path(index_path)
    if not index_path.exists():
        raise ConfigError(f"paths.index = '{index_path}' does not exist "
                          "(run `hexfdi scenarios` and the monitor stage first)")
    index = pd.read_parquet(index_path)
    idc = _id_column(index)
    index = index.rename(columns={idc: "id"}) if idc != "id" else index.copy()
    index["id"] = index["id"].astype(str)
    for col, default in (("phase", "test"), ("turbulence", "severe"), ("label", ""),
                         ("rotor", 0), ("degradation", 0.0), ("gust_magnitude", 0.0)):
        if col not in index.columns:
            index[col] = default
    for col in ("health", "speed", "weight"):
        if col not in index.columns:
            raise ConfigError(f"paths.index = '{index_path}' lacks the column '{col}'")
    train = t4.train_states(index)
    index["states"] = [t4.states_of(r, train) for r in index.to_dict("records")]
    index["set"] = [t4.set_key(r, train) for r in index.to_dict("records")]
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
        df, meta = _read(path)
        decisions[r["id"]] = df
        metas[r["id"]] = {**{k: r[k] for k in r if k not in ("states", "set")}, **meta}
    if missing:
        log.warning("%d test scenarios have no decisions in %s (first: %s)", len(missing), mdir,
                    ", ".join(missing[:5]))
    return Study(index, decisions, metas, Path(sim_dir), missing)


def figure_decisions(study: Study, cfg: Any, model_path: str | os.PathLike) -> list[str]:
    """Decisions of the figure-only scenarios (phase ``figure``) that have a record but no
    decisions file, computed in memory as ``hexfdi monitor`` computes them (its
    ``decide_log`` with ``cfg.monitor`` and ``features.stride``); the ids
    added. Nothing happens without a trained model (the figures are then skipped)."""
    from omegaconf import OmegaConf

    from hexfdi.monitor import plausibility
    from hexfdi.monitor import stage as mstage

    rows = [r for r in study.index.to_dict("records")
            if r["phase"] == "figure" and r["id"] not in study.decisions
            and (study.sim_dir / f"{r['id']}.parquet").exists()]
    if not rows or not Path(model_path).exists():
        return []
    bundle, packed = mstage.load_model(str(model_path), cfg)  # any diagnoser (model=<name>)
    lim = plausibility.limits(cfg)
    added = []
    for r in rows:
        c = OmegaConf.merge(cfg, {"monitor": {"input": str(study.sim_dir / f"{r['id']}.parquet")}})
        study.decisions[r["id"]], _, meta, _ = mstage.decide_log(c, bundle, packed, lim)
        study.metas[r["id"]] = {**{k: r[k] for k in r if k not in ("states", "set")}, **meta}
        added.append(str(r["id"]))
    return added


# --------------------------------------------------------------------------------------------
# scenario selection for the figures
# --------------------------------------------------------------------------------------------


def _parallel(a: np.ndarray | None, b: Sequence[float]) -> bool:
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
        if need_record and not (study.sim_dir / f"{r['id']}.parquet").exists():
            continue
        rank_dir = 0
        if directions is not None:
            v = _vec(r.get("gust_direction"))
            hits = [i for i, d in enumerate(directions) if _parallel(v, d)]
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


def _state(r: Mapping[str, Any]) -> str:
    return f"{float(r['speed']):g} m/s, {float(r['weight']):g} kg"


def _gust_text(r: Mapping[str, Any]) -> str:
    v = _vec(r.get("gust_direction"))
    mag = float(r.get("gust_magnitude") or 0.0)
    if v is None:
        return f"{mag:g} m/s gust"
    u = v / np.linalg.norm(v)
    comps = " ".join(f"{c:+.2g}{a}" for c, a in zip(u, "ijk", strict=True) if abs(c) > 1e-9)
    return f"{mag:.3g} m/s gust along ({comps})"


def _conditions(r: Mapping[str, Any]) -> str:
    parts = [f"`{r['id']}` ({r['phase']})", _state(r), f"{r['states']} states"]
    if r["health"] == "gust":
        parts.append(_gust_text(r))
    elif str(r["health"]).startswith("rotor"):
        parts.append(f"{r['health']} d = {float(r['degradation']) * 100:g} %")
    parts.append(f"{r['turbulence']} turbulence")
    return ", ".join(parts)


def _gust_events(r: Mapping[str, Any], meta: Mapping[str, Any] | None = None) -> tuple[float, ...]:
    """Gust start and end (s): 1-cosine from 2 s, 2 s rise, 2 s hold, 2 s fall (mission.md §1)."""
    if r["health"] != "gust":
        return ()
    cfg = (meta or {}).get("gust") if isinstance((meta or {}).get("gust"), Mapping) else None
    start = float(cfg.get("start", 2.0)) if cfg else 2.0
    length = sum(float(cfg.get(k, 2.0)) for k in ("rise", "hold", "fall")) if cfg else 6.0
    return (start, start + length)


def _onset(r: Mapping[str, Any], meta: Mapping[str, Any] | None) -> float | None:
    if not str(r["health"]).startswith("rotor"):
        return None
    for src in (meta or {}, r):
        v = src.get("onset")
        if v is not None and not (isinstance(v, float) and math.isnan(v)):
            return float(v)
    return 2.0  # mission.md §1: faults begin at t = 2 s


# --------------------------------------------------------------------------------------------
# figures
# --------------------------------------------------------------------------------------------


@dataclass
class FigureResult:
    name: str
    figure: str  # "Fig. 5" etc.
    caption: str
    files: list[str] = field(default_factory=list)  # relative to the report dir
    skipped: str = ""  # reason when not produced


def window_means(record: pd.DataFrame, window: float, stride: float) -> pd.DataFrame:
    """Trailing window means of the 6 strains at the monitor's decision times (features)."""
    from hexfdi.features import infer_fs, window_features

    t = record["t"].to_numpy(np.float64)
    cols = [c for c in fg.STRAIN_COLUMNS if c in record.columns]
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
    onset = _onset(r, meta)
    det = None
    if score is not None and score.detected and onset is not None:
        det = onset + score.detection_time
    return fg.MonitorTrace(window_means(rec, window, stride), dec, title, onset=onset,
                          true_d=float(r["degradation"]) if onset is not None else None,
                          detection=det, events=_gust_events(r, meta))


@dataclass(frozen=True)
class _Spec:
    name: str
    figure: str
    paper_caption: str
    build: Callable[..., tuple[Any, str] | None]  # -> (Figure, conditions text) or None
    wanted: str  # the conditions the paper's caption names


def _fig05(study: Study, **_: Any):
    panels, used = [], []
    for s, w in ((4.0, 2.0), (4.0, 4.0), (8.0, 2.0), (8.0, 4.0)):
        r = find(study, health="healthy", turbulence="severe", state=(s, w),
                 phases=("train", "test"), exclude=[u["id"] for u in used])
        if r is None or (float(r["speed"]), float(r["weight"])) != (s, w):
            continue
        used.append(r)
        panels.append(fg.StrainPanel(study.record(r["id"]), f"{_state(r)} (severe turbulence)"))
    if not panels:
        return None
    return (fg.fig_strains(panels, suptitle="Healthy flight, severe turbulence"),
            "; ".join(_conditions(r) for r in used))


def _fig06(study: Study, **_: Any):
    ix = study.index
    cand = ix[(ix["health"] == "gust") & ((ix["gust_magnitude"].astype(float) - GUST_TRAIN).abs()
                                          < 0.05)].sort_values(["speed", "weight", "id"])
    used, seen_states, seen_dirs = [], set(), []
    for r in cand.to_dict("records"):
        v = _vec(r.get("gust_direction"))
        st = (float(r["speed"]), float(r["weight"]))
        if st in seen_states or any(_parallel(v, d) for d in seen_dirs):
            continue
        if not (study.sim_dir / f"{r['id']}.parquet").exists():
            continue
        used.append(r)
        seen_states.add(st)
        if v is not None:
            seen_dirs.append(v)
        if len(used) == 4:
            break
    if not used:
        return None
    panels = [fg.StrainPanel(study.record(r["id"]), f"{_state(r)}, {_gust_text(r)}",
                            _gust_events(r, study.metas.get(r["id"]))) for r in used]
    return (fg.fig_strains(panels, suptitle="Healthy flight under 8.67 m/s gusts"),
            "; ".join(_conditions(r) for r in used))


def _fault_strains(study: Study, rotor: int, state: tuple[float, float],
                   degradations: Sequence[float]):
    panels, used = [], []
    for d in degradations:
        r = find(study, health=f"rotor{rotor}", degradation=d, state=state,
                 phases=("train", "test"))
        if r is None:
            continue
        used.append(r)
        panels.append(fg.StrainPanel(study.record(r["id"]),
                                    f"rotor {rotor}, d = {d * 100:g} %, {_state(r)}",
                                    (_onset(r, study.metas.get(r["id"])) or 2.0,)))
    if not panels:
        return None
    return (fg.fig_strains(panels, ncols=1, suptitle=f"Rotor {rotor} faults"),
            "; ".join(_conditions(r) for r in used))


def _monitor_fig(study: Study, r: Mapping[str, Any] | None, window: float, stride: float,
                 scores: Mapping[str, t4.ScenarioScore], title: str):
    if r is None:
        return None
    tr = monitor_trace(study, r, window, stride, scores.get(r["id"]), title)
    if tr is None:
        return None
    return fg.fig_monitor(tr), _conditions(r)


def _attitude_fig(study: Study, gust: Mapping[str, Any] | None, angle: str, velocity: str,
                  title: str):
    if gust is None:
        return None
    rec = study.record(gust["id"])
    traces = [(rec, f"{_gust_text(gust)}")]
    base = find(study, health="healthy", turbulence=str(gust["turbulence"]),
                state=(float(gust["speed"]), float(gust["weight"])), phases=("test", "train"),
                phase_first=False)
    text = _conditions(gust)
    if base is not None:
        b = study.record(base["id"])
        tmax = float(rec["t"].max())
        traces.append((b[b["t"] <= tmax + 1e-9], f"no gust ({_state(base)})"))
        text += f"; reference without gust: {_conditions(base)}"
    return (fg.fig_attitude(traces, angle=angle, velocity=velocity,
                           events=_gust_events(gust, study.metas.get(gust["id"])),
                           title=f"{title}, {_state(gust)}"), text)


SPECS: tuple[_Spec, ...] = (
    _Spec("fig05_healthy_strains", "Fig. 5",
          "Healthy flight strain signals under various forward speed and gross weight "
          "configurations.", _fig05, "healthy, severe turbulence, (4, 8) m/s × (2, 4) kg"),
    _Spec("fig06_gust_strains", "Fig. 6",
          "Healthy flight strain signals under 8.67 m/s gusts from various directions under "
          "different operating conditions; black dashed lines: gust start and end.", _fig06,
          "8.67 m/s gusts, various directions and flight states"),
    _Spec("fig07_rotor1_strains", "Fig. 7",
          "Out-of-plane strain at each boom root under 50 % (top) and 90 % (bottom) degradation "
          "of rotor 1; black dashed line: fault onset.",
          lambda study, **_: _fault_strains(study, 1, (6.0, 3.0), (0.5, 0.9)),
          "rotor 1, d = 50 % and 90 %, 6 m/s, 3 kg"),
    _Spec("fig08_rotor2_strains", "Fig. 8",
          "Out-of-plane strain at each boom root under 20 % (top) and 100 % (bottom) degradation "
          "of rotor 2; black dashed line: fault onset.",
          lambda study, **_: _fault_strains(study, 2, (7.0, 4.0), (0.2, 1.0)),
          "rotor 2, d = 20 % and 100 %, 7 m/s, 4 kg"),
    _Spec("fig11a_monitor_healthy_light", "Fig. 11a",
          "Online diagnosis of a healthy flight under light turbulence.",
          lambda study, w, s, sc, **_: _monitor_fig(
              study, find(study, health="healthy", turbulence="light", need_decisions=True),
              w, s, sc, "healthy, light turbulence"),
          "healthy, light turbulence, 5.5 m/s, 2.5 kg"),
    _Spec("fig11b_monitor_gust10", "Fig. 11b",
          "Online diagnosis of a healthy flight with a gust of 10(−i) m/s.",
          lambda study, w, s, sc, **_: _monitor_fig(
              study, find(study, health="gust", gust_magnitude=10.0, directions=[PAPER_I],
                          need_decisions=True), w, s, sc, "healthy, gust 10(−i) m/s"),
          "gust 10(−i) m/s (paper) = air moving along +x, unmodeled state (5.5 m/s)"),
    _Spec("fig12a_monitor_gust8.67", "Fig. 12a",
          "Online diagnosis of a healthy flight with a gust of 5(−i −j +k) m/s.",
          lambda study, w, s, sc, **_: _monitor_fig(
              study, find(study, health="gust", gust_magnitude=GUST_TRAIN,
                          directions=[(1, 1, -1)], phases=("figure", "test", "train"),
                          need_decisions=True),
              w, s, sc, "healthy, gust 5(−i −j +k) m/s"),
          "gust 5(−i −j +k) m/s (paper) = air along (+1, +1, −1), unmodeled state "
          "(the figure-only scenario, not scored in Table 4)"),
    _Spec("fig12b_monitor_rotor1_80", "Fig. 12b",
          "Online diagnosis of 80 % degradation of rotor 1: window means (top; black dashed: "
          "onset), decisions with 95 % intervals, true d (grey) and detection (brown) below.",
          lambda study, w, s, sc, **_: _monitor_fig(
              study, find(study, health="rotor1", degradation=0.8, states="unmodeled",
                          need_decisions=True), w, s, sc, "rotor 1, d = 80 %"),
          "rotor 1, d = 80 %, unmodeled state"),
    _Spec("fig13a_monitor_rotor2_60", "Fig. 13a",
          "Online diagnosis of 60 % degradation of rotor 2.",
          lambda study, w, s, sc, **_: _monitor_fig(
              study, find(study, health="rotor2", degradation=0.6, states="unmodeled",
                          need_decisions=True), w, s, sc, "rotor 2, d = 60 %"),
          "rotor 2, d = 60 %, unmodeled state"),
    _Spec("fig13b_monitor_rotor6_20", "Fig. 13b",
          "Online diagnosis of 20 % degradation of rotor 6.",
          lambda study, w, s, sc, **_: _monitor_fig(
              study, find(study, health="rotor6", degradation=0.2, states="unmodeled",
                          need_decisions=True), w, s, sc, "rotor 6, d = 20 %"),
          "rotor 6, d = 20 %, unmodeled state"),
    _Spec("fig15_pitch_gust", "Fig. 15",
          "Change in longitudinal dynamics (pitch angle, forward speed) in response to a 10 m/s "
          "gust from the direction of flight, against the same flight without gust.",
          lambda study, **_: _attitude_fig(
              study, find(study, health="gust", gust_magnitude=10.0, directions=[PAPER_I]),
              "theta", "u", "Longitudinal response"),
          "gust 10(−i) m/s (paper) = air moving along +x, at 5.5 m/s"),
    _Spec("fig16_roll_gust", "Fig. 16",
          "Change in lateral dynamics (roll angle, lateral speed) in response to an 8.67 m/s gust "
          "with a sideways component, against the same flight without gust.",
          lambda study, **_: _attitude_fig(
              study, find(study, health="gust", gust_magnitude=GUST_TRAIN,
                          directions=[(-1, -1, 1), (-1, 1, 1), (1, -1, 1), (1, 1, 1),
                                      (-1, -1, -1), (-1, 1, -1), (1, -1, -1), (1, 1, -1)]),
              "phi", "v", "Lateral response"),
          "8.67 m/s gust with a sideways component, 5(−i −j +k) preferred"),
)


def _save(fig: Any, out_dir: Path, name: str) -> list[str]:
    import matplotlib.pyplot as plt

    out_dir.mkdir(parents=True, exist_ok=True)
    files = []
    for ext, kw in (("png", {"dpi": 150}), ("pdf", {})):
        path = out_dir / f"{name}.{ext}"
        with atomic_path(path) as tmp:  # a killed run's temp is swept at the next start
            fig.savefig(tmp, format=ext, **kw)
        files.append(f"figures/{path.name}")
    plt.close(fig)
    return files


def paper_figures(study: Study, scores: Mapping[str, t4.ScenarioScore], out_dir: Path,
                  window: float, stride: float) -> list[FigureResult]:
    """Every figure of SPECS whose scenarios the study has; the others are skipped with a note."""
    results = []
    for spec in SPECS:
        res = FigureResult(spec.name, spec.figure, spec.paper_caption)
        try:
            built = spec.build(study, w=window, s=stride, sc=scores)
        except (KeyError, ValueError) as e:  # a record lacking a column the figure needs
            built = None
            res.skipped = f"could not be drawn: {e}"
        if built is None:
            res.skipped = res.skipped or (f"no scenario in the study matches the paper's "
                                          f"conditions ({spec.wanted})")
            log.info("%s skipped: %s", spec.figure, res.skipped)
        else:
            fig, used = built
            res.caption = (f"{spec.paper_caption} Paper's conditions: {spec.wanted}. "
                           f"Used: {used}.")
            res.files = _save(fig, out_dir, spec.name)
        results.append(res)
    return results


# --------------------------------------------------------------------------------------------
# summary figures over all test decisions
# --------------------------------------------------------------------------------------------


def confusion_counts(annotated: pd.DataFrame) -> tuple[np.ndarray, int]:
    """Counts[true, decided] over the classes (0, 1, 2, 6) and the number of withheld decisions."""
    classes = list(fg.CLASSES)
    counts = np.zeros((len(classes), len(classes)), dtype=np.int64)
    if annotated.empty:
        return counts, 0
    scored = annotated[~annotated["withheld"].astype(bool)]
    pairs = scored.groupby(["true_label", "label"]).size()
    for (tk, dk), n in pairs.items():
        if int(tk) in classes and int(dk) in classes:
            counts[classes.index(int(tk)), classes.index(int(dk))] += int(n)
    return counts, int(annotated["withheld"].astype(bool).sum())


def summary_figures(scored: t4.Scored, out_dir: Path) -> list[FigureResult]:
    """Confusion matrix, detection time by rotor and degradation, d̂ against d."""
    res = []
    ids = [s.id for s in scored.scenarios]
    counts, withheld = confusion_counts(scored.annotated)
    r = FigureResult("confusion_matrix", "Confusion matrix",
                     f"Confusion matrix of all {int(counts.sum())} test decisions of "
                     f"{len(ids)} scenarios (rows: true class — healthy before the onset and on "
                     f"healthy/gust records, the faulty rotor from the onset on; columns: decided "
                     f"class; cells: % of the row and count). Withheld decisions "
                     f"({withheld}) are left out.")
    if counts.sum():
        r.files = _save(fg.fig_confusion(counts, title="All test decisions"), out_dir, r.name)
    else:
        r.skipped = "no test decisions"
    res.append(r)

    faults = [s for s in scored.scenarios if s.detected is not None]
    r = FigureResult("detection_time", "Detection time",
                     "Detection time of every fault test scenario by rotor and degradation "
                     "(small markers: scenarios; large open markers: mean per degradation; "
                     "triangles at the top: faults never detected; dotted: the paper's maximum "
                     "0.3 s).")
    if faults:
        det = pd.DataFrame({"rotor": [s.rotor for s in faults],
                            "degradation": [s.degradation for s in faults],
                            "detection_time": [s.detection_time if s.detected else math.nan
                                               for s in faults]})
        r.files = _save(fg.fig_detection(det, title="Fault detection time"), out_dir, r.name)
    else:
        r.skipped = "no fault test scenarios"
    res.append(r)

    a = scored.annotated
    pts = pd.DataFrame()
    if not a.empty and "d_hat" in a.columns:
        q = a[a["quantified"].astype(bool)]
        pts = pd.DataFrame({"rotor": q["true_label"].astype(int), "d_true": q["true_d"],
                            "d_hat": q["d_hat"], "d_low": q["d_low"], "d_high": q["d_high"]})
    r = FigureResult("dhat_vs_d", "d̂ against d",
                     "Estimated against true degradation for every correctly classified fault "
                     "decision after detection (dots, jittered in d), with the mean estimate and "
                     "the mean 95 % interval per true degradation; dashed: d̂ = d.")
    if not pts.empty:
        r.files = _save(fg.fig_dhat(pts, title="Fault quantification"), out_dir, r.name)
    else:
        r.skipped = "no quantified fault decisions"
    res.append(r)
    return res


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
        pcol = fg.PROB_COLUMNS.get(k)
        p = float(w.loc[w["label"] == k, pcol].mean()) if pcol in w.columns else math.nan
        span = f"at {t[0]:.1f} s" if t.size == 1 else f"in {t.min():.1f}–{t.max():.1f} s"
        parts.append(f"{int(wrong.sum())} wrong decision{'s' if t.size > 1 else ''} {span}, "
                     f"{'mostly ' if len(chosen) > 1 else ''}'{fg.CLASS_NAMES.get(k, k)}' "
                     f"({int(chosen.iloc[0])}, mean P = {p:.2f})")
        onset = _onset(row, meta)
        ev = _gust_events(row, meta)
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


def _miss_summary(misses: Sequence[tuple[float, t4.ScenarioScore, str]]) -> list[str]:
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


def lost_vehicles(study: Study) -> list[tuple[str, str]]:
    """(id, message) of every scenario whose simulation diverged (metadata ``status``)."""
    from hexfdi.io import read_scenario_meta

    out = []
    for sid in study.index["id"]:
        path = study.sim_dir / f"{sid}.parquet"
        if path.exists():
            status = read_scenario_meta(path).get("status", "ok")
            if status not in ("ok", None):
                out.append((str(sid), str(status)))
    return out


def analysis(study: Study, table: pd.DataFrame, scored: t4.Scored, out_dir: Path,
             window: float, stride: float) -> tuple[str, list[FigureResult]]:
    """The README's honest-analysis section and its diagnostic figures."""
    lines = ["## Honest analysis: where this study misses the paper", ""]
    lost = lost_vehicles(study)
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
    lines += ["### Scenarios", ""] + _miss_summary(misses)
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
                files = _save(fg.fig_diagnostic(tr), out_dir, name)
                diag.append(FigureResult(name, f"Diagnostic {s.id}",
                                         f"Why {s.id} misses ({reasons}): window-mean strains, "
                                         f"class probabilities and decisions. "
                                         f"{_conditions(r)}.", files))
                link = f"[{name}]({files[0]})"
        lines.append(f"| `{s.id}` | {t4.set_title(s.set_key)} | {_state(r)}, "
                     f"d = {s.degradation * 100:g} % | {reasons} | {why(study, scored, s, window)} "
                     f"| {link} |")
    return "\n".join(lines) + "\n", diag


# --------------------------------------------------------------------------------------------
# README and the stage
# --------------------------------------------------------------------------------------------


def benchmarks(study_dir: Path) -> pd.DataFrame:
    """Job counts and wall time per rule from the Snakemake benchmark TSVs
    (``<study_dir>/benchmarks/<rule>/<name>.tsv``, column ``s``); empty if there are none."""
    rows = []
    for f in sorted(study_dir.glob("benchmarks/*/*.tsv")):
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


def _benchmark_md(bench: pd.DataFrame) -> str:
    if bench.empty:
        return ""
    lines = ["Measured job wall times (Snakemake `benchmark:` files of this study):", "",
             "| rule | jobs | total (s) | longest job (s) |", "|---|---|---|---|"]
    for r in bench.itertuples():
        lines.append(f"| {r.rule} | {r.jobs} | {r.total_s:.0f} | {r.max_s:.1f} |")
    lines.append(f"| all | {int(bench['jobs'].sum())} | {bench['total_s'].sum():.0f} | |")
    return "\n".join(lines) + "\n"


def readme(study_name: str, table_md: str, figs: Sequence[FigureResult], analysis_md: str,
           missing: Sequence[str], command: str, seconds: float, bench: str,
           training_md: str = "") -> str:
    made = [f for f in figs if f.files]
    skipped = [f for f in figs if not f.files]
    out = [f"# hexfdi study report: `{study_name}`", "",
           "Reproduction of Table 4 and the figures of the seed paper (Dutta et al., online "
           "probabilistic rotor fault diagnosis from boom strain). Definitions: "
           "`hexfdi/monitor/metrics.py` (the paper's §IV–V, Table 4); code: `hexfdi/report/`.", "",
           f"Generated by `{command}`; the report stage took {seconds:.1f} s.", ""]
    if bench:
        out += [bench]
    if missing:
        out += [f"**Incomplete:** {len(missing)} test scenarios had no decisions and are not in "
                f"the table: {', '.join(f'`{m}`' for m in missing[:20])}"
                f"{' …' if len(missing) > 20 else ''}.", ""]
    out += [table_md.replace("## Table", "### Table"), ""]
    if training_md:
        out += [training_md, ""]
    out += ["## Figures", ""]
    for f in made:
        png = next(x for x in f.files if x.endswith(".png"))
        out += [f"### {f.figure}", "", f"![{f.figure}]({png})", "", f"*{f.caption}*", ""]
    if skipped:
        out += ["### Not produced", ""]
        out += [f"- {f.figure} (`{f.name}`): {f.skipped}" for f in skipped] + [""]
    out += [analysis_md]
    return "\n".join(out)


def _write_text(path: Path, text: str) -> None:
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")


def _clear_figures(fig_dir: Path) -> None:
    """Remove the previous run's figures, so no stale diagnostic outlives the miss it showed."""
    if fig_dir.is_dir():
        for f in fig_dir.iterdir():
            if f.is_file() and f.suffix in (".png", ".pdf", ".json"):
                f.unlink()


def score_all(study: Study) -> t4.Scored:
    """Scores of every test scenario that has decisions (hexfdi.monitor.metrics); training and
    figure-only scenarios are never scored."""
    records = [(study.decisions[r["id"]], study.metas[r["id"]], r["set"])
               for r in study.index.to_dict("records")
               if r["phase"] == "test" and r["id"] in study.decisions]
    return t4.score(records)


def figure_labels(report_dir: str | os.PathLike, name: str) -> dict[str, str]:
    """Labels of one figure for Snakemake's ``report(..., labels=...)`` (from captions.json)."""
    path = Path(report_dir) / "figures" / "captions.json"
    caps = json.loads(path.read_text()) if path.exists() else {}
    c = caps.get(name, {})
    return {"figure": c.get("figure", name), "caption": c.get("caption", "")}


def run(cfg: Any) -> int:
    """``hexfdi report``: Table 4, figures, README for the study named by ``cfg.study``."""
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    t0 = time.perf_counter()
    paths = cfg.paths
    out = Path(paths.report_dir)
    fig_dir = out / "figures"
    study = load_study(paths.index, paths.monitor_dir, paths.sim_dir)
    figure_decisions(study, cfg, Path(paths.model_dir) / "model.json")
    scored = score_all(study)
    if not scored.scenarios:
        raise ConfigError(f"paths.monitor_dir = '{paths.monitor_dir}': no decisions of any test "
                          "scenario (run the monitor stage first)")
    _clear_figures(fig_dir)
    table = t4.aggregate(scored)
    table_md = t4.to_markdown(table)
    _write_text(out / "table4.md", table_md)
    _write_text(out / "table4.csv", t4.to_csv(table))
    _write_text(out / "scenarios.csv", t4.scenario_table(scored).to_csv(index=False,
                                                                      float_format="%.6g"))
    window, stride = float(cfg.features.window), float(cfg.features.stride)
    by_id = {s.id: s for s in scored.scenarios}
    figs = paper_figures(study, by_id, fig_dir, window, stride)
    figs += summary_figures(scored, fig_dir)
    analysis_md, diag = analysis(study, table, scored, fig_dir, window, stride)
    figs += diag
    caps = {f.name: {"figure": f.figure, "caption": f.caption} for f in figs if f.files}
    _write_text(fig_dir / "captions.json", json.dumps(caps, indent=1, ensure_ascii=False))
    seconds = time.perf_counter() - t0
    command = f"hexfdi report study={cfg.study}"
    text = readme(str(cfg.study), table_md, figs, analysis_md, study.missing_decisions, command,
                  seconds, _benchmark_md(benchmarks(Path(paths.study_dir))),
                  tr.to_markdown(tr.read_metrics(paths.model_dir)))
    _write_text(out / "README.md", text)
    log.info("report: %d scenarios, %d sets, %d figures (%d skipped) in %.1f s -> %s",
             len(scored.scenarios), len(table), sum(bool(f.files) for f in figs),
             sum(not f.files for f in figs), seconds, out)
    _track(cfg, out, figs, t4.metrics_for_logging(table))
    return 0


def _track(cfg: Any, out: Path, figs: Sequence[FigureResult], metrics: dict[str, float]) -> None:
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

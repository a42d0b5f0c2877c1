"""The figure catalogue: one entry per figure of the report.

A paper figure is a :class:`FigureEntry` in :data:`PAPER_FIGURES`: its id (the file name), the
paper's figure number and caption, the conditions the caption names, ``select`` (the study's
scenarios to draw, chosen with :func:`hexfdi.report.analysis.find`; empty when the study has
none, and the figure is then listed as not produced) and ``draw`` (those scenarios → a matplotlib
figure, with the pure plotting functions of :mod:`hexfdi.report.figures`). A figure over all
test decisions (confusion matrix, detection time, d̂ against d) is a :class:`SummaryEntry` in
:data:`SUMMARY_FIGURES`. Adding a figure is adding one entry; the README, ``captions.json`` and
the Snakemake report labels follow from the catalogue.
"""

from __future__ import annotations

import functools
import logging
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import pandas as pd

from hexfdi.report import figures as fg
from hexfdi.report import table4 as t4
from hexfdi.report.analysis import (
    GUST_TRAIN,
    PAPER_I,
    Save,
    Study,
    conditions,
    confusion_classes,
    confusion_counts,
    find,
    gust_events,
    gust_text,
    gust_vector,
    monitor_trace,
    onset_of,
    parallel,
    state_text,
)
from hexfdi.report.rendering import FigureResult

log = logging.getLogger("hexfdi.report")

Row = dict[str, Any]  # one row of the study index


@dataclass(frozen=True)
class DrawContext:
    """What a figure's ``draw`` may use besides its scenarios."""

    study: Study
    scores: Mapping[str, t4.ScenarioScore]
    window: float  # features.window (s)
    stride: float  # features.stride (s)


def _used(rows: Sequence[Row]) -> str:
    return "; ".join(conditions(r) for r in rows)


@dataclass(frozen=True)
class FigureEntry:
    name: str  # file name and captions.json key
    figure: str  # the paper's number, "Fig. 5"
    caption: str  # the paper's caption
    wanted: str  # the conditions the paper's caption names
    select: Callable[[Study], list[Row]]  # the scenarios drawn ([]: not produced)
    draw: Callable[[DrawContext, list[Row]], Any]  # -> matplotlib Figure, or None
    used: Callable[[Sequence[Row]], str] = _used  # the caption's "Used: ..." text


@dataclass(frozen=True)
class SummaryEntry:
    name: str
    figure: str
    caption: Callable[[t4.Scored], str]
    data: Callable[[t4.Scored], Any]  # what draw plots; None: not produced
    draw: Callable[[Any], Any]  # data -> matplotlib Figure
    skipped: str  # the reason given when data is None


# --------------------------------------------------------------------------------------------
# selections
# --------------------------------------------------------------------------------------------


def select_healthy_corners(study: Study) -> list[Row]:
    """Fig. 5: the healthy severe-turbulence flights at the corners of the modeled grid."""
    used: list[Row] = []
    for s, w in ((4.0, 2.0), (4.0, 4.0), (8.0, 2.0), (8.0, 4.0)):
        r = find(study, health="healthy", turbulence="severe", state=(s, w),
                 phases=("train", "test"), exclude=[u["id"] for u in used])
        if r is None or (float(r["speed"]), float(r["weight"])) != (s, w):
            continue
        used.append(r)
    return used


def select_training_gusts(study: Study) -> list[Row]:
    """Fig. 6: up to four 8.67 m/s gusts, each at another flight state and direction."""
    ix = study.index
    cand = ix[(ix["health"] == "gust") & ((ix["gust_magnitude"].astype(float) - GUST_TRAIN).abs()
                                          < 0.05)].sort_values(["speed", "weight", "id"])
    used, seen_states, seen_dirs = [], set(), []
    for r in cand.to_dict("records"):
        v = gust_vector(r.get("gust_direction"))
        st = (float(r["speed"]), float(r["weight"]))
        if st in seen_states or any(parallel(v, d) for d in seen_dirs):
            continue
        if not study.has_record(r["id"]):
            continue
        used.append(r)
        seen_states.add(st)
        if v is not None:
            seen_dirs.append(v)
        if len(used) == 4:
            break
    return used


def select_faults(study: Study, rotor: int, state: tuple[float, float],
                  degradations: Sequence[float]) -> list[Row]:
    """Figs. 7, 8: one fault of ``rotor`` per degradation, nearest to ``state``."""
    rows = [find(study, health=f"rotor{rotor}", degradation=d, state=state,
                 phases=("train", "test")) for d in degradations]
    return [r for r in rows if r is not None]


def select_one(**conditions_: Any) -> Callable[[Study], list[Row]]:
    """The one scenario :func:`find` picks for ``conditions_`` (none: [])."""
    def select(study: Study) -> list[Row]:
        r = find(study, **conditions_)
        return [] if r is None else [r]
    return select


def select_gust_and_reference(**conditions_: Any) -> Callable[[Study], list[Row]]:
    """Figs. 15, 16: a gust flight, then (when the study has one) the healthy flight without
    gust at the same state and turbulence."""
    def select(study: Study) -> list[Row]:
        gust = find(study, **conditions_)
        if gust is None:
            return []
        base = find(study, health="healthy", turbulence=str(gust["turbulence"]),
                    state=(float(gust["speed"]), float(gust["weight"])),
                    phases=("test", "train"), phase_first=False)
        return [gust] if base is None else [gust, base]
    return select


def _used_with_reference(rows: Sequence[Row]) -> str:
    text = conditions(rows[0])
    if len(rows) > 1:
        text += f"; reference without gust: {conditions(rows[1])}"
    return text


# --------------------------------------------------------------------------------------------
# drawings
# --------------------------------------------------------------------------------------------


def draw_healthy_strains(ctx: DrawContext, rows: list[Row]) -> Any:
    panels = [fg.StrainPanel(ctx.study.record(r["id"]), f"{state_text(r)} (severe turbulence)")
              for r in rows]
    return fg.fig_strains(panels, suptitle="Healthy flight, severe turbulence")


def draw_gust_strains(ctx: DrawContext, rows: list[Row]) -> Any:
    panels = [fg.StrainPanel(ctx.study.record(r["id"]), f"{state_text(r)}, {gust_text(r)}",
                             gust_events(r, ctx.study.metas.get(r["id"]))) for r in rows]
    return fg.fig_strains(panels, suptitle="Healthy flight under 8.67 m/s gusts")


def draw_fault_strains(ctx: DrawContext, rows: list[Row], *, rotor: int,
                       degradations: Sequence[float]) -> Any:
    panels = []
    for r in rows:
        d = next(d for d in degradations if abs(float(r["degradation"]) - d) < 1e-6)
        panels.append(fg.StrainPanel(ctx.study.record(r["id"]),
                                     f"rotor {rotor}, d = {d * 100:g} %, {state_text(r)}",
                                     (onset_of(r, ctx.study.metas.get(r["id"])) or 2.0,)))
    return fg.fig_strains(panels, ncols=1, suptitle=f"Rotor {rotor} faults")


def draw_monitor(ctx: DrawContext, rows: list[Row], *, title: str) -> Any:
    r = rows[0]
    tr = monitor_trace(ctx.study, r, ctx.window, ctx.stride, ctx.scores.get(r["id"]), title)
    return None if tr is None else fg.fig_monitor(tr)


def draw_attitude(ctx: DrawContext, rows: list[Row], *, angle: str, velocity: str,
                  title: str) -> Any:
    gust = rows[0]
    rec = ctx.study.record(gust["id"])
    traces = [(rec, f"{gust_text(gust)}")]
    if len(rows) > 1:
        base = rows[1]
        b = ctx.study.record(base["id"])
        tmax = float(rec["t"].max())
        traces.append((b[b["t"] <= tmax + 1e-9], f"no gust ({state_text(base)})"))
    return fg.fig_attitude(traces, angle=angle, velocity=velocity,
                           events=gust_events(gust, ctx.study.metas.get(gust["id"])),
                           title=f"{title}, {state_text(gust)}")


def _fault(rotor: int, state: tuple[float, float], degradations: tuple[float, ...]):
    return dict(select=functools.partial(select_faults, rotor=rotor, state=state,
                                         degradations=degradations),
                draw=functools.partial(draw_fault_strains, rotor=rotor,
                                       degradations=degradations))


def _monitor(title: str, **conditions_: Any):
    return dict(select=select_one(need_decisions=True, **conditions_),
                draw=functools.partial(draw_monitor, title=title))


def _attitude(angle: str, velocity: str, title: str, **conditions_: Any):
    return dict(select=select_gust_and_reference(**conditions_),
                draw=functools.partial(draw_attitude, angle=angle, velocity=velocity,
                                       title=title),
                used=_used_with_reference)


# --------------------------------------------------------------------------------------------
# the catalogue
# --------------------------------------------------------------------------------------------

PAPER_FIGURES: tuple[FigureEntry, ...] = (
    FigureEntry("fig05_healthy_strains", "Fig. 5",
                "Healthy flight strain signals under various forward speed and gross weight "
                "configurations.", "healthy, severe turbulence, (4, 8) m/s × (2, 4) kg",
                select_healthy_corners, draw_healthy_strains),
    FigureEntry("fig06_gust_strains", "Fig. 6",
                "Healthy flight strain signals under 8.67 m/s gusts from various directions "
                "under different operating conditions; black dashed lines: gust start and end.",
                "8.67 m/s gusts, various directions and flight states",
                select_training_gusts, draw_gust_strains),
    FigureEntry("fig07_rotor1_strains", "Fig. 7",
                "Out-of-plane strain at each boom root under 50 % (top) and 90 % (bottom) "
                "degradation of rotor 1; black dashed line: fault onset.",
                "rotor 1, d = 50 % and 90 %, 6 m/s, 3 kg", **_fault(1, (6.0, 3.0), (0.5, 0.9))),
    FigureEntry("fig08_rotor2_strains", "Fig. 8",
                "Out-of-plane strain at each boom root under 20 % (top) and 100 % (bottom) "
                "degradation of rotor 2; black dashed line: fault onset.",
                "rotor 2, d = 20 % and 100 %, 7 m/s, 4 kg", **_fault(2, (7.0, 4.0), (0.2, 1.0))),
    FigureEntry("fig11a_monitor_healthy_light", "Fig. 11a",
                "Online diagnosis of a healthy flight under light turbulence.",
                "healthy, light turbulence, 5.5 m/s, 2.5 kg",
                **_monitor("healthy, light turbulence", health="healthy", turbulence="light")),
    FigureEntry("fig11b_monitor_gust10", "Fig. 11b",
                "Online diagnosis of a healthy flight with a gust of 10(−i) m/s.",
                "gust 10(−i) m/s (paper) = air moving along +x, unmodeled state (5.5 m/s)",
                **_monitor("healthy, gust 10(−i) m/s", health="gust", gust_magnitude=10.0,
                           directions=[PAPER_I])),
    FigureEntry("fig12a_monitor_gust8.67", "Fig. 12a",
                "Online diagnosis of a healthy flight with a gust of 5(−i −j +k) m/s.",
                "gust 5(−i −j +k) m/s (paper) = air along (+1, +1, −1), unmodeled state "
                "(the figure-only scenario, not scored in Table 4)",
                **_monitor("healthy, gust 5(−i −j +k) m/s", health="gust",
                           gust_magnitude=GUST_TRAIN, directions=[(1, 1, -1)],
                           phases=("figure", "test", "train"))),
    FigureEntry("fig12b_monitor_rotor1_80", "Fig. 12b",
                "Online diagnosis of 80 % degradation of rotor 1: window means (top; black "
                "dashed: onset), decisions with 95 % intervals, true d (grey) and detection "
                "(brown) below.", "rotor 1, d = 80 %, unmodeled state",
                **_monitor("rotor 1, d = 80 %", health="rotor1", degradation=0.8,
                           states="unmodeled")),
    FigureEntry("fig13a_monitor_rotor2_60", "Fig. 13a",
                "Online diagnosis of 60 % degradation of rotor 2.",
                "rotor 2, d = 60 %, unmodeled state",
                **_monitor("rotor 2, d = 60 %", health="rotor2", degradation=0.6,
                           states="unmodeled")),
    FigureEntry("fig13b_monitor_rotor6_20", "Fig. 13b",
                "Online diagnosis of 20 % degradation of rotor 6.",
                "rotor 6, d = 20 %, unmodeled state",
                **_monitor("rotor 6, d = 20 %", health="rotor6", degradation=0.2,
                           states="unmodeled")),
    FigureEntry("fig15_pitch_gust", "Fig. 15",
                "Change in longitudinal dynamics (pitch angle, forward speed) in response to a "
                "10 m/s gust from the direction of flight, against the same flight without gust.",
                "gust 10(−i) m/s (paper) = air moving along +x, at 5.5 m/s",
                **_attitude("theta", "u", "Longitudinal response", health="gust",
                            gust_magnitude=10.0, directions=[PAPER_I])),
    FigureEntry("fig16_roll_gust", "Fig. 16",
                "Change in lateral dynamics (roll angle, lateral speed) in response to an "
                "8.67 m/s gust with a sideways component, against the same flight without gust.",
                "8.67 m/s gust with a sideways component, 5(−i −j +k) preferred",
                **_attitude("phi", "v", "Lateral response", health="gust",
                            gust_magnitude=GUST_TRAIN,
                            directions=[(-1, -1, 1), (-1, 1, 1), (1, -1, 1), (1, 1, 1),
                                        (-1, -1, -1), (-1, 1, -1), (1, -1, -1), (1, 1, -1)])),
)


def _confusion_caption(scored: t4.Scored) -> str:
    counts, withheld = confusion_counts(scored.annotated)
    return (f"Confusion matrix of all {int(counts.sum())} test decisions of "
            f"{len(scored.scenarios)} scenarios (rows: true class — healthy before the onset and "
            f"on healthy/gust records, the faulty rotor from the onset on; columns: decided "
            f"class; cells: % of the row and count). Withheld decisions "
            f"({withheld}) are left out.")


def _confusion_data(scored: t4.Scored) -> Any:
    counts, _ = confusion_counts(scored.annotated)
    return (counts, confusion_classes(scored.annotated)) if counts.sum() else None


def _detection_data(scored: t4.Scored) -> pd.DataFrame | None:
    faults = [s for s in scored.scenarios if s.detected is not None]
    if not faults:
        return None
    return pd.DataFrame({"rotor": [s.rotor for s in faults],
                         "degradation": [s.degradation for s in faults],
                         "detection_time": [s.detection_time if s.detected else math.nan
                                            for s in faults]})


def _dhat_data(scored: t4.Scored) -> pd.DataFrame | None:
    a = scored.annotated
    if a.empty or "d_hat" not in a.columns:
        return None
    q = a[a["quantified"].astype(bool)]
    pts = pd.DataFrame({"rotor": q["true_label"].astype(int), "d_true": q["true_d"],
                        "d_hat": q["d_hat"], "d_low": q["d_low"], "d_high": q["d_high"]})
    return None if pts.empty else pts


SUMMARY_FIGURES: tuple[SummaryEntry, ...] = (
    SummaryEntry("confusion_matrix", "Confusion matrix", _confusion_caption, _confusion_data,
                 lambda data: fg.fig_confusion(*data, title="All test decisions"),
                 "no test decisions"),
    SummaryEntry("detection_time", "Detection time",
                 lambda _: "Detection time of every fault test scenario by rotor and degradation "
                 "(small markers: scenarios; large open markers: mean per degradation; "
                 "triangles at the top: faults never detected; dotted: the paper's maximum "
                 "0.3 s).", _detection_data,
                 lambda det: fg.fig_detection(det, title="Fault detection time"),
                 "no fault test scenarios"),
    SummaryEntry("dhat_vs_d", "d̂ against d",
                 lambda _: "Estimated against true degradation for every correctly classified "
                 "fault decision after detection (dots, jittered in d), with the mean estimate "
                 "and the mean 95 % interval per true degradation; dashed: d̂ = d.", _dhat_data,
                 lambda pts: fg.fig_dhat(pts, title="Fault quantification"),
                 "no quantified fault decisions"),
)


# --------------------------------------------------------------------------------------------
# drawing the catalogue
# --------------------------------------------------------------------------------------------


def paper_figures(study: Study, scores: Mapping[str, t4.ScenarioScore], save: Save,
                  window: float, stride: float,
                  entries: Sequence[FigureEntry] = PAPER_FIGURES) -> list[FigureResult]:
    """Every entry whose scenarios the study has, drawn and saved; the others are skipped with
    a note (also when a record lacks a column the figure needs)."""
    ctx = DrawContext(study, scores, window, stride)
    results = []
    for e in entries:
        res = FigureResult(e.name, e.figure, e.caption)
        fig, rows = None, []
        try:
            rows = e.select(study)
            fig = e.draw(ctx, rows) if rows else None
        except (KeyError, ValueError) as err:  # a record lacking a column the figure needs
            fig = None
            res.skipped = f"could not be drawn: {err}"
        if fig is None:
            res.skipped = res.skipped or (f"no scenario in the study matches the paper's "
                                          f"conditions ({e.wanted})")
            log.info("%s skipped: %s", e.figure, res.skipped)
        else:
            res.caption = f"{e.caption} Paper's conditions: {e.wanted}. Used: {e.used(rows)}."
            res.files = save(fig, e.name)
        results.append(res)
    return results


def summary_figures(scored: t4.Scored, save: Save,
                    entries: Sequence[SummaryEntry] = SUMMARY_FIGURES) -> list[FigureResult]:
    """The figures over all test decisions (confusion matrix, detection time, d̂ against d)."""
    res = []
    for e in entries:
        r = FigureResult(e.name, e.figure, e.caption(scored))
        data = e.data(scored)
        if data is not None:
            r.files = save(e.draw(data), e.name)
        else:
            r.skipped = e.skipped
        res.append(r)
    return res

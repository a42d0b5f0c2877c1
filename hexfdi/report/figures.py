"""The study's figures as pure functions: DataFrames in, a matplotlib ``Figure`` out.

Nothing here reads or writes files; :mod:`hexfdi.report.catalogue` picks the scenarios (the paper's
conditions, or the nearest ones the study has) and calls these functions; the stage saves PNG + PDF.
Units on the axes: strain in µε (records hold strain), angles in degrees (records hold rad),
degradation in % (decisions hold fractions), time in s.

Markers and colours of the monitoring plots follow the paper (§IV.A): healthy ``+`` green,
rotor 1 ``*`` red, rotor 2 ``o`` blue, rotor 6 ``x`` violet; onset black dashed, detection brown
dashed, true degradation grey.
"""

from __future__ import annotations

import textwrap
from collections.abc import Sequence
from dataclasses import dataclass, field

import matplotlib

matplotlib.use("Agg")  # headless: the stage runs in Snakemake jobs and CI

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from hexfdi import labels  # noqa: E402

MICRO = 1e6  # strain -> µε
PCT = 100.0  # fraction -> %
STRAIN_COLUMNS = tuple(f"strain_out_{i}" for i in range(1, 7))  # the hexacopter's booms
CLASSES = labels.PAPER.classes  # the default class set (hexfdi.labels)
DETECTION_LIMIT_S = 0.3  # paper §IV.B: "the maximum time to detect a fault is 0.3 s"


@dataclass(frozen=True)
class StrainPanel:
    """One subplot of a strain figure: a record, its title and dashed event lines (s)."""

    record: pd.DataFrame
    title: str
    events: tuple[float, ...] = ()


@dataclass(frozen=True)
class MonitorTrace:
    """Everything one online-monitoring plot shows (Figs. 11–13 and the diagnostics)."""

    window_means: pd.DataFrame  # t (window end) + strain_out_1..6 window means (strain)
    decisions: pd.DataFrame  # architecture.md "Monitor decisions" columns
    title: str
    onset: float | None = None  # s, fault onset (None: healthy record)
    true_d: float | None = None  # fraction, true degradation after onset
    detection: float | None = None  # s, time of the detecting decision
    events: tuple[float, ...] = field(default_factory=tuple)  # s, e.g. gust start/end


def _boom_lines(ax, record: pd.DataFrame, columns: Sequence[str], t: np.ndarray) -> None:
    for j, col in enumerate(columns):
        if col in record.columns:
            ax.plot(t, record[col].to_numpy(np.float64) * MICRO, color=f"C{j % 10}",
                    lw=0.9, label=f"boom {col.rsplit('_', 1)[-1]}")


def _events(ax, events: Sequence[float], color: str = "k", label: str | None = None) -> None:
    for i, te in enumerate(events):
        ax.axvline(te, color=color, ls="--", lw=1.0, label=label if i == 0 else None)


def fig_strains(panels: Sequence[StrainPanel], *, ncols: int = 2, suptitle: str = "",
                columns: Sequence[str] = STRAIN_COLUMNS) -> Figure:
    """Out-of-plane root strains (µε) against time, one subplot per record (Figs. 5–8)."""
    if not panels:
        raise ValueError("fig_strains: at least one panel is needed")
    ncols = max(1, min(ncols, len(panels)))
    nrows = int(np.ceil(len(panels) / ncols))
    fig, axes = plt.subplots(nrows, ncols, figsize=(5.2 * ncols, 3.0 * nrows + 0.6),
                             squeeze=False, constrained_layout=True)
    for ax, p in zip(axes.flat, panels, strict=False):
        t = p.record["t"].to_numpy(np.float64)
        _boom_lines(ax, p.record, columns, t)
        _events(ax, p.events)
        ax.set_title(p.title, fontsize=9)
        ax.set_xlabel("time (s)")
        ax.set_ylabel("out-of-plane strain (µε)")
        ax.grid(alpha=0.3)
    for ax in list(axes.flat)[len(panels):]:
        ax.set_visible(False)
    handles, labels = axes.flat[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncols=6, fontsize=8)
    if suptitle:
        fig.suptitle(suptitle, fontsize=10)
    return fig


def _decision_panel(ax, tr: MonitorTrace) -> None:
    dec = tr.decisions
    t = dec["t"].to_numpy(np.float64)
    label = dec["label"].to_numpy()
    flag = dec["flag"].astype(str).to_numpy() if "flag" in dec.columns else np.full(t.size, "")
    withheld = flag != ""
    d_hat = dec["d_hat"].to_numpy(np.float64) * PCT
    lo = dec["d_low"].to_numpy(np.float64) * PCT
    hi = dec["d_high"].to_numpy(np.float64) * PCT
    if tr.onset is not None and tr.true_d is not None:
        ax.hlines(tr.true_d * PCT, tr.onset, max(t.max(initial=tr.onset), tr.onset), color="0.5",
                  lw=2.0, alpha=0.7, label=f"true d = {tr.true_d * PCT:g} %")
    for k in sorted({0, *(int(v) for v in np.unique(label[~withheld]))}):
        sel = (label == k) & ~withheld
        if not sel.any():
            continue
        marker, color = labels.plot_style(k)
        y = np.where(np.isfinite(d_hat[sel]), d_hat[sel], 0.0) if k else np.zeros(sel.sum())
        if k:
            ok = np.isfinite(lo[sel]) & np.isfinite(hi[sel])
            ax.vlines(t[sel][ok], lo[sel][ok], hi[sel][ok], color=color, lw=0.8, alpha=0.6)
        ax.plot(t[sel], y, ls="none", marker=marker, color=color, ms=5, mfc="none",
                label=labels.class_name(k) + ("" if k == 0 else " (d̂, 95 % interval)"))
    if withheld.any():
        ax.plot(t[withheld], np.zeros(withheld.sum()), ls="none", marker=".", color="0.6",
                label=f"withheld ({', '.join(sorted(set(flag[withheld])))})")
    _events(ax, list(tr.events), "0.3", "gust start / end" if tr.events else None)
    if tr.onset is not None:
        _events(ax, [tr.onset], "k", "fault onset")
    if tr.detection is not None:
        _events(ax, [tr.detection], "saddlebrown", "detection")
    ax.set_ylabel("degradation (%)")
    ax.set_xlabel("time (s)")
    ax.set_ylim(-5, 110)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="upper left", ncols=2)


def _window_panel(ax, tr: MonitorTrace) -> None:
    wm = tr.window_means
    t = wm["t"].to_numpy(np.float64)
    _boom_lines(ax, wm, [c for c in wm.columns if c != "t"], t)  # every boom of the vehicle
    _events(ax, list(tr.events), "k")
    if tr.onset is not None:
        _events(ax, [tr.onset], "k")
    ax.set_ylabel("1 s window mean strain (µε)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, ncols=6, loc="upper left")


def fig_monitor(trace: MonitorTrace) -> Figure:
    """Online monitoring (Figs. 11–13): window means on top, decisions with class markers below."""
    fig, (ax0, ax1) = plt.subplots(2, 1, figsize=(8, 6), sharex=True, constrained_layout=True)
    _window_panel(ax0, trace)
    _decision_panel(ax1, trace)
    ax0.set_title(textwrap.fill(trace.title, 110), fontsize=9)
    return fig


def fig_diagnostic(trace: MonitorTrace) -> Figure:
    """Why a scenario misses: window means, class probabilities and decisions on one time axis."""
    fig, axes = plt.subplots(3, 1, figsize=(8, 8), sharex=True, constrained_layout=True)
    _window_panel(axes[0], trace)
    dec = trace.decisions
    t = dec["t"].to_numpy(np.float64)
    for col in dec.columns:
        k = labels.prob_column_class(str(col))
        if k is not None:
            axes[1].plot(t, dec[col].to_numpy(np.float64), color=labels.plot_style(k)[1],
                         lw=1.0, label=f"P({labels.class_name(k)})")
    axes[1].axhline(0.5, color="0.5", lw=0.8, ls=":")
    if trace.onset is not None:
        _events(axes[1], [trace.onset], "k")
    axes[1].set_ylabel("class probability (–)")
    axes[1].set_ylim(-0.02, 1.02)
    axes[1].grid(alpha=0.3)
    axes[1].legend(fontsize=7, ncols=4, loc="center left")
    _decision_panel(axes[2], trace)
    axes[0].set_title(textwrap.fill(trace.title, 110), fontsize=9)
    return fig


def fig_attitude(traces: Sequence[tuple[pd.DataFrame, str]], *, angle: str, velocity: str,
                 events: Sequence[float] = (), title: str = "") -> Figure:
    """Attitude (deg) and body velocity (m/s) of gust and reference flights (Figs. 15–16)."""
    names = {"theta": "pitch angle θ", "phi": "roll angle φ", "psi": "yaw angle ψ",
             "u": "forward speed u", "v": "lateral speed v", "w": "vertical speed w"}
    fig, (ax0, ax1) = plt.subplots(2, 1, figsize=(7, 5.5), sharex=True, constrained_layout=True)
    for i, (df, label) in enumerate(traces):
        t = df["t"].to_numpy(np.float64)
        ls = "-" if i == 0 else "--"
        ax0.plot(t, np.degrees(df[angle].to_numpy(np.float64)), ls=ls, lw=1.0, label=label)
        ax1.plot(t, df[velocity].to_numpy(np.float64), ls=ls, lw=1.0, label=label)
    for ax in (ax0, ax1):
        _events(ax, events)
        ax.grid(alpha=0.3)
    ax0.set_ylabel(f"{names.get(angle, angle)} (deg)")
    ax1.set_ylabel(f"{names.get(velocity, velocity)} (m/s)")
    ax1.set_xlabel("time (s)")
    ax0.legend(fontsize=8)
    if title:
        ax0.set_title(title, fontsize=9)
    return fig


def fig_confusion(counts: np.ndarray, classes: Sequence[int] = CLASSES, title: str = "") -> Figure:
    """Confusion matrix: rows the true class, columns the decided class; cells % of the row."""
    counts = np.asarray(counts, dtype=np.int64)
    if counts.shape != (len(classes), len(classes)):
        raise ValueError(f"fig_confusion: counts must be {len(classes)}x{len(classes)}, "
                         f"got {counts.shape}")
    rows = counts.sum(axis=1, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        share = np.where(rows > 0, counts / np.maximum(rows, 1) * PCT, np.nan)
    fig, ax = plt.subplots(figsize=(5.6, 4.8), constrained_layout=True)
    im = ax.imshow(share, cmap="Blues", vmin=0, vmax=100)
    names = [labels.class_name(k) for k in classes]
    ax.set_xticks(range(len(classes)), names)
    ax.set_yticks(range(len(classes)), names)
    ax.set_xlabel("decided class")
    ax.set_ylabel("true class")
    for i in range(len(classes)):
        for j in range(len(classes)):
            txt = "–" if not np.isfinite(share[i, j]) else f"{share[i, j]:.1f} %\n{counts[i, j]}"
            ax.text(j, i, txt, ha="center", va="center", fontsize=8,
                    color="white" if np.nan_to_num(share[i, j]) > 60 else "black")
    fig.colorbar(im, ax=ax, label="share of the true class (%)")
    if title:
        ax.set_title(title, fontsize=9)
    return fig


def fig_detection(det: pd.DataFrame, title: str = "") -> Figure:
    """Detection time (s) by rotor and degradation; undetected faults drawn above the axis.

    ``det`` columns: rotor, degradation (fraction), detection_time (s, NaN if never detected),
    states ("modeled" / "unmodeled").
    """
    fig, ax = plt.subplots(figsize=(7.5, 4.5), constrained_layout=True)
    rotors = sorted(int(r) for r in det["rotor"].unique())
    offsets = {r: (i - (len(rotors) - 1) / 2) * 1.2 for i, r in enumerate(rotors)}
    top = max(float(np.nanmax(det["detection_time"], initial=0.0)), DETECTION_LIMIT_S) + 0.15
    for r in rotors:
        sub = det[det["rotor"] == r]
        marker, color = labels.plot_style(r)
        x = sub["degradation"].to_numpy(np.float64) * PCT + offsets[r]
        y = sub["detection_time"].to_numpy(np.float64)
        ok = np.isfinite(y)
        ax.plot(x[ok], y[ok], ls="none", marker=marker, color=color, alpha=0.35, ms=4)
        g = sub[ok].groupby("degradation")["detection_time"].mean()
        if len(g):
            ax.plot(g.index.to_numpy() * PCT + offsets[r], g.to_numpy(), color=color, lw=1.2,
                    marker=marker, ms=7, mfc="none", label=f"rotor {r}: mean")
        if (~ok).any():
            ax.plot(x[~ok], np.full((~ok).sum(), top), ls="none", marker="v", color=color,
                    ms=7, label=f"rotor {r}: not detected ({int((~ok).sum())})")
    ax.axhline(DETECTION_LIMIT_S, color="k", ls=":", lw=1.0, label="paper max (0.3 s)")
    ax.set_xlabel("degradation d (%)")
    ax.set_ylabel("detection time (s)")
    ax.set_ylim(-0.02, top + 0.08)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, ncols=2)
    if title:
        ax.set_title(title, fontsize=9)
    return fig


def fig_dhat(points: pd.DataFrame, title: str = "") -> Figure:
    """Estimated against true degradation (%), one panel per rotor, with mean 95 % intervals.

    ``points`` columns: rotor, d_true, d_hat, d_low, d_high (fractions), one row per decision.
    """
    rotors = sorted(int(r) for r in points["rotor"].unique())
    fig, axes = plt.subplots(1, max(1, len(rotors)), figsize=(4.2 * max(1, len(rotors)), 4.2),
                             squeeze=False, sharey=True, constrained_layout=True)
    rng = np.random.default_rng(0)  # jitter only, for legibility
    for ax, r in zip(axes.flat, rotors, strict=False):
        sub = points[points["rotor"] == r]
        marker, color = labels.plot_style(r)
        d = sub["d_true"].to_numpy(np.float64) * PCT
        ax.plot(d + rng.uniform(-1.2, 1.2, d.size), sub["d_hat"].to_numpy(np.float64) * PCT,
                ls="none", marker=".", ms=2, color=color, alpha=0.15, label="decisions")
        g = sub.groupby("d_true")[["d_hat", "d_low", "d_high"]].mean()
        x = g.index.to_numpy() * PCT
        yh = g["d_hat"].to_numpy() * PCT
        ax.errorbar(x, yh, yerr=[yh - g["d_low"].to_numpy() * PCT,
                                 g["d_high"].to_numpy() * PCT - yh],
                    fmt=marker, color="k", mfc="none", capsize=3, lw=1.0,
                    label="mean d̂ with mean 95 % interval")
        ax.plot([0, 100], [0, 100], color="0.5", ls="--", lw=0.8, label="d̂ = d")
        ax.set_title(f"rotor {r}", fontsize=9)
        ax.set_xlabel("true degradation d (%)")
        ax.grid(alpha=0.3)
    axes.flat[0].set_ylabel("estimated degradation d̂ (%)")
    axes.flat[0].legend(fontsize=7, loc="upper left")
    if title:
        fig.suptitle(title, fontsize=10)
    return fig

"""The report stage on a tiny synthetic study folder (real Parquet files, hand-checked numbers)."""

from __future__ import annotations

import json
import math
import os
import signal
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from hexfdi.config import ConfigError, compose
from hexfdi.io import write_record
from hexfdi.report import analysis
from hexfdi.report import table4 as t4
from hexfdi.stages import report as stage

REPO = Path(__file__).resolve().parents[2]
FS = 10.0
STRAINS = [f"strain_out_{i}" for i in range(1, 7)]


def _record(duration: float, seed: int, fault_rotor: int = 0, d: float = 0.0,
            onset: float = 2.0) -> pd.DataFrame:
    """A record with the architecture.md columns the report reads (strain, attitude, speeds)."""
    rng = np.random.default_rng(seed)
    t = np.round(np.arange(0, round(duration * FS) + 1) / FS, 10)
    out = {"t": t}
    for i, c in enumerate(STRAINS, start=1):
        base = np.full(t.size, -60e-6) + 1e-6 * rng.standard_normal(t.size)
        if i == fault_rotor:
            base = np.where(t > onset, base * (1 - d) ** 2, base)
        out[c] = base
    out["theta"] = -0.05 + 0.01 * rng.standard_normal(t.size)
    out["phi"] = 0.01 * rng.standard_normal(t.size)
    out["u"] = 5.5 + 0.1 * rng.standard_normal(t.size)
    out["v"] = 0.1 * rng.standard_normal(t.size)
    out["fault_active"] = t > onset if fault_rotor else np.zeros(t.size, bool)
    return pd.DataFrame(out)


def _decisions(duration: float, labels: dict[float, int] | None = None, default: int = 0,
               d_hat: np.ndarray | None = None, half: np.ndarray | None = None) -> pd.DataFrame:
    """Decisions every 0.1 s from 1 s; ``labels`` overrides the class at given times."""
    t = np.round(np.arange(10, round(duration * FS) + 1) / FS, 10)
    lab = np.full(t.size, default, dtype=np.int64)
    for tt, k in (labels or {}).items():
        lab[np.isclose(t, tt)] = k
    p = np.full((t.size, 4), 0.02)
    for j, k in enumerate((0, 1, 2, 6)):
        p[lab == k, j] = 0.94
    dh = np.full(t.size, np.nan)
    lo = np.full(t.size, np.nan)
    hi = np.full(t.size, np.nan)
    if d_hat is not None:
        sel = lab != 0
        dh[sel] = d_hat
        lo[sel] = d_hat - half
        hi[sel] = d_hat + half
    return pd.DataFrame({"t": t, "label": lab, "p_healthy": p[:, 0], "p_rotor1": p[:, 1],
                         "p_rotor2": p[:, 2], "p_rotor6": p[:, 3], "d_hat": dh, "d_low": lo,
                         "d_high": hi, "flag": [""] * t.size})


def _meta(sid, phase, health, speed, weight, *, rotor=0, d=0.0, turb="severe", gust=0.0,
          direction=(0.0, 0.0, 0.0), duration=5.0, label="", onset=2.0):
    return {"id": sid, "phase": phase, "health": health, "rotor": rotor, "degradation": d,
            "onset": onset, "speed": speed, "weight": weight, "turbulence": turb,
            "gust_magnitude": gust, "gust_direction": list(direction), "duration": duration,
            "label": label, "seed": 0}


# rotor-1 test scenario: detected at 2.2 s; first quantified decision transient (d̂ = 0.5)
R1_DHAT = np.array([0.5] + [0.8 + 0.02 * (-1) ** i for i in range(28)])
R1_HALF = np.array([0.1] + [0.09] * 28)


def make_study(root: Path, *, full: bool = True) -> Path:
    """A study folder under ``root``/results/tiny (index, sim records, decisions)."""
    sd = root / "results" / "tiny"
    rows = []

    def add(meta, record=None, decisions=None):
        rows.append(meta)
        if record is not None:
            write_record(sd / "sim" / f"{meta['id']}.parquet", record, meta, {})
        if decisions is not None:
            write_record(sd / "monitor" / f"{meta['id']}.parquet", decisions, meta, {})

    add(_meta("h_sev", "test", "healthy", 5.5, 2.5, label="unmodeled"),
        _record(5, 1), _decisions(5, {3.0: 6}))
    if full:
        add(_meta("h_light", "test", "healthy", 5.0, 3.0, turb="light", label="modeled"),
            _record(5, 2), _decisions(5))
        add(_meta("g10", "test", "gust", 5.5, 2.5, gust=10.0, direction=(10, 0, 0),
                  duration=10.0, label="unmodeled"),
            _record(10, 3), _decisions(10, {5.0: 1, 5.1: 1}))
        add(_meta("r1_80", "test", "rotor1", 5.5, 2.5, rotor=1, d=0.8, label="unmodeled"),
            _record(5, 4, 1, 0.8),
            _decisions(5, {round(1.0 + 0.1 * k, 1): 0 for k in range(12)}, default=1,
                       d_hat=R1_DHAT, half=R1_HALF))
        add(_meta("r2_20", "test", "rotor2", 7.0, 4.0, rotor=2, d=0.2, label="modeled"),
            _record(5, 5, 2, 0.2), _decisions(5))
        for k, (s, w) in enumerate(((4.0, 2.0), (4.0, 4.0), (8.0, 2.0), (8.0, 4.0), (6.0, 2.0))):
            add(_meta(f"tr_h{k}", "train", "healthy", s, w, duration=5.0), _record(5, 10 + k))
        add(_meta("tr_g", "train", "gust", 6.0, 2.0, gust=5 * math.sqrt(3),
                  direction=(5, 5, -5), duration=10.0), _record(10, 20))
        add(_meta("tr_r1_50", "train", "rotor1", 6.0, 3.0, rotor=1, d=0.5), _record(5, 21, 1, 0.5))
        add(_meta("tr_r1_90", "train", "rotor1", 6.0, 3.0, rotor=1, d=0.9), _record(5, 22, 1, 0.9))
    index = pd.DataFrame(rows)
    sd.mkdir(parents=True, exist_ok=True)
    index.to_parquet(sd / "scenarios.parquet")
    return sd


def _cfg(root: Path):
    return compose([f"paths.results={root / 'results'}", f"paths.reports={root / 'reports'}",
                    "study=tiny", "tracking=off"])


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    root = tmp_path_factory.mktemp("study")
    make_study(root)
    return root


def _table(root: Path) -> pd.DataFrame:
    sd = root / "results" / "tiny"
    study = stage.load_study(sd / "scenarios.parquet", sd / "monitor", sd / "sim")
    return t4.aggregate(analysis.score_all(study)).set_index("set")


def test_sets_follow_the_paper_grouping(tiny):
    tab = _table(tiny)
    assert list(tab.index) == ["healthy/unmodeled/severe", "healthy/modeled/light",
                               "gust10/unmodeled", "rotor2/modeled", "rotor1/unmodeled",
                               t4.OVERALL_KEY]
    assert list(tab["table"]) == ["4a", "4a", "4a", "4b", "4b", "4b"]


def test_table_numbers_match_a_hand_computation(tiny):
    tab = _table(tiny)
    # healthy severe: 41 decisions (1.0..5.0 s), one rotor-6 decision at 3.0 s
    h = tab.loc["healthy/unmodeled/severe"]
    assert h["n_decisions"] == 41
    assert h["classification"] == pytest.approx(100 * 40 / 41)
    assert h["diff_classification"] == pytest.approx(100 * 40 / 41 - 100.0)
    assert h["false_alarm_pct"] == pytest.approx(100 / 41)
    assert math.isnan(h["err_mean"]) and math.isnan(h["paper_err_mean"])
    # gust 10: 91 decisions, 2 wrong; paper 99.6
    g = tab.loc["gust10/unmodeled"]
    assert g["classification"] == pytest.approx(100 * 89 / 91)
    assert g["paper_classification"] == 99.6
    # rotor 1, onset 2 s: t <= 2.0 healthy (11 right), 2.1 missed, detected at 2.2 (29 right)
    r = tab.loc["rotor1/unmodeled"]
    assert r["det_mean"] == pytest.approx(0.2)
    assert r["classification_strict"] == pytest.approx(100 * 40 / 41)
    assert r["classification"] == pytest.approx(100.0)  # onset <= t < detection left out
    assert r["quantification"] == pytest.approx(100 * 28 / 29)  # the transient d̂ = 0.5 misses
    errs = [30.0] + [2.0] * 28
    assert r["err_mean"] == pytest.approx(statistics.mean(errs))
    assert r["err_std"] == pytest.approx(statistics.stdev(errs))
    widths = [20.0] + [18.0] * 28
    assert r["ci_mean"] == pytest.approx(statistics.mean(widths))
    assert r["ci_max"] == pytest.approx(20.0)
    assert r["diff_err_mean"] == pytest.approx(statistics.mean(errs) - 4.58)
    # rotor 2 never detected: counted, and every decision kept in the paper-style share
    r2 = tab.loc["rotor2/modeled"]
    assert r2["n_undetected"] == 1 and r2["n_detected"] == 0
    assert math.isnan(r2["det_mean"])
    assert r2["classification"] == pytest.approx(100 * 11 / 41)
    # overall fault line pools the decisions of both fault scenarios
    o = tab.loc[t4.OVERALL_KEY]
    assert o["classification"] == pytest.approx(100 * (39 + 11) / (39 + 41))
    assert o["err_mean"] == pytest.approx(statistics.mean(errs))
    assert o["paper_err_mean"] == 4.7 and o["paper_ci_max"] == 28.0
    assert o["det_max"] == pytest.approx(0.2)


def test_run_writes_tables_readme_and_figures(tiny):
    assert stage.run(_cfg(tiny)) == 0
    out = tiny / "reports" / "tiny"
    md = (out / "table4.md").read_text()
    assert "97.6 (100.0, -2.4)" in md  # healthy severe: ours (paper, diff)
    csv = pd.read_csv(out / "table4.csv")
    assert {"set", "classification", "paper_classification", "diff_classification"} <= set(csv)
    assert len(pd.read_csv(out / "scenarios.csv")) == 5
    figs = out / "figures"
    for name in ("fig05_healthy_strains", "fig07_rotor1_strains", "fig11a_monitor_healthy_light",
                 "fig11b_monitor_gust10", "fig12b_monitor_rotor1_80", "fig15_pitch_gust",
                 "fig16_roll_gust", "confusion_matrix", "detection_time", "dhat_vs_d"):
        png = figs / f"{name}.png"
        assert png.stat().st_size > 1000 and png.read_bytes()[:4] == b"\x89PNG", name
        assert (figs / f"{name}.pdf").exists()
    readme = (out / "README.md").read_text()
    assert "![Fig. 5](figures/fig05_healthy_strains.png)" in readme
    assert "## Honest analysis" in readme
    # the undetected rotor-2 fault is named with its numbers and a diagnostic figure
    line = next(ln for ln in readme.splitlines() if ln.startswith("| `r2_20`"))
    assert "never detected" in line and "classification 26.8 %" in line
    assert "diag_r2_20.png" in line and (figs / "diag_r2_20.png").exists()
    caps = json.loads((figs / "captions.json").read_text())
    assert caps["fig05_healthy_strains"]["figure"] == "Fig. 5"
    assert stage.figure_labels(out, "dhat_vs_d")["figure"] == "d̂ against d"


def test_figures_without_scenarios_are_skipped_and_listed(tmp_path):
    make_study(tmp_path, full=False)
    out = tmp_path / "reports" / "tiny"
    stale = out / "figures" / "diag_from_an_older_run.png"
    stale.parent.mkdir(parents=True)
    stale.write_bytes(b"old")
    assert stage.run(_cfg(tmp_path)) == 0
    assert not stale.exists()
    readme = (out / "README.md").read_text()
    assert "### Not produced" in readme
    for fig in ("Fig. 7", "Fig. 12b", "Fig. 13a", "Fig. 15", "Detection time"):
        assert f"- {fig} (" in readme, fig
    assert not (out / "figures" / "fig07_rotor1_strains.png").exists()
    assert (out / "figures" / "confusion_matrix.png").exists()
    assert "no fault test scenarios" in (out / "table4.md").read_text()


def test_missing_decisions_are_reported_not_scored(tmp_path):
    sd = make_study(tmp_path, full=False)
    idx = pd.read_parquet(sd / "scenarios.parquet")
    extra = pd.DataFrame([_meta("h_gone", "test", "healthy", 6.5, 3.5, label="unmodeled")])
    pd.concat([idx, extra], ignore_index=True).to_parquet(sd / "scenarios.parquet")
    study = stage.load_study(sd / "scenarios.parquet", sd / "monitor", sd / "sim")
    assert study.missing_decisions == ["h_gone"]
    assert [s.id for s in analysis.score_all(study).scenarios] == ["h_sev"]


def test_missing_index_is_a_config_error(tmp_path):
    with pytest.raises(ConfigError, match="paths.index"):
        stage.run(_cfg(tmp_path))


def test_find_prefers_exact_conditions_then_the_nearest_state(tiny):
    sd = tiny / "results" / "tiny"
    study = stage.load_study(sd / "scenarios.parquet", sd / "monitor", sd / "sim")
    r = analysis.find(study, health="healthy", turbulence="severe", state=(7.9, 3.9))
    assert r["id"] == "h_sev"  # test phase is preferred over the train records
    r = analysis.find(study, health="healthy", turbulence="severe", state=(7.9, 3.9),
                   phases=("train",))
    assert r["id"] == "tr_h3"  # (8, 4)
    assert analysis.find(study, health="gust", gust_magnitude=10.0,
                      directions=[(-1, 0, 0)]) is None  # anti-parallel is not parallel
    assert analysis.find(study, health="gust", gust_magnitude=10.0,
                      directions=[(1, 0, 0)])["id"] == "g10"
    assert analysis.find(study, health="rotor1", degradation=0.8, states="modeled") is None


def test_benchmarks_are_summed_per_rule(tmp_path):
    for rule, name, s in (("simulate", "a", 3.0), ("simulate", "b", 5.0), ("train", "t", 7.5)):
        p = tmp_path / "benchmarks" / rule / f"{name}.tsv"
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text(f"s\th:m:s\tmax_rss\n{s}\t0:00:0{int(s)}\t10\n")
    b = stage.benchmarks(tmp_path).set_index("rule")
    assert b.loc["simulate", "jobs"] == 2 and b.loc["simulate", "total_s"] == 8.0
    assert b.loc["train", "max_s"] == 7.5
    assert stage.benchmarks(tmp_path / "none").empty


# ------------------------------------------------------------------ figure-only phase, Tables 2/3


def _bundle_dict() -> dict:
    """A portable monitor keyed on the strain deficit of booms 1, 2, 6 (-60 µε records)."""
    W = np.zeros((4, 6))
    for i, k in enumerate((1, 2, 6)):
        W[i + 1, k - 1] = 3.0
    regs = {str(k): {"beta": [0.0, 1.0], "xtx_inv": [[0.01, 0.0], [0.0, 0.03]], "s2": 0.0015,
                     "df_resid": 98, "n": 100, "p": 2, "alpha": 0.05, "interval": "observation",
                     "simultaneous": True, "multiplier": 2.47} for k in (1, 2, 6)}
    return {"format": "hexfdi.monitor/1", "classes": [0, 1, 2, 6], "channels": STRAINS,
            "window_s": 1.0, "stride_s": 0.1, "fs": FS,
            "scaler": {"mean": [-60e-6] * 6, "scale": [4e-6] * 6},
            "perceptron": {"weight": W.tolist(), "bias": [2.0, -1.0, -1.0, -1.0]},
            "regressions": regs, "provenance": {"study": "tiny"}}


def _add_figure_scenario(sd: Path) -> str:
    """Fig. 12a's figure-only gust (record, no decisions: the workflow monitors tests only)."""
    sid = "figure-gust-g8.66-pxpymz-v5.5-m2.5"
    meta = _meta(sid, "figure", "gust", 5.5, 2.5, gust=5 * math.sqrt(3), direction=(5, 5, -5),
                 duration=10.0, label="unmodeled")
    rec = _record(10, 30)
    rec["strain_out_1"] = np.where((rec["t"] > 4) & (rec["t"] < 6), -40e-6, rec["strain_out_1"])
    write_record(sd / "sim" / f"{sid}.parquet", rec, meta, {})
    idx = pd.read_parquet(sd / "scenarios.parquet")
    pd.concat([idx, pd.DataFrame([meta])], ignore_index=True).to_parquet(sd / "scenarios.parquet")
    (sd / "model").mkdir(parents=True, exist_ok=True)
    (sd / "model" / "model.json").write_text(json.dumps(_bundle_dict()))
    return sid


def test_figure_phase_is_drawn_but_never_scored_in_table4(tmp_path):
    sd = make_study(tmp_path)
    cfg = _cfg(tmp_path)
    before = (_table(tmp_path)).copy()
    sid = _add_figure_scenario(sd)
    assert stage.run(cfg) == 0
    out = tmp_path / "reports" / "tiny"
    scen = pd.read_csv(out / "scenarios.csv")
    assert sid not in set(scen["id"]) and len(scen) == 5  # the five test scenarios only
    after = pd.read_csv(out / "table4.csv").set_index("set")
    for key in before.index:
        assert after.loc[key, "n_decisions"] == before.loc[key, "n_decisions"], key
        assert after.loc[key, "n_scenarios"] == before.loc[key, "n_scenarios"], key
    caps = json.loads((out / "figures" / "captions.json").read_text())
    assert sid in caps["fig12a_monitor_gust8.67"]["caption"]
    assert (out / "figures" / "fig12a_monitor_gust8.67.png").exists()


def test_figure_decisions_equal_the_monitor_stage_output(tmp_path):
    from hexfdi.monitor import stage as mstage

    sd = make_study(tmp_path, full=False)
    sid = _add_figure_scenario(sd)
    cfg = _cfg(tmp_path)
    study = stage.load_study(sd / "scenarios.parquet", sd / "monitor", sd / "sim")
    assert sid not in study.decisions
    assert stage.figure_decisions(study, cfg, sd / "model" / "model.json", sd / "sim") == [sid]
    ref = tmp_path / "ref.parquet"
    mcfg = compose([f"monitor.input={sd / 'sim' / (sid + '.parquet')}",
                    f"monitor.model={sd / 'model' / 'model.json'}", f"monitor.output={ref}",
                    "monitor.plot=false", "tracking=off"])
    assert mstage.run(mcfg) == 0
    expect, _ = mstage.read_decisions(ref)
    got = study.decisions[sid]
    assert (got["label"] != 0).any()  # the boom-1 dip is decided as a rotor-1 fault: not trivial
    pd.testing.assert_frame_equal(got.reset_index(drop=True), expect.reset_index(drop=True))
    # no model: nothing is computed and the figure is skipped later
    study2 = stage.load_study(sd / "scenarios.parquet", sd / "monitor", sd / "sim")
    assert stage.figure_decisions(study2, cfg, sd / "model" / "absent.json", sd / "sim") == []


def test_readme_shows_tables_2_and_3_beside_the_paper(tmp_path):
    from hexfdi.report import training

    sd = make_study(tmp_path, full=False)
    metrics = {"perceptron": {"n_learn": 500, "n_val": 250, "n_test": 250, "optimizer": "lbfgs",
                              "val_loss_best": 0.0123, "accuracy_test": 0.987},
               "regression": {"1": {"r2": 0.9861, "rmse_pct": 4.01},
                              "2": {"r2": 0.9873, "rmse_pct": 3.9},
                              "6": {"r2": 0.9822, "rmse_pct": 4.4}}}
    (sd / "model").mkdir(parents=True)
    (sd / "model" / "metrics.json").write_text(json.dumps(metrics))
    assert stage.run(_cfg(tmp_path)) == 0
    readme = (tmp_path / "reports" / "tiny" / "README.md").read_text()
    assert "| data partition learn:validation:test (%) | 50:25:25 | 50.0:25.0:25.0 (500/250/250 windows) |" in readme
    assert "| training function (optimiser) | Levenberg–Marquardt | lbfgs |" in readme
    assert "| 1.3e-03 | 1.23e-02 |" in readme
    assert "| rotor 1 | 0.98 | 0.986 | 3.73 | 4.01 |" in readme
    assert "| rotor 6 | 0.97 | 0.982 | 5.49 | 4.40 |" in readme
    assert "does not exist" in training.to_markdown(None)


def test_figures_drawn_in_a_second_process_equal_those_drawn_in_one(tiny, monkeypatch):
    # the paper's figures come from a forked child; with HEXFDI_REPORT_PROCESSES=1 all are drawn
    # in this process: every table, caption and figure file (PNG and PDF) is the same
    out = tiny / "reports" / "tiny"

    def files():
        return {p.relative_to(out).as_posix(): p.read_bytes() for p in sorted(out.rglob("*"))
                if p.is_file() and p.name != "README.md"}

    assert stage.run(_cfg(tiny)) == 0
    forked = files()
    monkeypatch.setenv("HEXFDI_REPORT_PROCESSES", "1")
    assert stage.run(_cfg(tiny)) == 0
    assert files() == forked and "figures/fig05_healthy_strains.pdf" in forked


def test_a_failure_in_the_figure_process_is_raised_with_its_message():
    def boom():
        raise ValueError("no scenario for Fig. 7")

    wait = stage.in_child(boom)
    with pytest.raises(RuntimeError, match="figure process failed: ValueError: no scenario"):
        wait()
    assert stage.in_child(lambda: [1, "a"])() == [1, "a"]

    def bad_config():
        raise ConfigError("paths.sim_dir = 'x' has no record of Fig. 5")

    with pytest.raises(ConfigError, match="no record of Fig. 5"):  # still exit 2 in the CLI
        stage.in_child(bad_config)()
    slow = stage.in_child(lambda: time.sleep(60))
    slow.cancel()  # the parent failed first: the child is killed and reaped, not left behind
    with pytest.raises(ChildProcessError):
        os.waitpid(slow.pid, os.WNOHANG)


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="PR_SET_PDEATHSIG is Linux's")
def test_the_figure_process_dies_with_a_killed_report(tmp_path):
    # a report killed mid-run (kill -9 of the job) leaves no child drawing beside its rerun
    flag = tmp_path / "child.pid"
    code = ("import os, sys, time\n"
            "from hexfdi.stages import report\n"
            f"wait = report.in_child(lambda: (open({str(flag)!r}, 'w').write(str(os.getpid())),"
            " time.sleep(120)))\n"
            "time.sleep(120)\n")
    parent = subprocess.Popen([sys.executable, "-c", code], cwd=REPO)
    try:
        deadline = time.monotonic() + 60
        while not (flag.exists() and flag.read_text()) and time.monotonic() < deadline:
            time.sleep(0.1)
        child = int(flag.read_text())
    finally:
        parent.send_signal(signal.SIGKILL)
        parent.wait(timeout=30)

    def alive() -> bool:
        try:
            state = Path(f"/proc/{child}/status").read_text()
        except FileNotFoundError:
            return False
        return "\nState:\tZ" not in state  # a zombie has ended; only its parent can reap it

    deadline = time.monotonic() + 10
    while alive() and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not alive()

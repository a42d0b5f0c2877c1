"""The fidelity-study driver: catalogue, study commands, aggregation into one row per variant."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from hexfdi.config import ConfigError, compose, config_hash
from hexfdi.io import write_record
from hexfdi.report import fidelity as fd
from hexfdi.stages import report as stage
from hexfdi.stages.features import build_training_table

FS = 10.0
STRAINS = [f"strain_out_{i}" for i in range(1, 7)]
CATALOGUE = fd.load_catalogue()


@pytest.mark.parametrize("v", [pytest.param(v, id=v.name) for v in CATALOGUE])
def test_catalogue_composes_every_variant(v):
    cfg = fd.compose_variant(v, ["tracking=off"])
    assert str(cfg.study) == f"fid-{v.name}"
    assert str(cfg.paths.report_dir).endswith(f"reports/fid-{v.name}")


def test_catalogue_covers_every_hypothesis_with_the_briefed_overrides():
    by = {v.name: v for v in CATALOGUE}
    # two series: the defaults before the H5 decision (hub loads on the booms), and the decided
    # defaults (thrust-only booms), each variant one change against its base; every variant but
    # h8 spells out the numerics it ran with (the defaults until issue 19: sim/numerics=reference)
    old, new, ref = "sim.boom.tip_loads=all", "sim.boom.tip_loads=thrust", "sim/numerics=reference"
    assert CATALOGUE[0].name == "baseline" and CATALOGUE[0].overrides == (ref, old)
    assert by["h5-no-hub-loads"].overrides == (ref, new)
    assert {v.hypothesis for v in CATALOGUE} == set(range(9))
    assert by["h8-numerics-fast"].overrides == (new, "sim/numerics=fast")
    assert by["h1-length-0p6096"].overrides == (ref, old,
                                                "sim.turbulence.scale_length_override=0.6096")
    assert by["h6-noise-0"].overrides == (ref, new, "sim.sensors.strain_noise=0.0")
    assert by["h6-no-anti-alias"].overrides == (ref, new, "sim.sensors.anti_alias=none")
    rest = [v for v in CATALOGUE if v.hypothesis != 8]
    assert all(v.overrides[0] == ref for v in rest)
    assert all(v.overrides[1] in (old, new) for v in rest if "h1h" not in v.name)
    assert all(o.startswith(("model.", "features.")) for v in CATALOGUE if v.hypothesis == 7
               for o in v.overrides[2:])


def test_a_wrong_key_fails_loudly_naming_the_variant(capsys, tmp_path):
    bad = fd.parse_catalogue({"variants": [
        {"name": "baseline", "hypothesis": 0, "overrides": [], "description": "b"},
        {"name": "typo", "hypothesis": 1, "overrides": ["sim.turbulence.scale_lenght=1"],
         "description": "t"}]})
    with pytest.raises(ConfigError, match=r"variant 'typo' .*scale_lenght"):
        fd.study_overrides(bad)
    cat = tmp_path / "v.yaml"
    cat.write_text("variants:\n  - {name: baseline, hypothesis: 0, overrides: [], "
                   "description: b}\n  - {name: typo, hypothesis: 1, overrides: "
                   "['sim.turbulence.scale_lenght=1'], description: t}\n")
    assert fd.main(["--dry", "--catalogue", str(cat), "tracking=off"]) == 2
    err = capsys.readouterr()
    assert err.out == ""  # no study command was printed before the check
    assert len(err.err.strip().splitlines()) == 1 and "typo" in err.err


@pytest.mark.parametrize("entry, match", [
    ({"name": "Bad Name", "hypothesis": 1, "overrides": [], "description": "x"}, "name"),
    ({"name": "x", "hypothesis": 9, "overrides": [], "description": "x"}, "hypothesis"),
    ({"name": "x", "hypothesis": 1, "overrides": ["novalue"], "description": "x"}, "overrides"),
    ({"name": "x", "hypothesis": 1, "overrides": [], "description": ""}, "description"),
    ({"name": "x", "hypothesis": 1, "overrides": [], "description": "x", "extra": 1}, "unknown"),
    ({"name": "baseline", "hypothesis": 0, "overrides": [], "description": "x"}, "twice"),
])
def test_malformed_catalogue_entries_are_one_line_errors(entry, match):
    base = {"name": "baseline", "hypothesis": 0, "overrides": [], "description": "b"}
    with pytest.raises(ConfigError, match=match):
        fd.parse_catalogue({"variants": [base, entry]})
    with pytest.raises(ConfigError, match="first variant must be 'baseline'"):
        fd.parse_catalogue({"variants": [{**base, "name": "other"}]})


def test_training_only_variants_have_the_baseline_sim_config_and_sim_variants_do_not():
    names = ["baseline", "h1-length-0p6096", "h6-noise-0", "h7-adam", "h7-unbalanced"]
    ovs = fd.study_overrides(fd.select(CATALOGUE, names), ["tracking=off"])
    assert all(ovs[v.name] == [*v.overrides, "tracking=off"]
               for v in fd.select(CATALOGUE, names))
    sim = {v.name: config_hash(fd.compose_variant(v, ["tracking=off"]), "sim")
           for v in fd.select(CATALOGUE, names)}
    # equal sim sections share the records of results/sims/ (tests/workflow/test_shared_sims.py)
    assert [sim[n] == sim["baseline"] for n in names] == [True, False, False, True, True]


def test_dry_run_prints_one_snakemake_command_per_variant_and_runs_nothing(capsys, tmp_path):
    rc = fd.main(["--dry", "--only", "baseline,h7-adam", "tracking=off",
                  f"paths.results={tmp_path / 'r'}", f"paths.reports={tmp_path / 'p'}"])
    out = capsys.readouterr().out.strip().splitlines()
    assert rc == 0 and len(out) == 2
    assert out[0].startswith("snakemake -j2 all --config study=fid-baseline grid=table1 ")
    assert "model.perceptron.optimizer=adam" in out[1] and "sim_dir" not in out[1]
    assert not (tmp_path / "r").exists() and not (tmp_path / "p").exists()


# ------------------------------------------------------------------ measurements


def test_healthy_window_sigma_matches_a_hand_computation():
    cols = [f"mean_strain_out_{i}" for i in range(1, 7)]
    steady = np.array([3.0, -3.0, 0, 0, 0, 1.0])  # the state's pattern: removed per record
    rows = []
    for sign in (1.0, -1.0):
        m = steady + sign * np.array([1.0, 0, 0, 0, 0, 0])
        rows.append({"scenario_id": "h", "health": "healthy", "phase": "train",
                     **dict(zip(cols, m * 1e-6, strict=True))})
    rows.append({"scenario_id": "f", "health": "rotor1", "phase": "train",
                 **dict(zip(cols, [50e-6] * 6, strict=True))})
    # r = ±(5/6, -1/6, ...): Σ r² over 2 windows = 2·30/36, dof = 6·(2 − 1)
    assert fd.healthy_window_sigma(pd.DataFrame(rows)) == pytest.approx(math.sqrt(60 / 36 / 6))


def test_gust_change_is_hold_mean_minus_pre_gust_mean():
    t = np.arange(0, 101) / FS
    x = np.where((t >= 4) & (t <= 6), 0.1, 0.0) + np.where(t >= 8, 5.0, 0.0)
    rec = pd.DataFrame({"t": t, "theta": x, "strain_out_1": -x})
    assert fd.gust_change(rec, "theta", 2.0, 2.0, 2.0) == pytest.approx(0.1)
    assert fd.gust_change(rec, "strain_out_1", 2.0, 2.0, 2.0, absolute=True) == pytest.approx(0.1)


# ------------------------------------------------------------------ aggregation of two studies


def _record(duration: float, seed: int, theta_step: float = 0.0, eps1_step: float = 0.0,
            fault_rotor: int = 0, d: float = 0.0) -> pd.DataFrame:
    rng = np.random.default_rng(seed)
    t = np.round(np.arange(0, round(duration * FS) + 1) / FS, 10)
    hold = (t >= 4.0) & (t <= 6.0)
    out = {"t": t}
    for i, c in enumerate(STRAINS, start=1):
        x = -60e-6 + 1e-6 * rng.standard_normal(t.size)
        if i == fault_rotor:
            x = np.where(t > 2.0, x * (1 - d), x)
        if i == 1:
            x = x - np.where(hold, eps1_step, 0.0)  # thrust strain is negative: -step = larger
        out[c] = x
    out["theta"] = -0.05 + np.where(hold, theta_step, 0.0) + 1e-4 * rng.standard_normal(t.size)
    out["fault_active"] = (t > 2.0) if fault_rotor else np.zeros(t.size, bool)
    return pd.DataFrame(out)


def _decisions(duration: float, wrong_at: tuple[float, ...] = (), default: int = 0,
               d_hat: float = math.nan) -> pd.DataFrame:
    t = np.round(np.arange(10, round(duration * FS) + 1) / FS, 10)
    lab = np.full(t.size, default, dtype=np.int64)
    for tt in wrong_at:
        lab[np.isclose(t, tt)] = 1
    p = np.full((t.size, 4), 0.02)
    for j, k in enumerate((0, 1, 2, 6)):
        p[lab == k, j] = 0.94
    dh = np.where(lab != 0, d_hat, np.nan)
    return pd.DataFrame({"t": t, "label": lab, "p_healthy": p[:, 0], "p_rotor1": p[:, 1],
                         "p_rotor2": p[:, 2], "p_rotor6": p[:, 3], "d_hat": dh,
                         "d_low": dh - 0.1, "d_high": dh + 0.1, "flag": [""] * t.size})


def _meta(sid, phase, health, *, rotor=0, d=0.0, gust=0.0, direction=(0, 0, 0), duration=10.0,
          label="unmodeled", turb="severe"):
    return {"id": sid, "phase": phase, "health": health, "rotor": rotor, "degradation": d,
            "onset": 2.0, "speed": 5.5, "weight": 2.5, "turbulence": turb,
            "gust_magnitude": gust, "gust_direction": list(direction), "duration": duration,
            "label": label, "seed": 0}


def make_variant_study(root: Path, study: str, wrong: tuple[float, ...], theta_sign: float,
                       sim_dir: Path | None = None) -> None:
    """A study folder with the files the fidelity row reads, made by the real stage functions:
    index, records, decisions -> ``hexfdi report`` (table4.csv), records -> features table."""
    sd = root / "results" / study
    sim = sim_dir or sd / "sim"
    rows = []

    def add(meta, record, decisions=None):
        rows.append(meta)
        if sim_dir is None:
            write_record(sim / f"{meta['id']}.parquet", record, meta, {})
        if decisions is not None:
            write_record(sd / "monitor" / f"{meta['id']}.parquet", decisions, meta, {})

    add(_meta(fd.FIG15["written"], "test", "gust", gust=10.0, direction=(-1, 0, 0)),
        _record(10, 1, theta_step=theta_sign * 0.02), _decisions(10, wrong))
    add(_meta(fd.FIG15["reversed"], "test", "gust", gust=10.0, direction=(1, 0, 0)),
        _record(10, 2, theta_step=-theta_sign * 0.02), _decisions(10))
    add(_meta("test-healthy-v5.5-m2.5", "test", "healthy", duration=10.0),
        _record(10, 3), _decisions(10))
    add(_meta("test-fault-r1-d60-v5.5-m2.5", "test", "rotor1", rotor=1, d=0.6),
        _record(10, 4, fault_rotor=1, d=0.6), _decisions(10, default=1, d_hat=0.62))
    add(_meta(fd.FIG12A["written"], "figure", "gust", gust=8.66, direction=(-1, -1, 1)),
        _record(10, 5, eps1_step=-3e-6))  # |ε₁| falls by 3 µε over the hold
    for k in range(2):
        add(_meta(f"train-healthy-{k}", "train", "healthy", duration=10.0, label="modeled"),
            _record(10, 10 + k))
    pd.DataFrame(rows).to_parquet(_mk(sd) / "scenarios.parquet")
    cfg = compose([f"paths.results={root / 'results'}", f"paths.reports={root / 'reports'}",
                   f"study={study}", "tracking=off", f"paths.sim_dir={sim}"])
    assert stage.run(cfg) == 0
    train = [sim / f"train-healthy-{k}.parquet" for k in range(2)]
    feats = build_training_table(train, cfg.features, fs=FS)
    _mk(sd / "features")
    feats.to_parquet(cfg.paths.features)
    bench = _mk(sd / "benchmarks" / "simulate") / "b00_000.tsv"
    bench.write_text("s\th:m:s\tmax_rss\n12.5\t0:00:12\t100\n")


def _mk(p: Path) -> Path:
    p.mkdir(parents=True, exist_ok=True)
    return p


def test_aggregation_gives_one_row_per_variant_and_not_run_for_missing(tmp_path):
    cat = fd.parse_catalogue({"variants": [
        {"name": "baseline", "hypothesis": 0, "overrides": [], "description": "today"},
        {"name": "adam", "hypothesis": 7, "overrides": ["model.perceptron.optimizer=adam"],
         "description": "Adam"},
        {"name": "noise0", "hypothesis": 6, "overrides": ["sim.sensors.strain_noise=0.0"],
         "description": "no noise"}]})
    extra = ["tracking=off", f"paths.results={tmp_path / 'results'}",
             f"paths.reports={tmp_path / 'reports'}"]
    make_variant_study(tmp_path, "fid-baseline", wrong=(5.0, 5.1), theta_sign=+1.0)
    # the training-only variant reads the baseline's records (the shared store's links)
    make_variant_study(tmp_path, "fid-adam", wrong=(), theta_sign=+1.0,
                       sim_dir=tmp_path / "results" / "fid-baseline" / "sim")
    (tmp_path / "results" / "fid-adam" / "fidelity_run.json").write_text('{"wall_s": 42.0}')
    table = fd.regenerate(cat, extra, command="test")
    assert list(table["variant"]) == ["baseline", "adam", "noise0"]
    assert list(table["status"]) == ["done", "done", "not run"]
    b, a, n = (r for r in table.to_dict("records"))
    # 2 × 91 decisions (1.0 … 10.0 s) in the 10 m/s gust set, 2 of them wrong on the baseline
    assert b["gust10_class"] == pytest.approx(100 * 180 / 182)
    assert a["gust10_class"] == pytest.approx(100.0)
    t4 = pd.read_csv(tmp_path / "reports" / "fid-baseline" / "table4.csv").set_index("set")
    assert b["err_mean"] == pytest.approx(t4.loc["overall/faults", "err_mean"])
    assert b["err_mean"] == pytest.approx(2.0, abs=1e-6)  # |0.62 − 0.60| in % degradation
    assert b["healthy_severe_class"] == pytest.approx(100.0)
    assert math.isnan(b["gust5_class"])  # no such set in this study: empty, not invented
    assert b["fig15_written"] == "yes" and b["fig15_reversed"] == "no"
    assert b["fig15_dtheta_deg_written"] == pytest.approx(math.degrees(0.02), abs=0.01)
    assert b["fig12a_written"] == "yes" and b["fig12a_deps1_ue_written"] == pytest.approx(
        -3.0, abs=0.3)
    assert b["fig12a_reversed"] == "" and math.isnan(b["fig12a_deps1_ue_reversed"])
    assert b["jobs_s"] == 12.5 and math.isnan(b["wall_s"]) and a["wall_s"] == 42.0
    assert b["sigma_healthy_ue"] > 0 and b["sigma_healthy_ue"] == a["sigma_healthy_ue"]
    assert "optimizer=adam" in a["overrides"]
    assert all(math.isnan(n[c]) for c in fd.SETS) and n["fig15_written"] == ""
    csv = pd.read_csv(tmp_path / "reports" / "fidelity" / "table.csv")
    assert list(csv["status"]) == ["done", "done", "not run"]
    md = (tmp_path / "reports" / "fidelity" / "README.md").read_text()
    assert "| noise0 | 6 | not run |" in md and "| paper |" in md


def test_every_row_is_an_mlflow_run_tagged_with_its_variant(tmp_path):
    from hexfdi import tracking

    cat = fd.parse_catalogue({"variants": [
        {"name": "baseline", "hypothesis": 0, "overrides": [], "description": "today"},
        {"name": "noise0", "hypothesis": 6, "overrides": ["sim.sensors.strain_noise=0.0"],
         "description": "no noise"}]})
    make_variant_study(tmp_path, "fid-baseline", wrong=(5.0,), theta_sign=-1.0)
    extra = [f"paths.results={tmp_path / 'results'}", f"paths.reports={tmp_path / 'reports'}"]
    table = fd.regenerate(cat, extra, command="test")
    assert all(table["mlflow_run_id"].str.len() > 0)
    runs = tracking.find_runs(compose(["study=fidelity", *extra]), stage="fidelity")
    tags = {r.tags["hexfdi.variant"]: r for r in runs}
    assert set(tags) == {"baseline", "noise0"}
    assert tags["noise0"].tags["hexfdi.fidelity.status"] == "not run"
    assert tags["baseline"].metrics["gust10_class"] == pytest.approx(100 * 181 / 182)
    assert "gust10_class" not in tags["noise0"].metrics
    assert json.loads(json.dumps(tags["baseline"].params))["overrides"] == ""

"""The fidelity study of issue 13: run one study per modelling variant, aggregate one table.

``python -m hexfdi.report.fidelity [--dry] [--only NAME,...] [--grid table1] [overrides ...]``
runs, for every variant of ``conf/fidelity/variants.yaml`` (baseline first, in catalogue order),
``snakemake -j2 all --config study=fid-<name> grid=<grid> 'overrides=[...]'`` (``--dry`` prints
the commands and runs nothing), then aggregates every finished study into
``<paths.reports>/fidelity/table.csv`` and ``README.md``. ``--aggregate`` (and ``hexfdi fidelity
[overrides]``) only aggregates. Extra Hydra overrides (e.g. ``tracking=off``,
``paths.results=...``) are appended to every study and used for reading them back.

Size (≈525 lines, one concern, kept whole): a fifth of it is this docstring's exact
definitions of the table's columns, which must sit beside the code that computes them; the rest
is the catalogue, the runner and the aggregation of one study per variant, each short and used
only here.

Catalogue: each variant's overrides are composed (:func:`hexfdi.config.compose`) before anything
runs, so a wrong key fails at once (exit 2, one line naming the variant). A variant whose composed
``sim`` section equals the baseline's (training-only: ``features.*``, ``model.*``) simulates
nothing: its records are the baseline's, shared through the content-addressed store
``results/sims/`` (workflow/rules/common.smk).

Row of a finished study (its ``table4.csv`` exists), definitions exact:

- Table 4 key figures from ``<report_dir>/table4.csv``: classification % of the sets
  ``gust5/unmodeled``, ``gust10/unmodeled``, ``healthy/unmodeled/severe``,
  ``healthy/modeled/light``; from the pooled fault line ``overall/faults``: quantification %,
  mean and std of |d̂ − d|, mean and max detection time, mean and max CI width, undetected count;
  and the lowest quantification % of the six rotor sets.
- ``sigma_healthy_ue``: the spread of the healthy window means about their 6-boom mean. From the
  training feature table (``paths.features``), windows of the healthy training records (health
  ``healthy``, phase ``train``, severe turbulence in Table 1): r_{s,w,i} = m_{s,w,i} − mean_j
  m_{s,w,j} for record s, window w, boom i; each (s, i) series is centred on its own mean (this
  removes the flight state's steady pattern, which the classifier sees as a state, not as noise);
  σ = sqrt(Σ (r − r̄_{s,i})² / Σ_s 6·(n_s − 1)), in µε. It measures what turbulence and noise leave
  in 1 s means, the quantity H1 moves (issue 13: 1.53 → 0.81 µε on one 120 s record).
- Fig. 15 and Fig. 12a checks on the records (``paths.sim_dir``), for both readings of the
  paper's vectors (``sim.gust.direction`` is where the air moves): *written* takes the paper's
  vector as that direction, *reversed* its opposite (the report's convention today). Fig. 15, the
  10 m/s gust 10(−i) at 5.5 m/s and 2.5 kg (``test-gust-g10-{mx|px}-v5.5-m2.5``): Δθ = mean θ over
  the gust's hold (start + rise to start + rise + hold, ``sim.gust``) − mean θ before the gust
  (t < start); reproduced when Δθ > 0 ("decreasing the nose-down pitch"). Fig. 12a, the 8.66 m/s
  gust 5(−i −j +k) (the figure-only scenarios ``figure-gust-g8.66-{mxmypz|pxpymz}-v5.5-m2.5``):
  Δ|ε₁| = mean |strain_out_1| over the hold − before the gust, in µε; reproduced when Δ|ε₁| < 0
  ("the absolute value of strain for boom 1 decreases"). A missing record leaves the check empty.
- ``jobs_s``: the sum of the job times of every Snakemake benchmark file of the study
  (``<study_dir>/benchmarks/*/*.tsv``, column ``s``; with -j2 the wall time is about half);
  ``wall_s``: the wall time of the last ``snakemake`` run this driver made of the study
  (``<study_dir>/fidelity_run.json``), empty when it did not run it.

A variant without a finished study is the row ``status = not run`` with every figure empty,
never estimated. Every row is also an MLflow run in the experiment ``hexfdi-fidelity``, tagged
``hexfdi.variant``, ``hexfdi.hypothesis`` and ``hexfdi.fidelity.status``, with the row's numbers
as metrics (hexfdi.tracking.start_run), so the MLflow UI compares the variants side by side.
"""

from __future__ import annotations

import argparse
import json
import math
import re
import shlex
import subprocess
import sys
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from hexfdi.config import CONF_DIR, ConfigError, compose

CATALOGUE = CONF_DIR / "fidelity" / "variants.yaml"
# the decision per hypothesis, argued from the paper's text and physics (hand-written, not
# generated): appended verbatim to the generated README
DECISIONS = CONF_DIR / "fidelity" / "decisions.md"
REPO = CONF_DIR.parent
STUDY_PREFIX = "fid-"
BASELINE = "baseline"
NAME_RE = re.compile(r"[a-z0-9][a-z0-9_-]*")
FIELDS = ("name", "hypothesis", "overrides", "description")
FIG_STATE = "v5.5-m2.5"  # paper Figs. 11b, 12a, 15: 5.5 m/s (2.5 kg, Fig. 11a)
# paper vector -> scenario direction token, for the two readings (module docstring)
FIG15 = {"written": f"test-gust-g10-mx-{FIG_STATE}", "reversed": f"test-gust-g10-px-{FIG_STATE}"}
FIG12A = {"written": f"figure-gust-g8.66-mxmypz-{FIG_STATE}",
          "reversed": f"figure-gust-g8.66-pxpymz-{FIG_STATE}"}
SETS = {"gust5_class": ("gust5/unmodeled", "classification"),
        "gust10_class": ("gust10/unmodeled", "classification"),
        "healthy_severe_class": ("healthy/unmodeled/severe", "classification"),
        "healthy_light_class": ("healthy/modeled/light", "classification"),
        "quantification": ("overall/faults", "quantification"),
        "err_mean": ("overall/faults", "err_mean"), "err_std": ("overall/faults", "err_std"),
        "det_mean": ("overall/faults", "det_mean"), "det_max": ("overall/faults", "det_max"),
        "ci_mean": ("overall/faults", "ci_mean"), "ci_max": ("overall/faults", "ci_max"),
        "n_undetected": ("overall/faults", "n_undetected")}
COLUMNS = ("variant", "hypothesis", "study", "status", *SETS, "quantification_min",
           "sigma_healthy_ue", "fig15_dtheta_deg_written", "fig15_dtheta_deg_reversed",
           "fig15_written", "fig15_reversed", "fig12a_deps1_ue_written",
           "fig12a_deps1_ue_reversed", "fig12a_written", "fig12a_reversed", "jobs_s", "wall_s",
           "overrides", "description", "mlflow_run_id")
NOT_RUN = "not run"
DONE = "done"


# --------------------------------------------------------------------------------------------
# the catalogue
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Variant:
    name: str
    hypothesis: int
    overrides: tuple[str, ...]
    description: str

    @property
    def study(self) -> str:
        return f"{STUDY_PREFIX}{self.name}"


def parse_catalogue(data: Any, source: str = "variants") -> list[Variant]:
    """Variants from the catalogue's mapping; one-line ConfigError on any malformed entry."""
    items = data.get("variants") if isinstance(data, Mapping) else None
    if not isinstance(items, list) or not items:
        raise ConfigError(f"{source}: 'variants' must be a non-empty list")
    out: list[Variant] = []
    for j, v in enumerate(items):
        key = f"{source}.variants[{j}]"
        if not isinstance(v, Mapping):
            raise ConfigError(f"{key} = {v!r} must be a mapping with {', '.join(FIELDS)}")
        extra = sorted(set(v) - set(FIELDS))
        if extra:
            raise ConfigError(f"{key}: unknown field(s) {extra}; allowed: {', '.join(FIELDS)}")
        name = v.get("name")
        if not isinstance(name, str) or not NAME_RE.fullmatch(name):
            raise ConfigError(f"{key}.name = {name!r} must match [a-z0-9][a-z0-9_-]* "
                              f"(the study folder {STUDY_PREFIX}<name>)")
        h = v.get("hypothesis")
        if isinstance(h, bool) or not isinstance(h, int) or not 0 <= h <= 8:
            raise ConfigError(f"{key}.hypothesis = {h!r} must be an integer 0-8 "
                              "(0 baseline, 1-7 issue 13, 8 the numerics of issue 19)")
        ovs = v.get("overrides", [])
        if not isinstance(ovs, list) or not all(isinstance(o, str) and "=" in o for o in ovs):
            raise ConfigError(f"{key}.overrides = {ovs!r} must be a list of key=value strings")
        desc = v.get("description")
        if not isinstance(desc, str) or not desc.strip() or "\n" in desc.strip():
            raise ConfigError(f"{key}.description = {desc!r} must be one non-empty line")
        if any(x.name == name for x in out):
            raise ConfigError(f"{key}.name = {name!r} is used twice")
        out.append(Variant(name, int(h), tuple(ovs), desc.strip()))
    if out[0].name != BASELINE:
        raise ConfigError(f"{source}.variants[0].name = {out[0].name!r}: the first variant must "
                          f"be '{BASELINE}' (the others may reuse its records)")
    return out


def load_catalogue(path: str | Path = CATALOGUE) -> list[Variant]:
    import yaml

    p = Path(path)
    if not p.exists():
        raise ConfigError(f"catalogue = '{p}' does not exist")
    return parse_catalogue(yaml.safe_load(p.read_text(encoding="utf-8")), p.name)


def select(variants: Sequence[Variant], only: Sequence[str] = ()) -> list[Variant]:
    names = [v.name for v in variants]
    bad = [n for n in only if n not in names]
    if bad:
        raise ConfigError(f"--only {bad[0]!r} is not a variant; known: {', '.join(names)}")
    return [v for v in variants if not only or v.name in only]


def compose_variant(v: Variant, extra: Sequence[str] = (), grid: str = "table1") -> Any:
    """The variant's study config, composed as its Snakemake run composes it (its study, the
    grid, the study-only setting of common.smk, its overrides, then ``extra``)."""
    try:
        return compose([f"study={v.study}", f"grid={grid}", "sim.on_divergence=truncate",
                        *v.overrides, *extra])
    except ConfigError as e:
        raise ConfigError(f"variant '{v.name}' (overrides {list(v.overrides)}): {e}") from None


def study_overrides(variants: Sequence[Variant], extra: Sequence[str] = (),
                    grid: str = "table1") -> dict[str, list[str]]:
    """name -> the override list of its Snakemake run; validates every variant by composing it.
    Records are shared by sim config (``results/sims/``), so no variant needs a path override."""
    out = {}
    for v in variants:
        compose_variant(v, extra, grid)
        out[v.name] = [*v.overrides, *extra]
    return out


def snakemake_argv(v: Variant, overrides: Sequence[str], grid: str = "table1", jobs: int = 2
                   ) -> list[str]:
    return [sys.executable, "-m", "snakemake", f"-j{jobs}", "all", "--config",
            f"study={v.study}", f"grid={grid}", f"overrides={json.dumps(list(overrides))}"]


def printable(argv: Sequence[str]) -> str:
    """The command as a user would type it (``snakemake`` instead of ``python -m snakemake``)."""
    args = list(argv)
    if args[:3] == [sys.executable, "-m", "snakemake"]:
        args = ["snakemake", *args[3:]]
    return shlex.join(args)


# --------------------------------------------------------------------------------------------
# measurements of one study (pure functions of its files)
# --------------------------------------------------------------------------------------------


def healthy_window_sigma(features: pd.DataFrame) -> float:
    """σ (µε) of the healthy training window means about their 6-boom mean (module docstring)."""
    cols = [f"mean_strain_out_{i}" for i in range(1, 7)]
    f = features
    sel = (f["health"] == "healthy") & (f["phase"] == "train")
    f = f.loc[sel, ["scenario_id", *cols]]
    if f.empty:
        return math.nan
    m = f[cols].to_numpy(np.float64) * 1e6
    r = m - m.mean(axis=1, keepdims=True)
    ss, dof = 0.0, 0
    for _, idx in f.groupby("scenario_id").indices.items():
        rs = r[idx]
        if len(rs) < 2:
            continue
        ss += float(((rs - rs.mean(axis=0)) ** 2).sum())
        dof += rs.shape[1] * (len(rs) - 1)
    return math.sqrt(ss / dof) if dof else math.nan


def gust_change(record: pd.DataFrame, column: str, start: float, rise: float, hold: float,
                absolute: bool = False) -> float:
    """Mean of ``column`` over the gust's hold minus its mean before the gust (t < start)."""
    t = record["t"].to_numpy(np.float64)
    x = record[column].to_numpy(np.float64)
    if absolute:
        x = np.abs(x)
    before = (t < start)
    during = (t >= start + rise) & (t <= start + rise + hold)
    if not before.any() or not during.any():
        return math.nan
    return float(x[during].mean() - x[before].mean())


def job_seconds(study_dir: Path) -> float:
    from hexfdi.stages.report import benchmarks

    b = benchmarks(study_dir)
    return float(b["total_s"].sum()) if not b.empty else math.nan


def _table4_values(table: pd.DataFrame) -> dict[str, float]:
    t = table.set_index("set")
    out = {}
    for col, (key, m) in SETS.items():
        out[col] = float(t.loc[key, m]) if key in t.index and m in t.columns else math.nan
    rotor = t[[str(k).startswith("rotor") for k in t.index]]
    out["quantification_min"] = (float(rotor["quantification"].min()) if len(rotor)
                                 else math.nan)
    return out


def _figure_checks(sim_dir: Path, gust: tuple[float, float, float]) -> dict[str, Any]:
    from hexfdi.io import read_record

    out: dict[str, Any] = {}
    for reading in ("written", "reversed"):
        p = sim_dir / f"{FIG15[reading]}.parquet"
        d = math.nan
        if p.exists():
            d = math.degrees(gust_change(read_record(p)[0], "theta", *gust))
        out[f"fig15_dtheta_deg_{reading}"] = d
        out[f"fig15_{reading}"] = "" if math.isnan(d) else ("yes" if d > 0 else "no")
        p = sim_dir / f"{FIG12A[reading]}.parquet"
        e = math.nan
        if p.exists():
            e = 1e6 * gust_change(read_record(p)[0], "strain_out_1", *gust, absolute=True)
        out[f"fig12a_deps1_ue_{reading}"] = e
        out[f"fig12a_{reading}"] = "" if math.isnan(e) else ("yes" if e < 0 else "no")
    return out


def gust_timing(v: Variant, extra: Sequence[str] = (), grid: str = "table1"
                ) -> tuple[float, float, float]:
    """(start, rise, hold) s of the variant's 1-cosine gust (conf/sim/gust/one_minus_cosine)."""
    g = compose_variant(v, ["sim/gust=one_minus_cosine", *extra], grid).sim.gust
    return float(g.start), float(g.rise), float(g.hold)


def study_row(v: Variant, cfg: Any, overrides: Sequence[str],
              gust: tuple[float, float, float]) -> dict[str, Any]:
    """The table row of one variant from its study's files; 'not run' when unfinished."""
    row: dict[str, Any] = {c: math.nan for c in COLUMNS}
    row.update({"variant": v.name, "hypothesis": v.hypothesis, "study": v.study,
                "overrides": " ".join(overrides), "description": v.description,
                "mlflow_run_id": ""})
    for c in ("fig15_written", "fig15_reversed", "fig12a_written", "fig12a_reversed"):
        row[c] = ""
    table = Path(cfg.paths.report_dir) / "table4.csv"
    if not table.exists():
        row["status"] = NOT_RUN
        return row
    row["status"] = DONE
    row.update(_table4_values(pd.read_csv(table)))
    feats = Path(cfg.paths.features)
    if feats.exists():
        row["sigma_healthy_ue"] = healthy_window_sigma(pd.read_parquet(feats))
    row.update(_figure_checks(Path(cfg.paths.sim_dir), gust))
    sd = Path(cfg.paths.study_dir)
    row["jobs_s"] = job_seconds(sd)
    run = sd / "fidelity_run.json"
    if run.exists():
        row["wall_s"] = float(json.loads(run.read_text()).get("wall_s", math.nan))
    return row


# --------------------------------------------------------------------------------------------
# aggregation, outputs, MLflow
# --------------------------------------------------------------------------------------------


def _paths(ovs: Sequence[str]) -> list[str]:
    return [o for o in ovs if o.startswith("paths.")]


def aggregate(variants: Sequence[Variant], extra: Sequence[str] = (), grid: str = "table1"
              ) -> pd.DataFrame:
    """One row per variant (catalogue order), 'not run' for studies that have not finished."""
    ovs = study_overrides(variants, extra, grid)
    rows = []
    for v in variants:
        cfg = compose_variant(v, [*extra, *_paths(ovs[v.name])], grid)
        own = [o for o in ovs[v.name] if o not in extra]  # the variant's, not the run's
        rows.append(study_row(v, cfg, own, gust_timing(v, extra, grid)))
    return pd.DataFrame(rows, columns=list(COLUMNS))


def _fmt(x: Any, digits: int) -> str:
    if isinstance(x, str):
        return x
    if x is None or not math.isfinite(float(x)):
        return ""
    return f"{float(x):.{digits}f}"


MD_COLUMNS = (("variant", "variant", 0), ("hypothesis", "H", 0), ("status", "status", 0),
              ("gust5_class", "gust 5 %", 1), ("gust10_class", "gust 10 %", 1),
              ("healthy_severe_class", "healthy severe %", 1),
              ("healthy_light_class", "healthy light %", 1),
              ("quantification", "quant. %", 1), ("quantification_min", "quant. min set %", 1),
              ("err_mean", "mean abs(d̂−d)", 2), ("err_std", "std abs(d̂−d)", 2),
              ("det_mean", "det. mean s", 3), ("det_max", "det. max s", 1),
              ("ci_mean", "CI width %", 1), ("sigma_healthy_ue", "σ healthy µε", 2),
              ("fig15_written", "Fig. 15 (written)", 0),
              ("fig15_reversed", "Fig. 15 (reversed)", 0),
              ("fig12a_written", "Fig. 12a (written)", 0),
              ("fig12a_reversed", "Fig. 12a (reversed)", 0), ("jobs_s", "job s", 0),
              ("wall_s", "wall s", 0))
PAPER_ROW = {"variant": "paper", "gust5_class": 99.3, "gust10_class": 99.6,
             "healthy_severe_class": 100.0, "healthy_light_class": 100.0, "err_mean": 4.7,
             "err_std": 3.2, "det_max": 0.3, "ci_mean": 18.0, "fig15_written": "yes",
             "fig12a_written": "yes"}


def to_markdown(table: pd.DataFrame, command: str) -> str:
    head = "| " + " | ".join(h for _, h, _ in MD_COLUMNS) + " |"
    lines = ["# Fidelity study (issue 13): one study per modelling variant", "",
             f"Regenerated by `{command}`; definitions of every column in "
             "`hexfdi/report/fidelity.py` (module docstring). Rows of studies that have not "
             "finished read 'not run'; nothing is estimated. The paper's row gives its Table 4 "
             "values (pooled figures, §IV.B) and the figures' signs as its text describes them.",
             "", head, "|" + "---|" * len(MD_COLUMNS)]
    paper = {c: PAPER_ROW.get(c, "") for c, _, _ in MD_COLUMNS}
    for r in [paper, *table.to_dict("records")]:
        cells = []
        for c, _, d in MD_COLUMNS:
            x = r.get(c, "")
            cells.append(str(x) if c in ("variant", "hypothesis", "status") else _fmt(x, d))
        lines.append("| " + " | ".join(cells) + " |")
    lines += ["", "Fig. 15: Δθ > 0 over the 10(−i) gust's hold (less nose-down pitch); Fig. 12a: "
              "Δ|ε₁| < 0 over the 5(−i −j +k) gust's hold. *written*: the paper's vector is the "
              "direction the air moves; *reversed*: its opposite (the report's convention).",
              "σ healthy: spread of the healthy training window means about their 6-boom mean, "
              "each record and boom centred on its own mean. job s: sum of the Snakemake "
              "benchmark times; wall s: the driver's measured run.", "", "## Variants", ""]
    lines += [f"- `{r['variant']}` (H{r['hypothesis']}, study `{r['study']}`): "
              f"{r['description']}. Overrides: `{r['overrides'] or '(none)'}`"
              for r in table.to_dict("records")]
    if DECISIONS.is_file():
        lines += ["", DECISIONS.read_text(encoding="utf-8").rstrip()]
    return "\n".join(lines) + "\n"


def write_outputs(table: pd.DataFrame, out_dir: Path, command: str) -> list[Path]:
    from hexfdi.atomic import atomic_path

    files = []
    for name, text in (("table.csv", table.to_csv(index=False, float_format="%.6g")),
                       ("README.md", to_markdown(table, command))):
        path = out_dir / name
        with atomic_path(path) as tmp:
            tmp.write_text(text, encoding="utf-8")
        files.append(path)
    return files


def track(table: pd.DataFrame, extra: Sequence[str] = ()) -> list[str]:
    """One MLflow run per row in the experiment ``hexfdi-fidelity``; the run ids (or '')."""
    from hexfdi import tracking

    cfg = compose(["study=fidelity", *[o for o in extra if o.startswith(("tracking", "paths"))]])
    if not bool(cfg.tracking.enabled):
        return [""] * len(table)
    batch = time.strftime("%Y%m%dT%H%M%S")
    ids = []
    for r in table.to_dict("records"):
        tags = {"hexfdi.variant": r["variant"], "hexfdi.hypothesis": str(r["hypothesis"]),
                "hexfdi.variant_study": r["study"], "hexfdi.fidelity.status": r["status"],
                "hexfdi.fidelity.batch": batch}
        with tracking.start_run(cfg, "fidelity", run_name=r["variant"], tags=tags,
                                log_config=False) as tr:
            tr.log_params({"overrides": r["overrides"], "description": r["description"]})
            tr.log_metrics({k: float(v) for k, v in r.items()
                            if isinstance(v, (int, float)) and not isinstance(v, bool)
                            and k != "hypothesis" and math.isfinite(float(v))})
            ids.append(tr.run_id or "")
    return ids


def regenerate(variants: Sequence[Variant], extra: Sequence[str] = (), grid: str = "table1",
               command: str = "python -m hexfdi.report.fidelity --aggregate") -> pd.DataFrame:
    """Aggregate, log every row to MLflow, write table.csv and README.md; the table."""
    table = aggregate(variants, extra, grid)
    table["mlflow_run_id"] = track(table, extra)
    cfg = compose(["study=fidelity", *[o for o in extra if o.startswith("paths")]])
    out = Path(cfg.paths.reports) / "fidelity"
    write_outputs(table, out, command)
    done = int((table["status"] == DONE).sum())
    print(f"hexfdi fidelity: {done} of {len(table)} variants finished -> {out}/table.csv",
          file=sys.stderr)
    return table


# --------------------------------------------------------------------------------------------
# running the studies
# --------------------------------------------------------------------------------------------


def run_studies(variants: Sequence[Variant], extra: Sequence[str] = (), grid: str = "table1",
                jobs: int = 2, dry: bool = False, out: Any = None) -> int:
    """Run (or print) each variant's Snakemake study in turn; the first failing exit code or 0.

    Every variant is composed first, so a wrong key stops before any study starts."""
    out = out or sys.stdout
    ovs = study_overrides(variants, extra, grid)
    rc = 0
    for v in variants:
        argv = snakemake_argv(v, ovs[v.name], grid, jobs)
        print(printable(argv), file=out, flush=True)
        if dry:
            continue
        t0 = time.perf_counter()
        res = subprocess.run(argv, cwd=REPO, check=False)
        wall = time.perf_counter() - t0
        cfg = compose_variant(v, [*extra, *_paths(ovs[v.name])], grid)
        run_file = Path(cfg.paths.study_dir) / "fidelity_run.json"
        if Path(cfg.paths.study_dir).is_dir():
            from hexfdi.atomic import atomic_path

            with atomic_path(run_file) as tmp:
                tmp.write_text(json.dumps({"wall_s": wall, "returncode": res.returncode,
                                           "argv": argv[1:]}), encoding="utf-8")
        if res.returncode and not rc:
            rc = res.returncode
        print(f"hexfdi fidelity: {v.study} exit {res.returncode} in {wall:.0f} s", file=out,
              flush=True)
    return rc


def run(cfg: Any) -> int:
    """``hexfdi fidelity [overrides]``: aggregate the finished studies (no study is run)."""
    extra = [f"paths.results={cfg.paths.results}", f"paths.reports={cfg.paths.reports}"]
    if not bool(cfg.tracking.enabled):
        extra.append("tracking=off")
    elif str(cfg.tracking.uri):
        extra.append(f"tracking.uri={cfg.tracking.uri}")
    regenerate(load_catalogue(), extra, command="hexfdi fidelity")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m hexfdi.report.fidelity",
                                description="Run the fidelity studies of issue 13 and "
                                            "regenerate reports/fidelity/.")
    p.add_argument("overrides", nargs="*", help="Hydra overrides appended to every study")
    p.add_argument("--dry", action="store_true", help="print the study commands, run nothing")
    p.add_argument("--aggregate", action="store_true", help="only regenerate the table")
    p.add_argument("--only", default="", metavar="NAME[,NAME]",
                   help="these variants only (comma-separated)")
    p.add_argument("--grid", default="table1", help="conf/grid/<grid>.yaml (default table1)")
    p.add_argument("-j", "--jobs", type=int, default=2, help="Snakemake jobs (default 2)")
    p.add_argument("--catalogue", default=str(CATALOGUE), help="the variant catalogue")
    argv = list(sys.argv[1:] if argv is None else argv)
    a = p.parse_args(argv)
    try:
        variants = select(load_catalogue(a.catalogue), [n for n in a.only.split(",") if n])
        if a.aggregate:
            regenerate(variants, a.overrides, a.grid,
                       command=shlex.join(["python", "-m", "hexfdi.report.fidelity", *argv]))
            return 0
        rc = run_studies(variants, a.overrides, a.grid, a.jobs, a.dry)
        if not a.dry:
            regenerate(variants, a.overrides, a.grid,
                       command=shlex.join(["python", "-m", "hexfdi.report.fidelity", *argv]))
        return rc
    except ConfigError as e:
        print(f"hexfdi fidelity: error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())

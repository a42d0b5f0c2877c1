"""The Snakemake workflow: dry runs of Table 1, of a variant study and of the SLURM profile, and
one real run of the smoke study that is killed with SIGKILL mid-simulation and then resumed
with plain ``snakemake -j2 all``."""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import time
from collections import Counter
from pathlib import Path

import pandas as pd
import pyarrow.parquet as pq
import pytest

from hexfdi.config import compose
from hexfdi.io import open_dataset, read_record, read_scenario_meta
from hexfdi.scenarios import batches, expand_grid, monitor_batches

REPO = Path(__file__).resolve().parent.parent
# code_trigger=false: other engineers edit hexfdi/ while these tests run; a source change would
# (rightly) rerun jobs between the run and the rerun checks below
SMOKE = ["grid=smoke", "study=smoke", "code_trigger=false", 'overrides=["tracking=off"]']


def snakemake(workdir: Path, *args: str, check: bool = True, timeout: float = 600,
              **popen) -> subprocess.CompletedProcess:
    cmd = [sys.executable, "-m", "snakemake", "-s", str(REPO / "Snakefile"), "--directory",
           str(workdir), *args]
    res = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, **popen)
    if check and res.returncode != 0:
        raise AssertionError(f"{' '.join(cmd)} failed:\n{res.stdout[-4000:]}\n{res.stderr[-4000:]}")
    return res


def jobs(text: str) -> list[tuple[str, list[str]]]:
    """(rule, outputs) of every job block Snakemake printed."""
    out: list[tuple[str, list[str]]] = []
    for m in re.finditer(r"^(?:local)?rule (\S+):\n((?:    .*\n)*)", text, re.M):
        outs = re.search(r"^    output: (.*)$", m.group(2), re.M)
        out.append((m.group(1), outs.group(1).split(", ") if outs else []))
    return out


def family(rule: str) -> str:
    return rule.split("_")[0] if rule.startswith(("simulate_", "link_", "monitor_")) else rule


def dry(workdir: Path, *config: str, extra: tuple[str, ...] = ()) -> str:
    res = snakemake(workdir, "-n", "-j2", "all", *extra, *(["--config", *config] if config else []))
    return res.stdout + res.stderr


# ------------------------------------------------------------------ dry runs


def test_table1_dry_run_has_the_expected_jobs_per_rule(tmp_path):
    text = dry(tmp_path)
    assert "Using workflow specific profile" in text and "profiles/default" in text
    js = jobs(text)
    per_rule = Counter(family(r) for r, _ in js)
    table1 = expand_grid(compose(["grid=table1"]).grid)
    # the workflow's defaults: sim_batch_seconds 2400, monitor_batch 140 (common.smk)
    n_sim_jobs = len(batches(table1, 2400.0))
    n_mon_jobs = len(monitor_batches(batches(table1, 2400.0), 140))
    assert (n_sim_jobs, n_mon_jobs) == (12, 6)
    assert per_rule == {"scenarios": 1, "simulate": n_sim_jobs, "link": n_sim_jobs,
                        "mlflow_init": 1, "features": 1, "train": 1, "monitor": n_mon_jobs,
                        "report": 1, "all": 1}
    outs = Counter(family(r) for r, o in js for _ in o)
    assert outs["simulate"] == 754 and outs["link"] == 754 and outs["monitor"] == 554  # + 2 figure-only
    store = {o for r, os_ in js if family(r) == "simulate" for o in os_}
    assert len(store) == 754 and all(re.fullmatch(r"results/sims/[0-9a-f]{20}\.parquet", o)
                                     for o in store)
    sims = {o for r, os_ in js if family(r) == "link" for o in os_}
    assert len(sims) == 754 and all(re.fullmatch(r"results/default/sim/[\w.+-]+\.parquet", o)
                                    for o in sims)
    assert "results/default/sim/train-fault-r1-d50-v6-m3.parquet" in sims
    assert {o for r, os_ in js if r == "scenarios" for o in os_} == {
        "results/default/scenarios.parquet"}


def test_variant_study_writes_only_into_its_own_folder(tmp_path):
    text = dry(tmp_path, "study=gust10", 'overrides=["sim.gust.magnitude=10"]')
    outs = [o for _, os_ in jobs(text) for o in os_]
    assert len(outs) > 1300
    # its own folders, and new records in the shared store (its sim config differs)
    assert all(o.startswith(("results/gust10/", "reports/gust10/", "results/sims/"))
               for o in outs), outs[:5]
    assert "results/default" not in text
    assert "'sim.gust.magnitude=10'" in text or "sim.gust.magnitude=10" in text


def test_slurm_profile_dry_run_requests_resources(tmp_path):
    pytest.importorskip("snakemake_executor_plugin_slurm",
                        reason="the SLURM executor is the [slurm] extra (in [dev] too)")
    profile = ("--workflow-profile", str(REPO / "workflow/profiles/slurm"))
    text = dry(tmp_path, "grid=smoke", "slurm_account=hexfdi", "slurm_partition=batch",
               extra=profile)
    assert "workflow/profiles/slurm" in text and "<account>" not in text
    blocks = {m.group(1): m.group(2) for m in
              re.finditer(r"^(?:local)?rule (\S+):\n((?:    .*\n)*)", text, re.M)}
    # account and partition from the command line reach every cluster rule, no local rule
    for rule, block in blocks.items():
        cluster = family(rule) in ("simulate", "features", "train", "monitor", "report")
        assert bool(re.search(r"slurm_account=hexfdi\b", block)) == cluster, rule
        assert bool(re.search(r"slurm_partition=batch\b", block)) == cluster, rule
    bare = dry(tmp_path, "grid=smoke", extra=profile)  # none given: sbatch's own defaults
    assert "slurm_account" not in bare and "slurm_partition" not in bare
    assert re.search(r"mem_mb=8000", blocks["train"]) and re.search(r"runtime=120",
                                                                    blocks["train"])
    assert not re.search(r"cpus_per_task=[2-9]", blocks["train"])  # it fits on one thread
    sim = next(v for k, v in blocks.items() if k.startswith("simulate_"))
    assert re.search(r"mem_mb=1500", sim) and re.search(r"runtime=\d+", sim)


def test_bad_config_fails_at_parse_time_with_the_key(tmp_path):
    res = snakemake(tmp_path, "-n", "-j1", "--config", "grid=smoke",
                    'overrides=["sim.flight.weight=9.0"]', check=False)
    assert res.returncode != 0
    assert "sim.flight.weight" in res.stdout + res.stderr
    res = snakemake(tmp_path, "-n", "-j1", "--config", "gird=smoke", check=False)
    assert res.returncode != 0 and "unknown key" in res.stdout + res.stderr


# ------------------------------------------------------------------ a real run, killed and resumed


@pytest.fixture(scope="module")
def smoke_run(tmp_path_factory):
    """Run the smoke study, SIGKILL Snakemake and its jobs as soon as the first record exists
    (the other simulation jobs are mid-run), check what is on disk, then resume with the plain
    command. Returns (workdir, facts)."""
    wd = tmp_path_factory.mktemp("smoke")
    sim_dir = wd / "results/sims"  # the shared store the simulate jobs write
    cmd = [sys.executable, "-m", "snakemake", "-s", str(REPO / "Snakefile"), "--directory",
           str(wd), "-j2", "all", "--config", *SMOKE]
    with open(wd / "killed.log", "w") as log:
        proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT,
                                start_new_session=True)
        t0 = time.time()
        try:
            while time.time() - t0 < 300 and proc.poll() is None:
                if list(sim_dir.glob("*.parquet")):
                    break
                time.sleep(0.05)
        finally:
            os.killpg(proc.pid, signal.SIGKILL)  # Snakemake and every job it started
            proc.wait(timeout=30)
    facts: dict = {"returncode": proc.returncode,
                   "after_kill": sorted(p.name for p in sim_dir.glob("*.parquet")),
                   "incomplete": len(list((wd / ".snakemake/incomplete").glob("*"))),
                   "locks": len(list((wd / ".snakemake/locks").glob("*.lock")))}
    bad = []
    for p in sim_dir.glob("*.parquet"):  # every visible record must be whole
        try:
            pq.read_table(p)
            read_scenario_meta(p)
        except Exception as e:  # noqa: BLE001 - any failure is the finding
            bad.append(f"{p.name}: {e}")
    facts["unreadable_after_kill"] = bad
    t1 = time.time()
    res = snakemake(wd, "-j2", "all", "--config", *SMOKE, timeout=900)
    facts["resume_s"] = time.time() - t1
    facts["resume_log"] = res.stdout + res.stderr
    return wd, facts


def test_kill_9_mid_simulation_leaves_no_truncated_record(smoke_run):
    _, f = smoke_run
    assert f["returncode"] == -signal.SIGKILL
    n = len(expand_grid(compose(["grid=smoke"]).grid))
    assert 1 <= len(f["after_kill"]) < n  # killed mid-simulation
    # jobs were in flight; no Snakemake lock is left (nolock: the per-study kernel lock died
    # with the process)
    assert f["incomplete"] >= 1 and f["locks"] == 0
    assert f["unreadable_after_kill"] == []


def test_plain_rerun_resumes_and_completes_every_stage(smoke_run):
    wd, f = smoke_run
    assert "already running" not in f["resume_log"]
    grid = expand_grid(compose(["grid=smoke"]).grid)
    study = wd / "results/smoke"
    for s in grid:
        df, meta = read_record(study / "sim" / f"{s.id}.parquet")
        assert meta["id"] == s.id and meta["seed"] == s.seed and meta["health"] == s.health
        assert len(df) == round(s.duration * 10)
    assert not list((study / "sim").glob(".*.tmp")) and not list((wd / "results/sims").glob(".*"))
    assert all((study / "sim" / f"{s.id}.parquet").is_symlink() for s in grid)
    assert (study / "features/train.parquet").exists()
    model = json.loads((study / "model/model.json").read_text())
    assert model["classes"] == [0, 1, 2, 6]
    for s in grid:
        if s.phase == "test":
            assert (study / "monitor" / f"{s.id}.parquet").exists()
    assert (wd / "reports/smoke/table4.md").read_text().strip()


def test_index_matches_the_records_and_reads_as_a_dataset(smoke_run):
    wd, _ = smoke_run
    study = wd / "results/smoke"
    index = pd.read_parquet(study / "scenarios.parquet")
    assert len(index) == 15 and set(index["phase"]) == {"train", "test"}
    for row in index.to_dict("records"):
        meta = read_scenario_meta(wd / row["file"])
        assert meta["config_hash"] == row["config_hash"] and meta["seed"] == row["seed"]
    tbl = open_dataset(sorted((study / "sim").glob("*.parquet"))).to_table(
        columns=["scenario_id", "t", "strain_out_1"])
    joined = tbl.to_pandas().astype({"scenario_id": str}).merge(
        index[["id", "health"]], left_on="scenario_id", right_on="id")
    assert set(joined["health"]) == {"healthy", "gust", "rotor1", "rotor2", "rotor6"}


def test_every_job_has_a_log_and_a_benchmark(smoke_run):
    wd, _ = smoke_run
    study = wd / "results/smoke"
    logs = {p.relative_to(study / "logs").parts[0] for p in (study / "logs").rglob("*.log")}
    assert logs >= {"scenarios", "simulate", "features", "train", "monitor", "report"}
    bench = sorted((study / "benchmarks").rglob("*.tsv"))
    assert {p.parent.name for p in bench} >= {"simulate", "features", "train", "monitor",
                                               "report", "scenarios"}
    b = pd.read_csv(bench[0], sep="\t")
    assert {"s", "max_rss"} <= set(b.columns)
    sim_log = next((study / "logs/simulate").glob("*.log")).read_text()
    assert re.search(r"\[simulate\] \d+/\d+ \S+: compose [\d.]+ s, run [\d.]+ s", sim_log)


def test_nothing_reruns_unless_a_config_value_it_reads_changes(smoke_run):
    wd, _ = smoke_run
    same = dry(wd, *SMOKE)
    assert jobs(same) == [] and "Nothing to be done" in same
    model = Counter(family(r) for r, _ in jobs(dry(
        wd, *SMOKE[:3], 'overrides=["tracking=off","model.perceptron.lr=0.1"]')))
    assert set(model) == {"train", "monitor", "report", "all"}
    sim = Counter(family(r) for r, _ in jobs(dry(
        wd, *SMOKE[:3], 'overrides=["tracking=off","sim.sensors.strain_noise=1e-6"]')))
    assert sim["simulate"] == len(batches(expand_grid(compose(["grid=smoke"]).grid), 2400.0))  # the workflow default
    assert sim["scenarios"] == 1 and sim["features"] == 1


def test_stale_locks_are_cleared_only_when_no_run_is_alive(tmp_path):
    import fcntl

    locks = tmp_path / ".snakemake/locks"
    locks.mkdir(parents=True)
    (locks / "0.output.lock").write_text("results/smoke/scenarios.parquet\n")
    fd = os.open(tmp_path / ".snakemake/hexfdi.lock", os.O_RDWR | os.O_CREAT)
    try:
        fcntl.flock(fd, fcntl.LOCK_SH)  # a live run of this workflow
        res = snakemake(tmp_path, "-n", "-j1", "--config", "grid=smoke", check=False)
        assert (locks / "0.output.lock").exists(), res.stdout + res.stderr
    finally:
        os.close(fd)  # that run ends (or is killed: the kernel releases the lock alike)
    res = snakemake(tmp_path, "-n", "-j1", "--config", "grid=smoke")
    assert not (locks / "0.output.lock").exists()
    assert "stale Snakemake lock" in res.stderr + res.stdout


def test_html_report_opens_on_the_study_and_sorts_figures_by_number(smoke_run, tmp_path):
    wd, _ = smoke_run
    out = wd / "report.html"
    snakemake(wd, "--report", str(out), "--config", *SMOKE)
    html = out.read_text(errors="replace")
    assert "hexfdi study" in html and "smoke" in html  # workflow/report/workflow.rst
    figs = re.findall(r"Fig\. (\d+[a-z]?)", html)
    assert figs and all(len(re.match(r"\d+", f).group()) == 2 for f in figs), figs[:10]


def _common_smk_function(name):
    """A self-contained top-level function of workflow/rules/common.smk, executed on its own."""
    import ast

    tree = ast.parse((REPO / "workflow/rules/common.smk").read_text())  # no rules: plain Python
    fn = next(n for n in tree.body if isinstance(n, ast.FunctionDef) and n.name == name)
    ns: dict = {}
    exec(compile(ast.Module([fn], type_ignores=[]), "common.smk", "exec"), ns)
    return ns[name]


def test_only_the_schedulers_reevaluation_timers_are_cancelled_at_the_end_of_a_run():
    import threading

    cancel = _common_smk_function("cancel_reevaluation_timers")

    class JobScheduler:  # Snakemake's spelling of the method that makes these timers
        def _schedule_reevalutation(self, delay):
            t = threading.Timer(delay, lambda: None)
            t.start()
            return t

    pending = JobScheduler()._schedule_reevalutation(600.0)
    other = threading.Timer(600.0, lambda: None)
    other.start()
    try:
        cancel()
        pending.join(timeout=10.0)
        assert not pending.is_alive()  # the interpreter no longer waits for it at exit
        assert other.is_alive()
    finally:
        other.cancel()
        pending.cancel()

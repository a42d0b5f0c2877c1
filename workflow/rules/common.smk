# Helpers of the hexfdi workflow (no rules here). Parse-time work is one Hydra composition of the
# study plus one per distinct group selection of its scenarios (~1 s in all); the only file it
# touches is .snakemake/hexfdi.lock (see "resuming after kill -9" below).
import hashlib
import json
import math
import shlex
import sys
from pathlib import Path

REPO = Path(workflow.basedir).resolve()  # not the cwd: --directory must keep working
PY = sys.executable  # the interpreter (venv) running Snakemake runs the jobs too
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

from hexfdi.config import (  # noqa: E402
    ConfigError,
    compose,
    config_hash,
    normalise_overrides,
    to_dict,
)
from hexfdi.scenarios import (  # noqa: E402
    batches,
    expand_grid,
    monitor_batches,
    record_key,
)

# ------------------------------------------------------------------ Snakemake-level config
# Only run-time switches live here; every scientific parameter is in conf/ (Hydra).
DEFAULTS = {
    "study": "default",  # results/<study>/, reports/<study>/
    "grid": "table1",  # conf/grid/<grid>.yaml
    "overrides": [],  # Hydra overrides of the study, appended after each scenario's own
    # simulated seconds per simulate job (<= 0: one per job); each job pays ~2.2 s of start-up
    # (interpreter, imports, numba cache): at 600 s that was a quarter of the fast study's
    # simulation CPU; 2,400 s gives 12 jobs for Table 1 (docs/timings.md)
    "sim_batch_seconds": 2400.0,
    # at most this many records per monitor job (<= 0: one per job), each job the test records
    # of whole consecutive simulate jobs (scenarios.monitor_batches): Table 1's 554 in 6 jobs
    "monitor_batch": 140,
    "sim_wall_per_sim_s": 0.05,  # expected wall s per simulated s (SLURM runtime requests)
    "code_trigger": True,  # a change of a stage's hexfdi source reruns that stage's jobs
    # SLURM only: sbatch -A / -p of every cluster job ('' = the executor guesses the account
    # and sbatch takes the default partition); the profile stays free of placeholders
    "slurm_account": "",
    "slurm_partition": "",
    # rule adopt_records only: take the equal-config records of this other study (its docstring)
    "adopt_from": "",
}
for _k, _v in DEFAULTS.items():
    config.setdefault(_k, _v)
# study_overrides is derived below; a cluster job may receive it back with the config
_unknown = sorted(set(config) - set(DEFAULTS) - {"study_overrides"})
if _unknown:
    raise ValueError(f"--config: unknown key(s) {_unknown}; known: {sorted(DEFAULTS)}")
if isinstance(config["overrides"], str):  # --config overrides=sim.gust.magnitude=10
    config["overrides"] = [config["overrides"]] if config["overrides"] else []
if not isinstance(config["overrides"], list) or not all(
    isinstance(o, str) for o in config["overrides"]
):
    raise ValueError(f"--config overrides = {config['overrides']!r} must be a list of strings, "
                     "e.g. --config 'overrides=[sim.gust.magnitude=10]'")
from hexfdi.names import check_name  # noqa: E402  (the one name rule of CLI and workflow)

for _k in ("study", "grid", "adopt_from"):
    if _k == "adopt_from" and config[_k] == "":
        continue
    try:
        check_name(f"--config {_k}", config[_k])
    except ConfigError as _e:
        raise ValueError(str(_e)) from None
for _k in ("sim_batch_seconds", "sim_wall_per_sim_s"):
    config[_k] = float(config[_k])
config["monitor_batch"] = int(config["monitor_batch"])
if isinstance(config["code_trigger"], str):
    config["code_trigger"] = config["code_trigger"].lower() in ("1", "true", "yes")

# resources of every cluster rule (**SLURM in their `resources:`); none on local rules
SLURM = {k: str(config[k]) for k in ("slurm_account", "slurm_partition") if config[k]}

STUDY = config["study"]
# the study's overrides: every job composes <its own overrides> + STUDY_OVERRIDES, so they win.
# They reach the jobs outside `params` (as a global in shell commands and through
# snakemake.config in scripts): a job reruns only when their *effect* on the config sections it
# reads changes (the hashes in its params), not whenever the list is edited.
# A lost vehicle (diverging run) must not take its batch down: the study keeps its finite record
# up to the loss, marked in the metadata (status) and listed by the report; a user's
# 'sim.on_divergence=error' in --config overrides restores the hard stop.
STUDY_OVERRIDES = [f"study={STUDY}", f"grid={config['grid']}", "sim.on_divergence=truncate",
                   *config["overrides"]]
config["study_overrides"] = STUDY_OVERRIDES  # read by workflow/scripts/run_batch.py
STUDY_ARGS = " ".join(shlex.quote(o) for o in STUDY_OVERRIDES)
try:
    CFG = compose(STUDY_OVERRIDES)
except ConfigError as _e:
    raise ValueError(f"hexfdi configuration: {_e}") from None
P = CFG.paths
if config["adopt_from"] and not Path(f"{P.results}/{config['adopt_from']}/sim").is_dir():
    # an absent donor study would adopt nothing and say so only in passing
    raise ValueError(f"--config adopt_from = {config['adopt_from']!r}: no study records in "
                     f"{P.results}/{config['adopt_from']}/sim/ (give the name of a study that "
                     "has simulated)")
SCENARIOS = expand_grid(CFG.grid)
if not SCENARIOS:
    raise ValueError(f"grid '{CFG.grid.name}' has no scenarios")
TRAIN = [s for s in SCENARIOS if s.phase == "train"]
TEST = [s for s in SCENARIOS if s.phase == "test"]
TRACKING = bool(CFG.tracking.enabled)


def stage_exists(module):
    """Stages land issue by issue; the DAG includes only those whose module exists. Its file is
    looked for beside the Snakefile: find_spec would import its packages (hexfdi.monitor's
    pulls in the model code, 0.4 s of every parse)."""
    path = REPO.joinpath(*module.split("."))
    return path.with_suffix(".py").is_file() or (path / "__init__.py").is_file()


HAS = {
    "simulate": stage_exists("hexfdi.sim.simulate"),
    "features": stage_exists("hexfdi.features"),
    "train": stage_exists("hexfdi.train"),
    "monitor": stage_exists("hexfdi.monitor.stage"),
    "report": stage_exists("hexfdi.stages.report"),
}


# ------------------------------------------------------------------ paths
def sim_path(s):
    """The study's record of ``s``: a relative symlink into the shared store (rule link_*)."""
    return f"{P.sim_dir}/{s.id}.parquet"


# Content-addressed simulations: every record is made once, in the shared store
# <paths.results>/sims/<key>.parquet, and each study's sim/<id>.parquet links to it, so studies
# whose sim config of a scenario is equal (e.g. a model-only variant) share the record and plan
# no simulate job. The key: hexfdi.scenarios.record_key (what it hashes, and why not the
# record's composed config_hash).
SIM_STORE = f"{P.results}/sims"
_SIM_KEYS = {}


def sim_key(s):
    """The content address of scenario ``s``'s record under this study."""
    if s.id not in _SIM_KEYS:
        _SIM_KEYS[s.id] = record_key(s, sim_hash(s), STUDY_OVERRIDES)
    return _SIM_KEYS[s.id]


def store_path(s):
    return f"{SIM_STORE}/{sim_key(s)}.parquet"


def adopt_records():
    """Put records already made into the store instead of simulating them again (rule
    adopt_records).

    Two sources, each record checked before it is taken:
    - this study's own records made before the shared store (regular files in its sim/): moved
      into the store and linked back;
    - with ``--config adopt_from=<study>``, the records of another study whose scenario config
      is equal under another spelling (e.g. a variant's override that became the default; the
      store key hashes the override strings, hexfdi.scenarios.record_key): each missing store
      record is hard-linked from the other study's record of the same scenario, and this
      study's link is made.
    A record is taken only if its metadata config_hash equals the hash of its scenario's config
    composed now (its own overrides, then this study's): a record of other code or conf stays
    where it is, and the next run rebuilds it. A moved record keeps its date and drops its
    Snakemake metadata (written by the old simulate rule), so nothing downstream reruns for
    the move; an adopted record is new to this study, so what follows it reruns. Composing
    every scenario costs ~0.1 s each (65 s for Table 1 here).
    """
    import base64
    import os

    from hexfdi.io import read_scenario_meta

    donor = config.get("adopt_from")
    moved, adopted, stale = 0, 0, []
    for s in SCENARIOS:
        link, store = Path(sim_path(s)), Path(store_path(s))
        if store.exists():
            continue
        own = link.is_file() and not link.is_symlink()
        src = link if own else Path(f"{P.results}/{donor}/sim/{s.id}.parquet") if donor else None
        if src is None or not src.is_file():
            continue
        want = config_hash(compose([*s.overrides(), *STUDY_OVERRIDES]), "sim")
        try:
            got = read_scenario_meta(src).get("config_hash")
        except (OSError, ValueError):
            got = None
        if got != want:
            stale.append(s.id)
            continue
        store.parent.mkdir(parents=True, exist_ok=True)
        if own:
            st = link.stat()
            os.replace(link, store)
            link_records([str(store)], [str(link)])
            os.utime(link, ns=(st.st_atime_ns, st.st_mtime_ns), follow_symlinks=False)
            rec = Path(".snakemake/metadata") / base64.urlsafe_b64encode(
                str(link).encode()).decode()
            rec.unlink(missing_ok=True)
            moved += 1
        else:
            tmp = store.with_name(f".{store.name}.adopt")
            tmp.unlink(missing_ok=True)
            os.link(src.resolve(), tmp)  # the same bytes, no copy; atomic rename below
            tmp.replace(store)
            link_records([str(store)], [str(link)])
            adopted += 1
    print(f"hexfdi: study '{STUDY}': moved {moved} own record(s) into {SIM_STORE}/"
          + (f", adopted {adopted} of study '{donor}'" if donor else "")
          + (f"; {len(stale)} made by another config or code left to rebuild "
             f"(e.g. {stale[0]})" if stale else ""), file=sys.stderr)


def link_records(targets, links):
    """Make each study record ``links[i]`` a relative symlink to the store file ``targets[i]``
    (relative, so a moved or copied results/ folder keeps working)."""
    import os

    for target, link in zip(targets, links, strict=True):
        link = Path(link)
        link.parent.mkdir(parents=True, exist_ok=True)
        tmp = link.with_name(f".{link.name}.lnk")
        tmp.unlink(missing_ok=True)
        tmp.symlink_to(os.path.relpath(target, link.parent))
        tmp.replace(link)  # atomic: a reader sees the old link or the new one


def link_command(targets, links):
    """The shell form of :func:`link_records` (a local ``run:`` job is a whole new Snakemake
    process that parses the workflow again, ~15 s per batch): per record the same relative
    target, computed here, a symlink made beside the link and renamed over it (``mv -T``), so a
    reader sees the old link or the new one."""
    import os

    cmds = []
    for target, link in zip(targets, links, strict=True):
        link = Path(link)
        rel = os.path.relpath(target, link.parent)
        tmp = link.with_name(f".{link.name}.lnk")
        cmds.append(f"ln -sfn {shlex.quote(rel)} {shlex.quote(str(tmp))} && "
                    f"mv -fT {shlex.quote(str(tmp))} {shlex.quote(str(link))}")
    return " && ".join(cmds)


def monitor_path(s):
    return f"{P.monitor_dir}/{s.id}.parquet"


def log_path(rule, name):
    return f"{P.study_dir}/logs/{rule}/{name}.log"


def bench_path(rule, name):
    return f"{P.study_dir}/benchmarks/{rule}/{name}.tsv"


MODEL = f"{P.model_dir}/model.json"
MLFLOW_MARKER = f"{P.study_dir}/mlflow_experiment.json"
REPORT_FILES = [f"{P.report_dir}/{f}" for f in ("README.md", "table4.md", "table4.csv",
                                                 "scenarios.csv")]


def figure_labels(wildcards):
    """Labels of one report figure for `snakemake --report` (from the stage's captions.json).

    The report sorts figures by their labels as text, so 'Fig. 11a' came before 'Fig. 5': the
    paper's figure numbers are zero-padded ('Fig. 05') to sort by number."""
    import re

    from hexfdi.stages.report import figure_labels as labels

    out = dict(labels(P.report_dir, wildcards.name))
    out["figure"] = re.sub(r"^Fig\. (\d+)", lambda m: f"Fig. {int(m.group(1)):02d}",
                           str(out.get("figure", "")))
    return out


# ------------------------------------------------------------------ rerun triggers
# Snakemake reruns a job when its params change. Each job's params hold exactly what it depends
# on: its scenarios' override strings, the hash of the composed config sections it reads, and
# the hash of the library code of its stage; so editing conf/model/ reruns train, monitor and
# report but no simulation, and editing conf/sim/gust/ reruns the gust scenarios only.
def _code_hash(*parts):
    if not config["code_trigger"]:
        return ""
    h = hashlib.sha1()
    for part in parts:
        p = REPO / "hexfdi" / part
        files = sorted(p.rglob("*.py")) if p.is_dir() else [p]
        for f in files:
            if f.exists():
                h.update(f.relative_to(REPO).as_posix().encode())
                h.update(f.read_bytes())
    return h.hexdigest()[:16]


def _section_hash(*sections):
    d = to_dict(CFG)
    return config_hash({s: d[s] for s in sections})


CODE = {
    "simulate": _code_hash("sim", "stages/simulate.py", "io.py"),
    # the index composes every scenario: the composition, the schema and the hash it records
    "scenarios": _code_hash("scenarios.py", "stages/scenarios.py", "config/composition.py",
                            "config/schema.py", "config/hashing.py"),
    "features": _code_hash("features.py", "stages/features.py", "io.py"),
    "train": _code_hash("train.py", "stages/train.py", "models", "diagnosers", "tracking.py"),
    "monitor": _code_hash("monitor", "features.py", "models", "diagnosers", "io.py"),
    "report": _code_hash("report", "stages/report.py", "monitor", "diagnosers", "tracking.py"),
}

def _combo(s):
    """The group selections of a scenario: the part of its config not set by its values
    (a grid block's own overrides may select groups too, in either spelling)."""
    return tuple(o for o in normalise_overrides(s.overrides()) if o.startswith("sim/"))


def _check_block_overrides():
    """Compose one scenario of each block with its own overrides now, so a bad key or value is
    a parse-time error naming the block instead of a failed simulate job later."""
    for s in {s.block: s for s in SCENARIOS if s.block_overrides}.values():
        try:
            compose([*s.overrides(), *STUDY_OVERRIDES])
        except ConfigError as e:
            raise ValueError(f"hexfdi configuration: grid.blocks[{s.block}].overrides "
                             f"{list(s.block_overrides)}: {e}") from None


_check_block_overrides()
_SIM_HASHES = {}


def sim_hash(s):
    """Hash of the scenario's sim config as composed from conf/ with the study's overrides
    (scenario values left at their defaults: those are in the override strings)."""
    key = _combo(s)
    if key not in _SIM_HASHES:
        _SIM_HASHES[key] = config_hash(compose([*key, *STUDY_OVERRIDES]), "sim")
    return _SIM_HASHES[key]


def hydra_list(items):
    """A Hydra list override value of strings (each quoted, so '=' and ',' survive)."""
    return "[" + ",".join(json.dumps(i) for i in items) + "]"


# the index composes every scenario as its simulation does: own overrides, then the study's
INDEX_ARGS = f"{STUDY_ARGS} {shlex.quote(f'grid.overrides={hydra_list(STUDY_OVERRIDES)}')}"


def cancel_reevaluation_timers():
    """Cancel the scheduler's pending re-evaluation timers once the run is over. Snakemake's job
    rate limiter re-runs its scheduler loop one timespan after each pass (a threading.Timer);
    the interpreter waits for such a timer at exit, so a run ended up to a timespan after its
    last job (measured: 2.0 s more between the last job and the exit with a 3 s timespan than
    with 1 s). Only timers made by JobScheduler._schedule_reevalutation (Snakemake's spelling)
    are cancelled; a cancelled timer's thread ends at once without releasing the loop."""
    import threading

    for t in threading.enumerate():
        fn = getattr(t, "function", None)
        if isinstance(t, threading.Timer) and "_schedule_reevalutation" in getattr(
                fn, "__qualname__", ""):
            t.cancel()


# ------------------------------------------------------------------ batches
SIM_BATCHES = batches(SCENARIOS, config["sim_batch_seconds"])


MONITOR_BATCHES = monitor_batches(SIM_BATCHES, config["monitor_batch"])

# Longest simulate job first within a phase (LPT), so the last jobs to start are the short ones
# and the two cores run out of simulations together. Jobs of equal priority started in the
# greedy scheduler's arbitrary order, which changed from run to run: the 37 s job started last
# in one fresh-clone run, beside an idle core. A job's cost in simulated seconds: its records'
# durations plus SIM_RECORD_COST_S for each record's set-up and writing (~0.1 s at ~100x real
# time; docs/timings.md). Priorities stay inside their phase's band: training jobs 50-59 (below
# features and train, 60), the others 10-49 (above the monitor jobs, 0).
SIM_RECORD_COST_S = 10.0


def sim_cost(group):
    return sum(s.duration for s in group) + SIM_RECORD_COST_S * len(group)


_MAX_SIM_COST = {}  # the largest job cost of the training jobs (True) and of the others (False)
for _g in (g for _, g in SIM_BATCHES):
    _MAX_SIM_COST[_g[0].phase == "train"] = max(_MAX_SIM_COST.get(_g[0].phase == "train", 0.0),
                                                sim_cost(_g))


def sim_priority(group):
    """Snakemake priority of a simulate job: its phase's base, plus its share of the phase's
    largest job cost (sim_cost) over the band."""
    train = group[0].phase == "train"
    base, band = (50, 9) if train else (10, 39)
    return base + round(band * sim_cost(group) / _MAX_SIM_COST[train])


def runtime_min(seconds, attempt=1):
    """SLURM runtime request (minutes) of a batch: expected wall time ×3 plus start-up, times
    the attempt (a batch that ran out of time gets twice as long on the profile's retry)."""
    return attempt * int(max(10, math.ceil(3 * seconds * config["sim_wall_per_sim_s"] / 60 + 5)))


# ------------------------------------------------------------------ targets
def final_targets():
    """Every output of the study, up to the last stage that exists. Not the report alone: on a
    fresh clone the committed reports/<study>/ files exist, and a target that exists is not
    rebuilt, so `snakemake -j2 all` would do nothing (`-n -q rules` keeps dry runs short)."""
    out = [P.index, *(sim_path(s) for s in SCENARIOS)]
    if HAS["features"]:
        out.append(P.features)
    if HAS["features"] and HAS["train"]:
        out.append(MODEL)
        if HAS["monitor"]:
            out += [monitor_path(s) for s in TEST]
            if HAS["report"]:
                out += REPORT_FILES
    return out


# ------------------------------------------------------------------ resuming after kill -9
# Snakemake's directory lock survives a killed run (`kill -9`, power loss) and then refuses every
# later run until `--unlock`. Each main Snakemake process of this workflow holds a kernel lock
# (flock) on .snakemake/hexfdi.lock, shared, for its whole life; the kernel drops it when the
# process dies, however it dies. A run that can take it *exclusively* therefore knows that no
# other run is alive here, so every Snakemake lock file left over is stale and is removed; it
# then keeps the lock shared like the others. Runs that are alive keep their locks, so two
# concurrent runs still meet Snakemake's own checks. Cluster job processes skip this.
_FLOCK = None


def _clear_stale_locks():
    global _FLOCK
    import fcntl
    import os
    import time

    meta = Path(".snakemake")
    meta.mkdir(exist_ok=True)
    fd = os.open(meta / "hexfdi.lock", os.O_RDWR | os.O_CREAT, 0o644)
    _FLOCK = fd  # held until this process exits
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        # another run is alive: leave every lock alone, just join as a sharer
        deadline = time.monotonic() + 10.0
        while True:
            try:
                fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
                return
            except OSError:
                if time.monotonic() > deadline:
                    return  # a stuck exclusive holder: Snakemake's own lock still applies
                time.sleep(0.05)
    stale = sorted((meta / "locks").glob("*.lock"))
    for f in stale:
        f.unlink(missing_ok=True)
    fcntl.flock(fd, fcntl.LOCK_SH)
    if stale:
        print(f"hexfdi: removed {len(stale)} stale Snakemake lock(s) of a run that was killed",
              file=sys.stderr)


if workflow.is_main_process:
    _clear_stale_locks()


# ------------------------------------------------------------------ one run per study
# Snakemake's own lock is per checkout: it refuses a second run whose files overlap a live one
# (and studies now share results/sims/), and `--unlock` would drop a live run's locks. The
# profiles therefore set `nolock: true`, and each executing run of a study holds instead an
# exclusive kernel lock (flock) on .snakemake/hexfdi-study-<study>.lock, taken in `onstart`
# (dry runs, --list-changes and --summary take none). The kernel drops it when the run dies,
# however it dies, so a killed study resumes with the plain command while another study runs in
# the same checkout, and there is never a stale lock to clear. Two runs of one study: the second
# stops with a one-line message. Two studies that need the same new records at the same moment
# both simulate them (identical content, written atomically): correct, only slower.
_STUDY_LOCK = None


def lock_study():
    global _STUDY_LOCK
    import fcntl
    import os

    meta = Path(".snakemake")
    meta.mkdir(exist_ok=True)
    path = meta / f"hexfdi-study-{STUDY}.lock"
    fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        holder = Path(path).read_text().strip() or "?"
        os.close(fd)
        raise SystemExit(f"hexfdi: study '{STUDY}' is already running in this checkout "
                         f"(pid {holder} holds {path}); wait for it, or run another study")
    os.ftruncate(fd, 0)
    os.write(fd, str(os.getpid()).encode())
    _STUDY_LOCK = fd  # held until this process exits

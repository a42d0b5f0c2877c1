"""MLflow tracking of hexfdi: the only module that imports mlflow (lazily: it takes seconds).

Store (framework-conventions §3): a SQLite backend, ``sqlite:///<abs paths.results>/mlflow.db``
(``tracking.uri`` overrides, e.g. an ``http://`` server on a cluster), artifacts under
``<abs paths.results>/mlartifacts/<experiment>`` fixed as the experiment's ``artifact_location``
when it is created; one experiment per study, ``hexfdi-<study>`` (``tracking.experiment``
overrides). The deprecated file store is never used.

Public API::

    init_store(cfg, marker=None) -> experiment_id     idempotent; file-locked; writes marker JSON
    start_run(cfg, stage, run_name=None, scenario=None, tags=None)   context manager -> Tracker
    log_report(cfg, files, metrics, run_name=None, params=None) -> run_id | None
    load_run(cfg, run_id) -> RunRecord                params, metrics, tags, artifact paths
    metric_history(cfg, run_id, key) -> [(step, value)]
    find_runs(cfg, stage=None) -> list[RunRecord]     newest first
    logged_models(cfg, run_id) -> {name: model_uri};  load_torch_model(cfg, model_uri)
    Tracker.log_dataset(df, source, name)             the run's dataset input (feature table)
    Tracker.log_monitor_model(bundle_path, ...)       the whole monitor as one pyfunc model
    fail_dead_runs(client, experiment_id)             RUNNING runs of killed processes -> FAILED
    download_artifact(cfg, run_id, path, dst) -> Path
    tracking_uri(cfg), artifact_location(cfg), experiment_name(cfg), git_commit()
    mlflow_module()                                   the lazily imported mlflow (edge modules)
    python -m hexfdi.tracking init [--marker PATH] [overrides]     (the ``mlflow_init`` rule)

Conventions a researcher sees in the MLflow 3 UI: the experiment is tagged
``mlflow.experimentKind=custom_model_development`` (so it opens on its runs, not on the GenAI
trace page) with a description; runs are named for what they are (``train <study> <model>``,
``report <study>``); MLflow's standard tags ``mlflow.user``, ``mlflow.source.name``/``type``
and ``mlflow.source.git.commit`` are set; counts are params, measures are metrics.

Every run is tagged ``hexfdi.study``, ``hexfdi.stage``, ``hexfdi.config_hash``, ``git.commit``
(plus ``hexfdi.scenario`` when given, ``snakemake.rule``/``hexfdi.sweep`` from the environment
variables ``HEXFDI_RULE``/``HEXFDI_SWEEP``), logs the flattened resolved config as params and the
whole config as ``config.json``. With ``tracking.enabled=false`` :func:`start_run` yields a Tracker
whose methods do nothing, so stage code is the same either way.

Size (≈740 lines, one concern, kept whole): this is the MLflow boundary, the only module that
imports mlflow (tests/test_edge_rules.py), so every MLflow call, its retry on a locked SQLite
store and the store's file lock are reviewed in one file. Its parts — store and experiment
(~230 lines), runs and their logging (~300), reading runs back (~90), the ``init`` command — all
go through the same store resolution (``tracking_uri``), ``with_retry`` and lazy import; split
into modules, each would import the others' private helpers, and the "only importer of mlflow"
rule would name a package instead of a file, with no module simpler to read on its own.

Concurrency (conventions §3.4): the first use of a new SQLite database migrates its schema, and
two processes doing that at once (or creating the same experiment) race. :func:`init_store` holds
an exclusive ``fcntl`` lock on ``<db>.lock`` while it opens the store and gets or creates the
experiment, and :func:`start_run` calls it, so parallel jobs are safe even without the
``mlflow_init`` rule. Writes that still meet "database is locked" (MLflow sets a 20 s SQLite busy
timeout) are retried with exponential backoff. SQLite must sit on a local disk, not NFS.
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import logging
import os
import random
import re
import subprocess
import sys
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TypeVar

from hexfdi.atomic import atomic_path

log = logging.getLogger(__name__)
T = TypeVar("T")

RETRIES = 8
RETRY_BASE_S = 0.2
PARAM_MAX_CHARS = 6000  # MLflow 3 param value limit
BATCH_PARAMS = 100
BATCH_METRICS = 1000
_EXPERIMENTS: dict[tuple[str, str], str] = {}  # (uri, name) -> id, per process
# MLflow 3's UI opens an experiment without this tag on its GenAI "send your first trace" page
EXPERIMENT_KIND = {"mlflow.experimentKind": "custom_model_development"}
CHAMPION_STUDY = "default"  # its registered monitor gets the alias CHAMPION_ALIAS
CHAMPION_ALIAS = "champion"
MONITOR_MODEL = "monitor"  # name of the logged pyfunc (classifier + regressions + intervals)


def mlflow_module() -> Any:
    """The ``mlflow`` package, imported on first use (it takes seconds) with telemetry off: the
    one way into MLflow for the edge modules that need its client or exception types beyond
    this module's functions (hexfdi/stages/bundles.py resolving ``models:/`` references)."""
    # telemetry would phone home from every job; a local study store has no use for it
    os.environ.setdefault("MLFLOW_DISABLE_TELEMETRY", "true")
    import mlflow

    return mlflow


# ------------------------------------------------------------------------------------------
# locations and identity
# ------------------------------------------------------------------------------------------


def _results(cfg: Any) -> Path:
    return Path(cfg.paths.results).resolve()


def tracking_uri(cfg: Any) -> str:
    uri = str(cfg.tracking.uri or "")
    return uri or f"sqlite:///{_results(cfg) / 'mlflow.db'}"


def experiment_name(cfg: Any) -> str:
    return str(cfg.tracking.experiment or "") or f"hexfdi-{cfg.study}"


def artifact_location(cfg: Any) -> str:
    root = str(cfg.tracking.artifact_root or "")
    if "://" in root:
        return f"{root.rstrip('/')}/{_safe(experiment_name(cfg))}"
    base = Path(root).resolve() if root else _results(cfg) / "mlartifacts"
    return (base / _safe(experiment_name(cfg))).as_uri()


def _safe(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9._-]+", "_", name)


def _sqlite_path(uri: str) -> Path | None:
    if uri.startswith("sqlite:///"):
        return Path(uri[len("sqlite:///"):].split("?", 1)[0])
    return None


def _lock_path(cfg: Any, uri: str) -> Path:
    db = _sqlite_path(uri)
    return Path(f"{db}.lock") if db is not None else _results(cfg) / ".mlflow.lock"


def git_commit(repo: str | os.PathLike | None = None) -> str:
    """HEAD of the work tree holding hexfdi (``-dirty`` if it has changes), else 'unknown'."""
    cwd = str(repo or Path(__file__).resolve().parent.parent)
    try:
        head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=cwd, capture_output=True,
                              text=True, timeout=10)
        if head.returncode != 0:
            return "unknown"
        st = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=cwd,
                            capture_output=True, text=True, timeout=10)
        return head.stdout.strip() + ("-dirty" if st.stdout.strip() else "")
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def _to_dict(cfg: Any) -> dict[str, Any]:
    from hexfdi.config import to_dict

    try:
        return to_dict(cfg)
    except Exception:  # plain dicts (tests, report callers)
        return dict(cfg)


def flatten(d: Mapping[str, Any], prefix: str = "") -> dict[str, str]:
    """Dotted keys -> string values; lists become JSON; values clipped to MLflow's limit."""
    out: dict[str, str] = {}
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, Mapping):
            out.update(flatten(v, f"{key}."))
        else:
            s = json.dumps(v, default=str) if isinstance(v, (list, tuple)) else str(v)
            out[key] = s[:PARAM_MAX_CHARS]
    return out


# ------------------------------------------------------------------------------------------
# retry, lock, store
# ------------------------------------------------------------------------------------------


_BAD_KEY = re.compile(r"[^A-Za-z0-9_\-. /]")


def clean_key(key: Any) -> str:
    """A metric/param name MLflow accepts (alphanumerics, _ - . space /); others become '_'."""
    return _BAD_KEY.sub("_", str(key))


def _is_locked(e: BaseException) -> bool:
    s = str(e).lower()
    return "database is locked" in s or "database table is locked" in s


def with_retry(fn: Callable[..., T], *args: Any, **kwargs: Any) -> T:
    """Call ``fn``, retrying on SQLite "database is locked" with jittered exponential backoff."""
    for attempt in range(RETRIES):
        try:
            return fn(*args, **kwargs)
        except Exception as e:
            if not _is_locked(e) or attempt == RETRIES - 1:
                raise
            delay = RETRY_BASE_S * 2**attempt * (1 + random.random())
            log.warning("MLflow store locked (%s); retry %d in %.2f s", e, attempt + 1, delay)
            time.sleep(delay)
    raise AssertionError("unreachable")  # pragma: no cover


@contextlib.contextmanager
def _file_lock(path: Path) -> Iterator[None]:
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "a+") as fh:
        fcntl.flock(fh.fileno(), fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(fh.fileno(), fcntl.LOCK_UN)


def _write_json(path: Path, obj: Any) -> None:
    with atomic_path(path) as tmp, open(tmp, "w") as fh:
        json.dump(obj, fh, indent=1, sort_keys=True)
        fh.write("\n")


def _experiment_tags(cfg: Any) -> dict[str, str]:
    return {**EXPERIMENT_KIND, "hexfdi.study": str(cfg.study),
            "mlflow.note.content": f"hexfdi study `{cfg.study}`: runs `train {cfg.study} <model>` "
                                   f"(feature table as dataset input, monitor as pyfunc model) "
                                   f"and `report {cfg.study}` (Table 4 metrics; child of the "
                                   "train run it scores)."}


def _proc_start(pid: int) -> float | None:
    """Start time (s since the epoch) of process ``pid``, None if there is none."""
    import psutil

    try:
        return float(psutil.Process(pid).create_time())
    except (psutil.Error, ValueError):
        return None


def _host() -> str:
    import socket

    return socket.gethostname()


def fail_dead_runs(client: Any, experiment_id: str) -> list[str]:
    """Mark FAILED every RUNNING run of the experiment whose process is gone; their ids.

    A run records its host, pid and process start time (tags ``hexfdi.host``/``hexfdi.pid``/
    ``hexfdi.pid_start``). A killed process (``kill -9``, a cancelled job) cannot end its run,
    so the next process that opens the experiment does it: a run of this host whose pid is not
    alive, or alive with another start time (a reused pid), is terminated as FAILED and tagged
    ``hexfdi.failure``. Runs of other hosts (cluster nodes) are left alone: their processes
    cannot be checked from here. Runs without the tags (older hexfdi) are left alone too.
    """
    runs = with_retry(client.search_runs, [experiment_id], "attributes.status = 'RUNNING'",
                      max_results=1000)
    host, failed = _host(), []
    for r in runs:
        t = r.data.tags
        if t.get("hexfdi.host") != host or not t.get("hexfdi.pid", "").isdigit():
            continue
        start = _proc_start(int(t["hexfdi.pid"]))
        if start is not None and abs(start - float(t.get("hexfdi.pid_start", "nan"))) < 1.0:
            continue  # that process is alive: its run is really running
        with_retry(client.set_tag, r.info.run_id, "hexfdi.failure",
                   f"process {t['hexfdi.pid']} on {host} ended without closing the run "
                   "(killed?); marked FAILED by the next run of the study")
        with_retry(client.set_terminated, r.info.run_id, "FAILED")
        failed.append(r.info.run_id)
    if failed:
        log.warning("MLflow: %d run(s) of killed processes marked FAILED: %s", len(failed),
                    ", ".join(failed))
    return failed


def init_store(cfg: Any, marker: str | os.PathLike | None = None) -> str:
    """Open (migrating if new) the store and get or create the study's experiment; its id.

    Idempotent and safe under concurrent processes (exclusive file lock). ``marker``: also write
    ``{"experiment_id", "experiment", "tracking_uri", "artifact_location"}`` there (atomic).
    """
    uri = tracking_uri(cfg)
    name = experiment_name(cfg)
    key = (uri, name)
    if key not in _EXPERIMENTS:
        mlflow = mlflow_module()
        db = _sqlite_path(uri)
        if db is not None:
            db.parent.mkdir(parents=True, exist_ok=True)
        with _file_lock(_lock_path(cfg, uri)):
            client = mlflow.MlflowClient(tracking_uri=uri)
            exp = with_retry(client.get_experiment_by_name, name)
            if exp is None:
                try:
                    eid = with_retry(client.create_experiment, name,
                                     artifact_location=artifact_location(cfg),
                                     tags=_experiment_tags(cfg))
                except mlflow.exceptions.MlflowException as e:
                    # another client (e.g. a server user) created it between get and create
                    exp = client.get_experiment_by_name(name)
                    if exp is None:
                        raise
                    eid = exp.experiment_id
                    log.info("experiment %s appeared concurrently (%s)", name, e)
            else:
                eid = exp.experiment_id
                if exp.lifecycle_stage == "deleted":
                    with_retry(client.restore_experiment, eid)
                for k, v in _experiment_tags(cfg).items():  # experiments made before the tags
                    if exp.tags.get(k) != v:
                        with_retry(client.set_experiment_tag, eid, k, v)
            fail_dead_runs(client, eid)
        _EXPERIMENTS[key] = eid
    eid = _EXPERIMENTS[key]
    if marker is not None:
        _write_json(Path(marker), {"experiment_id": eid, "experiment": name,
                                   "tracking_uri": uri,
                                   "artifact_location": artifact_location(cfg)})
    return eid


# ------------------------------------------------------------------------------------------
# runs
# ------------------------------------------------------------------------------------------


@dataclass
class Tracker:
    """Logging into one run (all methods retry on a locked store); inert when ``run_id`` is None.

    Metrics are buffered by :meth:`log_metrics`/:meth:`log_series` and written in batches.
    """

    run_id: str | None = None
    uri: str = ""
    models: dict[str, str] = field(default_factory=dict)  # name -> model_uri

    @property
    def enabled(self) -> bool:
        return self.run_id is not None

    def _client(self) -> Any:
        return mlflow_module().MlflowClient(tracking_uri=self.uri)

    def set_tags(self, tags: Mapping[str, Any]) -> None:
        if not self.enabled or not tags:
            return
        from mlflow.entities import RunTag

        with_retry(self._client().log_batch, self.run_id,
                   tags=[RunTag(str(k), str(v)) for k, v in tags.items()])

    def log_params(self, params: Mapping[str, Any]) -> None:
        if not self.enabled or not params:
            return
        from mlflow.entities import Param

        items = [Param(clean_key(k), str(v)[:PARAM_MAX_CHARS]) for k, v in params.items()]
        for i in range(0, len(items), BATCH_PARAMS):
            with_retry(self._client().log_batch, self.run_id, params=items[i:i + BATCH_PARAMS])

    def log_metrics(self, metrics: Mapping[str, float], step: int | None = None) -> None:
        """Scalar metrics at ``step`` (default 0); non-finite values are skipped."""
        self._log_metric_items([(k, float(v), step or 0) for k, v in metrics.items()])

    def log_series(self, name: str, values: Sequence[float], start_step: int = 1) -> None:
        """One metric over steps start_step, start_step+1, ... (e.g. loss per epoch)."""
        self._log_metric_items([(name, float(v), start_step + i) for i, v in enumerate(values)])

    def _log_metric_items(self, items: list[tuple[str, float, int]]) -> None:
        if not self.enabled:
            return
        import math

        from mlflow.entities import Metric

        now = int(time.time() * 1000)
        ms = [Metric(clean_key(k), v, now, int(s)) for k, v, s in items if math.isfinite(v)]
        for i in range(0, len(ms), BATCH_METRICS):
            with_retry(self._client().log_batch, self.run_id, metrics=ms[i:i + BATCH_METRICS])

    def log_dict(self, obj: Any, artifact_file: str) -> None:
        if self.enabled:
            with_retry(self._client().log_dict, self.run_id, obj, artifact_file)

    def log_artifact(self, path: str | os.PathLike, artifact_path: str | None = None) -> None:
        if self.enabled:
            with_retry(self._client().log_artifact, self.run_id, str(path), artifact_path)

    def log_artifacts(self, files: Sequence[str | os.PathLike], artifact_path: str | None = None
                      ) -> None:
        for f in files:
            self.log_artifact(f, artifact_path)

    def log_figure(self, fig: Any, artifact_file: str) -> None:
        if self.enabled:
            with_retry(self._client().log_figure, self.run_id, fig, artifact_file)

    def log_torch_model(self, model: Any, name: str, input_example: Any,
                        registered_model_name: str | None = None) -> str | None:
        """Log a torch module with the MLflow 3 ``name=`` API (a LoggedModel); its model URI.

        ``registered_model_name``: also register it as a new version of that model, so that
        ``models:/<registered name>/<version|latest>`` finds this run."""
        if not self.enabled:
            return None
        mlflow_module()
        import torch
        from mlflow import pytorch as mlflow_pytorch

        with _active(self.run_id, self.uri):
            info = with_retry(mlflow_pytorch.log_model, model, name=name,
                              input_example=input_example,
                              registered_model_name=registered_model_name,
                              pip_requirements=[f"torch=={torch.__version__.split('+')[0]}"])
        self.models[name] = info.model_uri
        return str(info.model_uri)

    def log_dataset(self, df: Any, source: str | os.PathLike, name: str,
                    context: str = "training", targets: str | None = None) -> None:
        """Log a table as the run's dataset input (the UI's Datasets column), with its digest
        and schema; ``source`` is where the file lives."""
        if not self.enabled:
            return
        mlflow = mlflow_module()
        from mlflow.data import from_pandas

        ds = from_pandas(df, source=str(Path(source).resolve()), name=name,
                                     targets=targets)
        with _active(self.run_id, self.uri):
            with_retry(mlflow.log_input, ds, context=context)

    def log_monitor_model(self, bundle_path: str | os.PathLike, channels: Sequence[str],
                          classes: Sequence[int], input_example: Any,
                          registered_model_name: str | None = None,
                          alias: str | None = None) -> str | None:
        """Log the whole monitor (classifier + regressions + intervals: the model.json bundle,
        the paper's or another diagnoser's) as one pyfunc model named ``monitor``; its model URI.

        Input: a DataFrame of window means, one column per strain channel (``channels``, in
        strain). Output: ``label`` (class: 0 healthy, k rotor k), ``p_healthy``/``p_rotor<k>``,
        ``d_hat``, ``d_low``, ``d_high`` (degradation and its interval; NaN when healthy), from
        the same kernel as the monitor (hexfdi.monitor.batch.decide_means). The signature names
        every column; ``input_example`` is stored with it. ``registered_model_name``: registered
        as a new version of that model, and ``alias`` (e.g. ``champion``) set on that version.
        Loading needs the hexfdi package importable (it is not copied into the model).
        """
        if not self.enabled:
            return None
        mlflow = mlflow_module()
        import numba
        import numpy
        import pandas
        from mlflow.models import ModelSignature
        from mlflow.types import ColSpec, Schema

        from hexfdi.monitor.batch import prob_columns

        inputs = Schema([ColSpec("double", str(c)) for c in channels])
        outputs = Schema([ColSpec("long", "label"),
                          *(ColSpec("double", c) for c in prob_columns(list(classes))),
                          ColSpec("double", "d_hat"), ColSpec("double", "d_low"),
                          ColSpec("double", "d_high")])
        reqs = [f"{m.__name__}=={m.__version__}" for m in (numpy, numba, pandas)]
        with _active(self.run_id, self.uri):
            info = with_retry(mlflow.pyfunc.log_model, name=MONITOR_MODEL,
                              python_model=_monitor_model(),
                              artifacts={"bundle": str(bundle_path)},
                              signature=ModelSignature(inputs=inputs, outputs=outputs),
                              input_example=input_example,
                              registered_model_name=registered_model_name,
                              pip_requirements=reqs)
        if registered_model_name and alias:
            version = info.registered_model_version
            with_retry(self._client().set_registered_model_alias, registered_model_name, alias,
                       str(version))
        self.models[MONITOR_MODEL] = info.model_uri
        return str(info.model_uri)


def _monitor_model() -> Any:
    """The pyfunc PythonModel of :meth:`Tracker.log_monitor_model` (class made here, so that
    mlflow is imported only when a model is logged)."""
    mlflow = mlflow_module()

    class HexfdiMonitor(mlflow.pyfunc.PythonModel):
        """Window means -> class, probabilities, d̂ and its interval: the paper's bundle through
        the monitor's kernel (hexfdi.monitor.batch), any other diagnoser's bundle
        (hexfdi.diagnosers, format hexfdi.diagnoser/1) through its per-window step. The rows
        of one call are consecutive windows of one flight: a sequential rule (k-of-n, CUSUM)
        carries its state from row to row and starts afresh at each call."""

        def load_context(self, context: Any) -> None:
            import json

            from hexfdi import diagnosers
            from hexfdi.diagnosers.base import FORMAT
            from hexfdi.models.bundle import read_bundle
            from hexfdi.monitor.batch import pack_bundle

            path = context.artifacts["bundle"]
            with open(path, encoding="utf-8") as fh:
                doc = json.load(fh)
            self.decider = diagnosers.load(doc) if doc.get("format") == FORMAT else None
            if self.decider is None:
                self.bundle = read_bundle(path)
                self.packed = pack_bundle(self.bundle)
            self.channels = list(self.decider.channels if self.decider else self.bundle.channels)
            self.classes = list(self.decider.classes if self.decider else self.bundle.classes)

        # no type hints: MLflow would read them as a (list-typed) schema instead of ours
        def predict(self, context, model_input, params=None):
            import numpy as np
            import pandas as pd

            from hexfdi.monitor.batch import decide_means, prob_columns

            df = pd.DataFrame(model_input)
            means = df[self.channels].to_numpy(dtype=np.float64)
            K = len(self.classes)
            if self.decider is None:
                out = decide_means(self.packed, means)
            else:
                self.decider.reset()
                out = np.empty((means.shape[0], K + 4))
                for i, m in enumerate(means):
                    out[i] = self.decider.step(m)
            cols = {"label": out[:, 0].astype(np.int64)}
            for i, c in enumerate(prob_columns(self.classes)):
                cols[c] = out[:, 1 + i]
            cols.update(d_hat=out[:, K + 1], d_low=out[:, K + 2], d_high=out[:, K + 3])
            return pd.DataFrame(cols)

    return HexfdiMonitor()


@contextlib.contextmanager
def _active(run_id: str, uri: str) -> Iterator[None]:
    """Make ``run_id`` the fluent active run, for APIs (log_model) that log into the active run."""
    mlflow = mlflow_module()
    active = mlflow.active_run()
    if active is not None and active.info.run_id == run_id:
        yield
        return
    prev = mlflow.get_tracking_uri()
    mlflow.set_tracking_uri(uri)
    try:
        with mlflow.start_run(run_id=run_id, nested=active is not None):
            yield
    finally:
        mlflow.set_tracking_uri(prev)


def run_tags(cfg: Any, stage: str, scenario: str | None = None) -> dict[str, str]:
    import getpass

    from hexfdi.config import config_hash

    commit = git_commit()
    pid = os.getpid()
    tags = {"hexfdi.study": str(cfg.study), "hexfdi.stage": stage,
            "hexfdi.config_hash": config_hash(_to_dict(cfg)), "git.commit": commit,
            # MLflow's standard tags: the UI's User, Source and Version columns
            "mlflow.source.name": f"hexfdi {stage}",
            "mlflow.source.type": "JOB" if os.environ.get("HEXFDI_RULE") else "LOCAL",
            "mlflow.source.git.commit": commit.removesuffix("-dirty"),
            "git.dirty": str(commit.endswith("-dirty")).lower(),
            "mlflow.user": getpass.getuser(),
            # who holds the run open (fail_dead_runs)
            "hexfdi.host": _host(), "hexfdi.pid": str(pid),
            "hexfdi.pid_start": repr(_proc_start(pid))}
    if scenario:
        tags["hexfdi.scenario"] = str(scenario)
    for env, tag in (("HEXFDI_RULE", "snakemake.rule"), ("HEXFDI_SWEEP", "hexfdi.sweep")):
        if os.environ.get(env):
            tags[tag] = os.environ[env]
    return tags


@contextlib.contextmanager
def start_run(cfg: Any, stage: str, run_name: str | None = None, scenario: str | None = None,
              tags: Mapping[str, Any] | None = None, log_config: bool = True,
              parent_run_id: str | None = None) -> Iterator[Tracker]:
    """A run of ``stage`` in the study's experiment, tagged and with the config logged.

    The run ends FINISHED, or FAILED if the body raises (the exception propagates); a run whose
    process is killed is marked FAILED by the next :func:`init_store` (:func:`fail_dead_runs`).
    ``parent_run_id``: show the run nested under that run of the same experiment (the report
    under the train run whose model it scores); ignored if there is no such run.
    """
    if not bool(cfg.tracking.enabled):
        yield Tracker()
        return
    mlflow = mlflow_module()
    uri = tracking_uri(cfg)
    eid = init_store(cfg)
    client = mlflow.MlflowClient(tracking_uri=uri)
    all_tags = {**run_tags(cfg, stage, scenario), **{str(k): str(v) for k, v in
                                                     (tags or {}).items()}}
    name = run_name or (f"{stage}:{scenario}" if scenario else stage)
    if parent_run_id and _run_exists(client, parent_run_id, eid):
        all_tags["mlflow.parentRunId"] = parent_run_id
    run = with_retry(client.create_run, eid, run_name=name, tags=all_tags)
    tracker = Tracker(run_id=run.info.run_id, uri=uri)
    status = "FAILED"
    try:
        if log_config:
            d = _to_dict(cfg)
            tracker.log_params(flatten(d))
            tracker.log_dict(d, "config.json")
        yield tracker
        status = "FINISHED"
    finally:
        with_retry(client.set_terminated, run.info.run_id, status)


def _run_exists(client: Any, run_id: str, experiment_id: str) -> bool:
    try:
        return client.get_run(run_id).info.experiment_id == experiment_id
    except Exception:  # noqa: BLE001 - any lookup failure means: no such run to link
        return False


def log_report(cfg: Any, files: Sequence[str | os.PathLike], metrics: Mapping[str, float],
               run_name: str | None = None, params: Mapping[str, Any] | None = None,
               stage: str = "report", artifact_path: str | None = None,
               train_run_id: str | None = None) -> str | None:
    """One run of ``stage`` with ``metrics``, ``params`` and ``files`` as artifacts; run id.

    Named ``report <study>`` unless ``run_name`` is given. ``train_run_id`` (the run that made
    the model the report scores, from model.json's provenance) links the two: the report run is
    its child and carries the tag ``hexfdi.train_run_id``.
    """
    tags = {"hexfdi.train_run_id": train_run_id} if train_run_id else None
    with start_run(cfg, stage, run_name=run_name or f"{stage} {cfg.study}", tags=tags,
                   parent_run_id=train_run_id) as tr:
        if params:
            tr.log_params({f"report.{k}": v for k, v in params.items()})
        tr.log_metrics(metrics)
        tr.log_artifacts(files, artifact_path)
        return tr.run_id


# ------------------------------------------------------------------------------------------
# reading back
# ------------------------------------------------------------------------------------------


@dataclass
class RunRecord:
    run_id: str
    name: str
    status: str
    params: dict[str, str]
    metrics: dict[str, float]
    tags: dict[str, str]
    artifacts: list[str]  # relative paths, recursive
    artifact_uri: str


def _list_artifacts(client: Any, run_id: str, path: str | None = None) -> list[str]:
    out = []
    for f in client.list_artifacts(run_id, path):
        if f.is_dir:
            out.extend(_list_artifacts(client, run_id, f.path))
        else:
            out.append(f.path)
    return out


def _record(client: Any, run: Any) -> RunRecord:
    return RunRecord(run_id=run.info.run_id, name=run.info.run_name, status=run.info.status,
                     params=dict(run.data.params), metrics=dict(run.data.metrics),
                     tags=dict(run.data.tags),
                     artifacts=sorted(_list_artifacts(client, run.info.run_id)),
                     artifact_uri=run.info.artifact_uri)


def load_run(cfg: Any, run_id: str) -> RunRecord:
    client = mlflow_module().MlflowClient(tracking_uri=tracking_uri(cfg))
    return _record(client, with_retry(client.get_run, run_id))


def metric_history(cfg: Any, run_id: str, key: str) -> list[tuple[int, float]]:
    client = mlflow_module().MlflowClient(tracking_uri=tracking_uri(cfg))
    hist = with_retry(client.get_metric_history, run_id, key)
    return sorted((m.step, m.value) for m in hist)


def find_runs(cfg: Any, stage: str | None = None) -> list[RunRecord]:
    """Runs of the study's experiment (optionally of one stage), newest first."""
    mlflow = mlflow_module()
    client = mlflow.MlflowClient(tracking_uri=tracking_uri(cfg))
    exp = with_retry(client.get_experiment_by_name, experiment_name(cfg))
    if exp is None:
        return []
    flt = f"tags.`hexfdi.stage` = '{stage}'" if stage else ""
    runs = with_retry(client.search_runs, [exp.experiment_id], flt,
                      order_by=["attributes.start_time DESC"])
    return [_record(client, r) for r in runs]


def load_torch_model(cfg: Any, model_uri: str) -> Any:
    """A torch module logged by :meth:`Tracker.log_torch_model` (``models:/<id>`` URI), read
    from the study's store (the fluent loader would otherwise look in ./mlflow.db)."""
    mlflow = mlflow_module()
    from mlflow import pytorch as mlflow_pytorch

    prev = mlflow.get_tracking_uri()
    mlflow.set_tracking_uri(tracking_uri(cfg))
    try:
        return with_retry(mlflow_pytorch.load_model, model_uri)
    finally:
        mlflow.set_tracking_uri(prev)


def logged_models(cfg: Any, run_id: str) -> dict[str, str]:
    """name -> model URI of the LoggedModels a run produced."""
    client = mlflow_module().MlflowClient(tracking_uri=tracking_uri(cfg))
    run = with_retry(client.get_run, run_id)
    models = with_retry(client.search_logged_models, [run.info.experiment_id])
    return {m.name: m.model_uri for m in models if m.source_run_id == run_id}


def download_artifact(cfg: Any, run_id: str, path: str, dst: str | os.PathLike) -> Path:
    """Copy one artifact of a run (e.g. ``model/model.json``) into the folder ``dst``."""
    client = mlflow_module().MlflowClient(tracking_uri=tracking_uri(cfg))
    Path(dst).mkdir(parents=True, exist_ok=True)
    return Path(with_retry(client.download_artifacts, run_id, path, str(dst)))


# ------------------------------------------------------------------------------------------
# command line: python -m hexfdi.tracking init [--marker PATH] [overrides]
# ------------------------------------------------------------------------------------------


def main(argv: Sequence[str] | None = None) -> int:
    import argparse

    from hexfdi.config import ConfigError, compose

    p = argparse.ArgumentParser(prog="python -m hexfdi.tracking",
                                description="Initialise the study's MLflow store (mlflow_init).")
    p.add_argument("command", choices=["init"])
    p.add_argument("--marker", help="write the experiment JSON here "
                                    "(default <paths.study_dir>/mlflow_experiment.json)")
    p.add_argument("overrides", nargs="*")
    a = p.parse_args(argv)
    try:
        cfg = compose(a.overrides)
    except ConfigError as e:
        print(f"hexfdi tracking: error: {e}", file=sys.stderr)
        return 2
    marker = a.marker or str(Path(cfg.paths.study_dir) / "mlflow_experiment.json")
    eid = init_store(cfg, marker)
    print(f"MLflow experiment {experiment_name(cfg)} (id {eid}) in {tracking_uri(cfg)}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())

"""Where a stage loads the trained monitor bundle from: a file, an MLflow run or a registered model.

    load_bundle(source, cfg=None) -> Bundle | dict
        the paper's Bundle, or another diagnoser's bundle document (format
        hexfdi.diagnoser/1, for hexfdi.diagnosers.load);
        source: a model.json path, a folder holding model.json, ``runs:/<run id>[/<artifact>]``,
        a bare MLflow run id (32 hex digits) or ``models:/<name>/<version or alias>``; MLflow
        sources are resolved through hexfdi.tracking with ``cfg`` (default: the composed config)
        and the artifact ``model/model.json`` of the run unless a path is given

It reads files and talks to MLflow, so it lives at the edge (the monitor and report stages call
it); the bundle itself and its evaluation are hexfdi.models.bundle and hexfdi.monitor.
"""

from __future__ import annotations

import json
import os
import posixpath
import re
import tempfile
from pathlib import Path
from typing import Any

from hexfdi import tracking
from hexfdi.config import ConfigError, compose
from hexfdi.diagnosers.base import FORMAT as DIAGNOSER_FORMAT
from hexfdi.models.bundle import read_bundle

MODEL_ARTIFACT = "model/model.json"  # where the train stage logs the bundle in its run
_RUN_ID = re.compile(r"[0-9a-f]{32}\Z")


def _diagnoser_document(path: Path) -> dict[str, Any] | None:
    """The decoded document when ``path`` holds another diagnoser's bundle (format
    hexfdi.diagnoser/1; hexfdi.diagnosers.load decides with it), else None."""
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError):
        return None
    return doc if isinstance(doc, dict) and doc.get("format") == DIAGNOSER_FORMAT else None


def _read(path: Path) -> Any:
    """A JSON bundle (a ``.json`` file or a folder holding ``model.json``): the paper's Bundle,
    or the document of another diagnoser's bundle; anything else, or a file that is not a
    valid bundle, is one ConfigError line."""
    if path.is_dir():
        path = path / "model.json"
    if not path.exists():
        raise ConfigError(f"monitor.model = {str(path)!r} does not exist (a model.json, its "
                          "folder, runs:/<id>, a run id or models:/<name>/<version>)")
    if path.suffix.lower() != ".json":
        raise ConfigError(f"monitor.model = {str(path)!r} is not a JSON bundle (model.json) or "
                          "an MLflow model (runs:/<id>, a run id, models:/<name>/<version>)")
    doc = _diagnoser_document(path)
    if doc is not None:
        return doc
    try:
        return read_bundle(path)
    except (ValueError, KeyError, TypeError, IndexError, AttributeError, UnicodeDecodeError,
            OSError) as e:  # BundleError is a ValueError; a corrupt file raises the others
        reason = " ".join(str(e).split())[:200] or type(e).__name__
        raise ConfigError(f"monitor.model = {str(path)!r} is not a valid JSON bundle: "
                          f"{reason}") from None


def _artifact_path(artifact: str, source: str) -> str:
    """The artifact path inside a run, refused if it could leave the run's artifact store."""
    a = artifact.replace("\\", "/")
    norm = posixpath.normpath(a)
    if a.startswith("/") or norm == ".." or norm.startswith("../") or ".." in a.split("/"):
        raise ConfigError(f"monitor.model = {source!r}: the artifact path {artifact!r} leaves "
                          "the run's artifact store (no '..' or absolute paths)")
    return norm


def _check_store(cfg: Any, source: str) -> None:
    """Refuse to read from a local MLflow store that does not exist: opening it would create
    it (an empty mlflow.db wherever the command was run)."""
    uri = tracking.tracking_uri(cfg)
    local = None
    if uri.startswith("sqlite:///"):
        local = Path(uri[len("sqlite:///"):])
    elif uri.startswith("file:"):
        from urllib.parse import urlparse

        local = Path(urlparse(uri).path)
    elif "://" not in uri:
        local = Path(uri)
    if local is not None and not Path(local).exists():
        raise ConfigError(f"monitor.model = {source!r}: no MLflow store at {str(local)!r} "
                          "(tracking.uri / paths.results); run from the study's root folder "
                          "or set tracking.uri")


def _from_run(cfg: Any, run_id: str, artifact: str, source: str = "") -> Any:
    source = source or f"runs:/{run_id}/{artifact}"
    if not _RUN_ID.match(run_id):
        raise ConfigError(f"monitor.model = {source!r}: {run_id!r} is not an MLflow run id "
                          "(32 hex digits)")
    artifact = _artifact_path(artifact, source)
    _check_store(cfg, source)
    mlflow = tracking.mlflow_module()
    with tempfile.TemporaryDirectory(prefix="hexfdi-model-") as tmp:
        try:
            local = Path(tracking.download_artifact(cfg, run_id, artifact, tmp)).resolve()
        except (mlflow.exceptions.MlflowException, OSError) as e:
            reason = " ".join(str(e).split())[:200]
            raise ConfigError(f"monitor.model = {source!r}: cannot read the artifact: "
                              f"{reason}") from None
        if not local.is_relative_to(Path(tmp).resolve()):  # pragma: no cover - refused above
            raise ConfigError(f"monitor.model = {source!r}: the artifact resolves outside the "
                              "download folder")
        return _read(local)


def _model_version_run(cfg: Any, name: str, ref: str) -> str:
    """Run id behind a registered model version or alias (through hexfdi.tracking's mlflow)."""
    source = f"models:/{name}/{ref}"
    _check_store(cfg, source)
    mlflow = tracking.mlflow_module()
    client = mlflow.MlflowClient(tracking_uri=tracking.tracking_uri(cfg))
    try:
        if ref.isdigit():
            mv = tracking.with_retry(client.get_model_version, name, ref)
        elif ref == "latest":
            versions = tracking.with_retry(client.search_model_versions, f"name = '{name}'")
            if not versions:
                raise ConfigError(f"monitor.model = {source!r}: no versions registered")
            mv = max(versions, key=lambda v: int(v.version))
        else:
            mv = tracking.with_retry(client.get_model_version_by_alias, name, ref)
    except mlflow.exceptions.MlflowException as e:
        reason = " ".join(str(e).split())[:200]
        raise ConfigError(f"monitor.model = {source!r}: {reason}") from None
    return str(mv.run_id)


def load_bundle(source: str | os.PathLike, cfg: Any = None) -> Any:
    """The bundle from a path or an MLflow reference (module docstring).

    Only JSON bundles and the MLflow model's ``model.json`` artifact are loaded; an artifact
    path that would leave the run's store is refused, and a local MLflow store that does not
    exist is an error (never created as a side effect of reading).
    """
    s = str(source)
    if not s:
        raise ConfigError("monitor.model is empty: give a model.json path or an MLflow run")
    is_mlflow = s.startswith(("runs:/", "models:/")) or (_RUN_ID.match(s) and not Path(s).exists())
    if not is_mlflow:
        return _read(Path(s))
    if cfg is None:
        cfg = compose()
    if s.startswith("runs:/"):
        rest = s[len("runs:/"):].strip("/")
        run_id, _, artifact = rest.partition("/")
        return _from_run(cfg, run_id, artifact or MODEL_ARTIFACT, s)
    if s.startswith("models:/"):
        parts = s[len("models:/"):].strip("/").split("/")
        if len(parts) != 2 or not all(parts):
            raise ConfigError(f"monitor.model = {s!r} must be models:/<name>/<version or alias>")
        return _from_run(cfg, _model_version_run(cfg, parts[0], parts[1]), MODEL_ARTIFACT, s)
    return _from_run(cfg, s, MODEL_ARTIFACT, s)

"""Pluggable diagnosers (issue 14): one interface (hexfdi/diagnosers/base.py), one module per
method, one config file per method (conf/model/<name>.yaml, the Hydra option ``model=<name>``).

Public API::

    names() -> tuple[str, ...]               registered methods
    get(name) -> Method                      the method object (fit(table, params, ctx) -> doc)
    load(doc) -> Decider                     a bundle document (model.json of either format)
    load_path(path) -> Decider
    method_config(name) -> dict              conf/model/<name>.yaml: {name, params, ...}

Adding a method: a module here with ``METHOD`` (``name``, ``fit``), its name in ``REGISTRY``,
and ``conf/model/<name>.yaml`` (``defaults: [base_model, _self_]``, ``name``, ``params``);
then ``hexfdi train model=<name>`` fits it and ``hexfdi monitor`` decides with its bundle.
"""

from __future__ import annotations

import importlib
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from hexfdi.config import CONF_DIR, ConfigError

REGISTRY = {
    "paper": "hexfdi.diagnosers.paper",
    "normalised": "hexfdi.diagnosers.normalised",
    "mnlogit": "hexfdi.diagnosers.mnlogit",
    "mlp": "hexfdi.diagnosers.mlp",
    "kofn": "hexfdi.diagnosers.sequential",
    "cusum": "hexfdi.diagnosers.sequential",
    "quad": "hexfdi.diagnosers.quantifiers",
    "huber": "hexfdi.diagnosers.quantifiers",
    "allocation": "hexfdi.diagnosers.allocation",
}


def names() -> tuple[str, ...]:
    return tuple(REGISTRY)


def get(name: str) -> Any:
    """The method registered as ``name``; ConfigError naming the allowed names otherwise."""
    if name not in REGISTRY:
        raise ConfigError(f"model.name = {name!r} is not one of {'|'.join(REGISTRY)}")
    mod = importlib.import_module(REGISTRY[name])
    methods = getattr(mod, "METHODS", None)
    return methods[name] if methods else mod.METHOD


def load(doc: Mapping[str, Any]) -> Any:
    """A Decider from a bundle document: model.json (the paper) or hexfdi.diagnoser/1."""
    from hexfdi.diagnosers.base import FORMAT, Composite
    from hexfdi.models.bundle import FORMAT as PAPER_FORMAT
    from hexfdi.models.bundle import BundleError

    fmt = doc.get("format")
    if fmt == PAPER_FORMAT:
        from hexfdi.diagnosers.paper import PaperDecider

        return PaperDecider(doc)
    if fmt == FORMAT:
        return Composite(doc)
    raise BundleError(f"model.json: format = {fmt!r} is not one of {PAPER_FORMAT}|{FORMAT}")


def load_path(path: str | os.PathLike) -> Any:
    from hexfdi.diagnosers.base import read_document

    return load(read_document(path))


def method_config(name: str, conf_dir: str | os.PathLike = CONF_DIR) -> dict[str, Any]:
    """The method's Hydra option conf/model/<name>.yaml as a plain dict (``name`` defaults to
    the file's, ``params`` to {}), without its ``defaults`` list: what ``model=<name>`` puts
    into ``cfg.model`` over the schema's defaults."""
    from omegaconf import OmegaConf

    get(name)
    path = Path(conf_dir) / "model" / f"{name}.yaml"
    if not path.exists():
        raise ConfigError(f"model = {name!r}: {path} does not exist")
    d = OmegaConf.to_container(OmegaConf.load(path), resolve=True)
    d.pop("defaults", None)
    d.setdefault("name", name)
    d.setdefault("params", {})
    if d["name"] != name:
        raise ConfigError(f"{path}: name = {d['name']!r} must be the file's name {name!r}")
    return d

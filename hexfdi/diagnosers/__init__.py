"""Pluggable diagnosers (issue 14): one interface (hexfdi/diagnosers/base.py), one module per
method, one config file per method (conf/model/<name>.yaml, the Hydra option ``model=<name>``).

Public API::

    names() -> tuple[str, ...]               registered methods
    get(name) -> Method                      the method object (fit(table, params, ctx) -> doc)
    load(doc) -> Decider                     a bundle document (model.json of either format)
    load_path(path) -> Decider
    method_config(name) -> dict              conf/model/<name>.yaml: {name, params, ...}

Adding a method is two files: ``hexfdi/diagnosers/<name>.py`` with ``METHOD`` (``name``,
``fit``) and ``conf/model/<name>.yaml`` (``defaults: [base_model, _self_]``, ``name``,
``params``); a module beside a config of its name is found by that convention, no list to
edit (``allocation`` is registered so). Then ``hexfdi train model=<name>`` fits it and
``hexfdi monitor`` decides with its bundle. ``REGISTRY`` names the built-in methods whose
module holds several (``METHODS``) or is named otherwise.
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
}


def discovered() -> tuple[str, ...]:
    """Methods by convention (module docstring): conf/model/<name>.yaml beside
    hexfdi/diagnosers/<name>.py, not in ``REGISTRY``, sorted."""
    here = Path(__file__).resolve().parent
    return tuple(sorted(p.stem for p in (Path(CONF_DIR) / "model").glob("*.yaml")
                        if p.stem not in REGISTRY and (here / f"{p.stem}.py").is_file()))


def names() -> tuple[str, ...]:
    """Every method: the built-ins in ``REGISTRY`` order, then the discovered ones."""
    return (*REGISTRY, *discovered())


def _module(name: str) -> str:
    if name in REGISTRY:
        return REGISTRY[name]
    if name in discovered():
        return f"{__name__}.{name}"
    raise ConfigError(f"model.name = {name!r} is not one of {'|'.join(names())}")


def get(name: str) -> Any:
    """The method registered as ``name``; ConfigError naming the allowed names otherwise."""
    mod = importlib.import_module(_module(name))
    methods = getattr(mod, "METHODS", None)
    method = methods.get(name) if methods else getattr(mod, "METHOD", None)
    if method is None or getattr(method, "name", None) != name:
        raise ConfigError(f"model.name = {name!r}: {mod.__name__} declares no METHOD named "
                          f"{name!r}")
    return method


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

"""Composition of the configuration tree: Hydra over ``conf/`` with the typed schemas
(:mod:`hexfdi.config.schema`), the dotted group spelling, and a fast path for plain overrides.

Every Hydra config group in ``conf/`` is backed by a schema dataclass registered in Hydra's
ConfigStore, so a typo'd key or a value of the wrong type is rejected when the configuration is
composed; the ranges are checked after it (:mod:`hexfdi.config.validation`).

Group selections may be written with a dot as well as with Hydra's slash, because users and the
study scripts name them that way: ``sim.turbulence=light`` is read as ``sim/turbulence=light``
(see :func:`normalise_overrides`).

Composition speed (``hexfdi <stage> --cfg`` is meant to answer in well under a second): Hydra's
pass over the defaults list of the ~34 config nodes (config files and their schemas) costs
0.6–0.7 s of CPU, most of it OmegaConf deep copies of the structured schemas, and importing
hydra's ConfigStore and converting the schemas into it another 0.2–0.3 s. So the schemas are
registered only when Hydra composes (:func:`register_schemas`), and :func:`compose` runs that
pass once per set of group selections and keeps its result, in the process and on disk
(:func:`_base_config`); the value overrides are then applied to a copy as Hydra applies them
after that pass, plain ones (numbers, names, paths) without importing hydra at all. What is
left is importing omegaconf (0.1–0.2 s) and this package: ``hexfdi simulate --cfg …`` took
0.40 s of CPU (0.58 s wall) against 1.02 s (1.47 s) before, median of 5 fresh processes on the
shared 2-core machine at load ~8 (benchmarks/bench_startup.py). The first compose of a new set
of group selections costs what Hydra costs (``--cfg, first`` in that benchmark: 1.3 s of CPU).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import pickle
import re
import sys
import typing
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from omegaconf import DictConfig, ListConfig, OmegaConf

from hexfdi.config import schema
from hexfdi.config.schema import SIM_GROUPS, TOP_GROUPS, Config, ConfigError
from hexfdi.config.validation import validate

CONF_DIR = Path(__file__).resolve().parents[2] / "conf"

_REGISTERED = False


def register_schemas() -> None:
    """Put the schemas into Hydra's ConfigStore (``base_config``, ``<group>/base_<group>``), once
    per process. Every Hydra composition of ``conf/`` needs it first; importing this module does
    not do it (hydra's import and the schema conversion cost 0.2–0.3 s)."""
    global _REGISTERED
    if _REGISTERED:
        return
    from hydra.core.config_store import ConfigStore

    cs = ConfigStore.instance()
    cs.store(name="base_config", node=Config)
    for name, node in TOP_GROUPS.items():
        cs.store(group=name, name=f"base_{name}", node=node)
    for name, node in SIM_GROUPS.items():
        cs.store(group=f"sim/{name}", name=f"base_{name}", node=node)
    _REGISTERED = True


# --------------------------------------------------------------------------------------------
# composition
# --------------------------------------------------------------------------------------------


def group_options(group: str) -> list[str]:
    """The options of a config group, e.g. ``group_options("sim/turbulence")``."""
    d = CONF_DIR / group
    return sorted(p.stem for p in d.glob("*.yaml")) if d.is_dir() else []


def normalise_overrides(overrides: Sequence[str]) -> list[str]:
    """Rewrite dotted group selections (``sim.gust=none``) into Hydra's form (``sim/gust=none``).

    Only a bare option name on a key that is a config group is rewritten; an unknown option is
    reported with the list of valid ones instead of Hydra's type error.
    """
    from hexfdi.names import check_name

    out = []
    for ov in overrides:
        key, sep, value = ov.partition("=")
        bare = key.lstrip("+~")
        group = bare.replace(".", "/")
        if sep and bare in ("study", "grid"):
            check_name(bare, value)  # a folder name / a conf/grid file: no '/', '..'
        if sep and key.startswith("+") and "/" not in bare and not (CONF_DIR / group).is_dir():
            _check_schema_key(key, bare)
        if sep and "." in bare and (CONF_DIR / group).is_dir() and "/" not in bare:
            options = group_options(group)
            if value not in options:
                raise ConfigError(f"{bare}: '{value}' is not one of {'|'.join(options)}")
            out.append(f"{key[: len(key) - len(bare)]}{group}={value}")
        else:
            out.append(ov)
    return out


def _check_schema_key(key: str, bare: str) -> None:
    """Hydra's ``+key=value`` appends a key the typed schema lacks (``+sim.flight.sped=9`` was
    composed and ignored); only keys of the schema may be given, so a typo fails here."""
    import difflib

    node: Any = Config
    parts = bare.split(".")
    for i, part in enumerate(parts):
        names = [f.name for f in dataclasses.fields(node)] if dataclasses.is_dataclass(node) else []
        if part not in names:
            where = ".".join(parts[:i]) or "the configuration"
            near = difflib.get_close_matches(part, names, n=1)
            hint = f"; did you mean '{'.'.join([*parts[:i], near[0]])}'?" if near else ""
            raise ConfigError(f"{key}: {where} has no key '{part}' (appending keys outside the "
                              f"schema is refused{hint})")
        node = typing.get_type_hints(node, vars(schema))[part]


def compose(overrides: Sequence[str] = (), validate_config: bool = True) -> DictConfig:
    """Compose the configuration tree exactly as the ``hexfdi`` commands do.

    ``overrides`` are Hydra override strings (``["sim.gust.magnitude=10", "grid=smoke"]``). The
    result is resolved (no interpolations left), read-only, typed, and validated.

    Group selections (``sim/turbulence=light``) pick the base tree that Hydra composes from the
    defaults list (:func:`_base_config`, cached); the value overrides are applied to a copy of it
    with ``OmegaConf.update(cfg, key, value, merge=True)`` on the same struct-mode tree, which is
    what Hydra's compose does after that pass (``ConfigLoaderImpl._apply_overrides_to_config``).
    Plain overrides (:func:`_plain_overrides`: ``key=number|bool|null|name|path|[numbers]``)
    are read without importing hydra; any other override goes through Hydra's parser, and a list
    whose meaning depends on the rest of it (group ``+``/``~``, a package, a sweep, ``hydra.*``)
    through one whole Hydra compose; a group given twice takes its last selection, as Hydra's
    defaults list does (tests/test_cli.py compares the two). An override that fails on the plain
    path is redone by Hydra, so errors carry Hydra's message.
    """
    ovs = normalise_overrides(overrides)
    plain = _compose_plain(ovs)
    if plain is not None:  # no override can have added an interpolation: resolve the base's
        cfg, groups = plain
        _resolve_at(cfg, _interpolations(groups))
        return finish_config(cfg, validate_config, resolved=True)
    from hydra._internal.config_loader_impl import ConfigLoaderImpl
    from hydra.errors import HydraException
    from omegaconf.errors import OmegaConfBaseException

    try:
        split = _split_overrides(ovs)
        if split is None:
            cfg = _hydra_compose(ovs)
        else:
            groups, values = split
            cfg = _base_copy(groups)
            ConfigLoaderImpl._apply_overrides_to_config(values, cfg)
    except (HydraException, OmegaConfBaseException) as e:
        raise ConfigError(_one_line(e)) from None
    return finish_config(cfg, validate_config)


# Plain overrides, read as Hydra's grammar (hydra/grammar/OverrideLexer.g4) reads them: a dotted
# key of identifiers; a value that is one INT, FLOAT, BOOL or NULL token, a string that starts
# with a letter, '_' or '/' and holds only [A-Za-z0-9_./-] (one ID token or several tokens whose
# text Hydra keeps verbatim), or a flat list of numbers. Everything else is left to Hydra.
_PLAIN_KEY = re.compile(r"[A-Za-z_][A-Za-z0-9_]*(?:[./][A-Za-z_][A-Za-z0-9_]*)*")
_PLAIN_INT = re.compile(r"[+-]?(?:0|[1-9][0-9]*)")
_PLAIN_FLOAT = re.compile(r"[+-]?(?:(?:(?:0|[1-9][0-9]*)?\.[0-9]+|(?:0|[1-9][0-9]*)\.)"
                          r"(?:[eE][+-]?[0-9]+)?|(?:0|[1-9][0-9]*)[eE][+-]?[0-9]+)")
_PLAIN_STR = re.compile(r"[A-Za-z_/][A-Za-z0-9_./-]*")
_NOT_PLAIN = object()


def _plain_value(text: str) -> Any:
    """The value Hydra's parser gives ``text`` if it is plain, else ``_NOT_PLAIN``."""
    low = text.lower()
    if _PLAIN_INT.fullmatch(text):
        return int(text)
    if _PLAIN_FLOAT.fullmatch(text):
        return float(text)
    if low in ("true", "false"):
        return low == "true"
    if low == "null":
        return None
    if low.lstrip("+-") in ("inf", "nan") or low.startswith(("inf", "nan")):
        return _NOT_PLAIN  # FLOAT tokens in Hydra's lexer ("info", "nanny": left to Hydra)
    if _PLAIN_STR.fullmatch(text):
        return text
    if len(text) > 2 and text[0] == "[" and text[-1] == "]":
        items = [_plain_value(x) for x in text[1:-1].split(",")]
        if all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in items):
            return items
    return _NOT_PLAIN


def _plain_overrides(overrides: Sequence[str]) -> tuple[tuple[str, ...],
                                                       list[tuple[str, Any]]] | None:
    """(the group selections, sorted; the (key, value) overrides in order) if every override is
    plain, else None. A group selected twice takes its last selection, as Hydra does (a study's
    ``sim/turbulence=light`` after a scenario's own ``sim/turbulence=severe``)."""
    groups: dict[str, str] = {}
    values: list[tuple[str, Any]] = []
    for ov in overrides:
        key, sep, text = ov.partition("=")
        if not sep or not _PLAIN_KEY.fullmatch(key) or key.split(".")[0].split("/")[0] == "hydra":
            return None
        if (CONF_DIR / key).is_dir():
            if not _PLAIN_STR.fullmatch(text) or "/" in text \
                    or text.lower() in ("true", "false", "null") \
                    or text not in group_options(key):
                return None
            groups[key] = ov
        elif "/" in key:
            return None
        else:
            value = _plain_value(text)
            if value is _NOT_PLAIN:
                return None
            values.append((key, value))
    return tuple(sorted(groups.values())), values


def _compose_plain(overrides: Sequence[str]) -> tuple[DictConfig, tuple[str, ...]] | None:
    """(the composed tree, unresolved; its group selections) for a list of plain overrides,
    without importing hydra when the base tree is cached, or None (the list is not plain, or an
    override failed: Hydra redoes it)."""
    from omegaconf.errors import OmegaConfBaseException

    plain = _plain_overrides(overrides)
    if plain is None:
        return None
    groups, values = plain
    try:
        cfg = _base_copy(groups)
    except Exception:  # a Hydra error composing the selections: the Hydra path reports it
        return None
    try:
        for key, value in values:
            OmegaConf.update(cfg, key, value, merge=True)
    except (OmegaConfBaseException, ValueError, KeyError, TypeError, AttributeError):
        return None
    return cfg, groups


_INTERPOLATIONS: dict[tuple[str, ...], list[tuple[tuple[Any, ...], Any]]] = {}


def _interpolations(groups: tuple[str, ...]) -> list[tuple[tuple[Any, ...], Any]]:
    """(path of the parent container, key) of every interpolation node of the base tree of
    ``groups``, in tree order: the only nodes ``OmegaConf.resolve`` changes in a tree that
    plain overrides (whose values hold no ``${``) were applied to."""
    if groups not in _INTERPOLATIONS:
        found: list[tuple[tuple[Any, ...], Any]] = []

        def walk(node: Any, path: tuple[Any, ...]) -> None:
            keys = node.keys() if isinstance(node, DictConfig) else range(len(node))
            for k in keys:
                child = node._get_child(k)
                if child._is_interpolation():
                    found.append((path, k))
                elif isinstance(child, (DictConfig, ListConfig)) and not child._is_none() \
                        and not child._is_missing():
                    walk(child, (*path, k))

        walk(_base_copy(groups), ())
        _INTERPOLATIONS[groups] = found
    return _INTERPOLATIONS[groups]


def _resolve_at(cfg: DictConfig, nodes: list[tuple[tuple[Any, ...], Any]]) -> None:
    """``OmegaConf.resolve(cfg)`` for a tree whose interpolations can only sit at ``nodes``
    (:func:`_interpolations`): each is resolved by omegaconf's own step of ``resolve``
    (``omegaconf._impl._resolve_container_value``, a private function: an omegaconf upgrade
    must pass tests/test_config.py, which compares the pickled trees of a sample of Table 1,
    monitor and other configurations with the whole walk's; all 1,514 Table 1 and monitor
    configurations were pickle-identical when this was written), so the tree is the one the
    whole walk gives; the walk itself, a third of a compose's time, is skipped. A node an override
    replaced by a plain value is no interpolation any more and stays as it is."""
    from omegaconf._impl import _resolve_container_value

    def has(node: Any, k: Any) -> bool:
        # the key is there: without resolving its value, which ``k in node`` does (half of this
        # function's time); a None or missing container holds nothing to resolve
        if not isinstance(node, (DictConfig, ListConfig)) or node._is_none() \
                or node._is_missing() or node._is_interpolation():
            return False
        if isinstance(node, DictConfig):
            return k in node._content
        return 0 <= k < len(node)

    for path, key in nodes:
        parent: Any = cfg
        for k in path:
            if not has(parent, k):
                parent = None
                break
            parent = parent._get_child(k)
        if has(parent, key):
            _resolve_container_value(parent, key)


def _hydra_compose(overrides: Sequence[str]) -> DictConfig:
    """One whole Hydra compose of ``conf/`` (``config.yaml``) with ``overrides``."""
    from hydra import compose as hydra_compose
    from hydra import initialize_config_dir

    register_schemas()
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        return hydra_compose(config_name="config", overrides=list(overrides))


_PARSER: list[Any] = []  # Hydra's override parser, built once


def _split_overrides(overrides: Sequence[str]) -> tuple[tuple[str, ...], list[Any]] | None:
    """(the group selections, sorted; the parsed value overrides in order), or None when the
    list needs one whole Hydra compose (see :func:`compose`)."""
    from hydra.core.override_parser.overrides_parser import OverridesParser

    if not _PARSER:
        _PARSER.append(OverridesParser.create())
    groups: dict[str, str] = {}
    values = []
    for o in _PARSER[0].parse_overrides(list(overrides)):
        if o.is_hydra_override() or o.package is not None or o.is_sweep_override():
            return None
        if (CONF_DIR / o.key_or_group).is_dir():  # a config group, as Hydra's repository has
            if o.is_delete() or o.is_add() or o.is_force_add():
                return None
            groups[o.key_or_group] = o.input_line
        else:
            values.append(o)
    return tuple(sorted(groups.values())), values


_BASES: dict[tuple[str, ...], bytes] = {}  # this process's composed base trees, pickled


def _base_copy(groups: tuple[str, ...]) -> DictConfig:
    """A fresh, mutable copy of the base tree of ``groups`` (:func:`_base_config`), unpickled:
    the same typed tree as ``copy.deepcopy`` gives (node types, flags, parents) in about a
    third of its time (docs/timings.md)."""
    return pickle.loads(_base_config(groups))


def _base_config(groups: tuple[str, ...]) -> bytes:
    """The tree Hydra composes for the group selections ``groups`` alone, pickled.

    Kept in this process and written to ``$HEXFDI_CACHE/compose/<key>.pkl`` (default
    ~/.cache/hexfdi, beside the controller design cache), the key hashing what the tree depends
    on: every ``conf/**/*.yaml`` (path and bytes), the schema module's source, the hydra
    (its ``__init__.py``), omegaconf and Python versions, and ``groups``. An unreadable cache
    file is composed anew; a cache folder that cannot be written is skipped (the compose is then
    as slow as Hydra's, 0.6–0.7 s, and the result the same).
    """
    if groups in _BASES:
        return _BASES[groups]
    path = _compose_cache_dir() / f"{_compose_key(groups)}.pkl"
    try:
        data = path.read_bytes()
        if not isinstance(pickle.loads(data), DictConfig):
            data = None
    except Exception:  # absent, truncated or from an incompatible library: compose anew
        data = None
    if data is None:
        data = pickle.dumps(_hydra_compose(groups), protocol=pickle.HIGHEST_PROTOCOL)
        try:
            from hexfdi.atomic import atomic_path

            with atomic_path(path) as tmp:
                tmp.write_bytes(data)
        except OSError:
            pass  # a read-only cache folder: the next process composes again
    _BASES[groups] = data
    return data


def _compose_cache_dir() -> Path:
    return Path(os.environ.get("HEXFDI_CACHE", Path.home() / ".cache" / "hexfdi")) / "compose"


def _compose_key(groups: tuple[str, ...]) -> str:
    import importlib.util

    import omegaconf

    h = hashlib.sha1()
    for p in sorted(CONF_DIR.rglob("*.yaml")):
        h.update(p.relative_to(CONF_DIR).as_posix().encode() + b"\0" + p.read_bytes() + b"\0")
    h.update(Path(schema.__file__).read_bytes())  # the schemas the tree is typed by
    hydra = importlib.util.find_spec("hydra")  # its __init__.py holds __version__; no import
    h.update(Path(hydra.origin).read_bytes() if hydra and hydra.origin else b"no hydra")
    h.update(f"{omegaconf.__version__};{sys.version}".encode())
    h.update(json.dumps(list(groups)).encode())
    return h.hexdigest()[:20]


def finish_config(cfg: DictConfig, validate_config: bool = True,
                  resolved: bool = False) -> DictConfig:
    """Resolve (no interpolations left; ``resolved``: the caller did), make read-only and
    validate a composed tree: the last step of ``compose`` and of every faster path that builds
    the same tree."""
    if not resolved:
        OmegaConf.resolve(cfg)
    OmegaConf.set_readonly(cfg, True)
    if validate_config:
        validate(cfg)
    return cfg


def _one_line(e: Exception) -> str:
    lines = [ln.strip() for ln in str(e).splitlines() if ln.strip()]
    keep = [ln for ln in lines if not ln.startswith(("full_key", "object_type", "reference_type"))]
    full = [ln for ln in lines if ln.startswith("full_key")]
    msg = keep[0] if keep else type(e).__name__
    return f"{full[0].split(':', 1)[1].strip()}: {msg}" if full else msg



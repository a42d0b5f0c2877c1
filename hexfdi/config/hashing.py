"""Hashing and plain views of a composed configuration: ``config_hash`` (the records' metadata
hash and, of the sim section, the shared record store's key), ``to_dict`` and ``sim_params``.

A separate idea from composing and checking: what a hash covers decides which records are the
same record, so the rule that keeps old hashes when a field is added
(``HASH_NEUTRAL_SIM_FIELDS``) lives here, beside the hash.
"""

from __future__ import annotations

import hashlib
import json
from typing import Any

from omegaconf import DictConfig, ListConfig, OmegaConf

from hexfdi.config.schema import SimConfig


class _InterpolationLeftError(Exception):
    """A node still holds an interpolation: only omegaconf's own walk resolves it."""


def _content(node: Any) -> Any:
    """The plain value of ``node`` (a resolved tree's node), read off omegaconf's node storage."""
    if node._is_interpolation():
        raise _InterpolationLeftError
    if not isinstance(node, (DictConfig, ListConfig)):
        return node._value()
    if node._is_none():
        return None
    if node._is_missing():
        return "???"
    if isinstance(node, DictConfig):
        return {k: _content(v) for k, v in node._content.items()}
    return [_content(v) for v in node._content]


def plain_container(cfg: DictConfig | ListConfig) -> Any:
    """``OmegaConf.to_container(cfg, resolve=True, throw_on_missing=False)``, about 4x faster on
    a resolved tree (every composed config is; 1.5 against 6.1 ms for a Table 1 config): the
    walk reads omegaconf's node storage directly instead of dereferencing each node through its
    access path. A record's validation, hash and metadata convert its config two to three
    times. A tree that still holds an interpolation goes through omegaconf's own walk.
    tests/test_config.py compares the two on Table 1's configurations."""
    try:
        return _content(cfg)
    except _InterpolationLeftError:
        return OmegaConf.to_container(cfg, resolve=True, throw_on_missing=False)


def to_dict(cfg: DictConfig) -> dict[str, Any]:
    return plain_container(cfg)  # type: ignore[return-value]


# Fields added to the sim section after records were first keyed by its hash, with the values
# every record made before the field existed was simulated with (the hexacopter layout that
# hexfdi/sim/layout.py made configurable). config_hash leaves such a field out while it holds
# one of those values, so a config that means what it meant before keeps its hash: its record's
# metadata config_hash and its shared-store key (results/sims/<key>.parquet,
# scenarios.record_key) are unchanged and no user's store is re-simulated for the new field. Any
# other value enters the hash, so configs that differ in the field never share a hash (a dict
# with the key and one without it serialise differently). A field added later joins this table
# with its old values; a callable old value is read off the sim section itself.
def _integrator_step(sim: dict) -> Any:
    integ = sim.get("integrator")
    return integ.get("dt") if isinstance(integ, dict) else None


HASH_NEUTRAL_SIM_FIELDS: dict[tuple[str, str], tuple[Any, ...]] = {
    ("vehicle", "rotor_azimuth_offset_deg"): (0.0,),
    ("vehicle", "spin"): ([1.0, -1.0, 1.0, -1.0, 1.0, -1.0],),
    # null, or the integrator step itself: one Dryden step and one draw per integrator step, the
    # records before the field bit for bit
    ("turbulence", "noise_dt"): (None, _integrator_step),
}


def _same_value(a: Any, b: Any) -> bool:
    if b is None:
        return a is None
    if isinstance(b, list):
        return isinstance(a, (list, tuple)) and len(a) == len(b) and all(
            _same_value(x, y) for x, y in zip(a, b, strict=True))
    return not isinstance(a, bool) and isinstance(a, (int, float)) and float(a) == b


def _hash_view(sim: Any) -> Any:
    """A copy of a sim section without the ``HASH_NEUTRAL_SIM_FIELDS`` at their old values."""
    if not isinstance(sim, dict):
        return sim
    out = dict(sim)
    for (group, key), olds in HASH_NEUTRAL_SIM_FIELDS.items():
        sub = out.get(group)
        if isinstance(sub, dict) and key in sub and any(
                _same_value(sub[key], o(sim) if callable(o) else o) for o in olds):
            out[group] = {k: v for k, v in sub.items() if k != key}
    return out


def config_hash(cfg: DictConfig | dict, section: str | None = None) -> str:
    """sha1 of the resolved, key-sorted JSON of the config (or of one section of it); the sim
    fields of ``HASH_NEUTRAL_SIM_FIELDS`` are left out while they hold their old values."""
    d = cfg[section] if section else cfg  # of one section, only its own nodes are converted
    if isinstance(d, (DictConfig, ListConfig)):
        d = plain_container(d)
    if section == "sim":
        d = _hash_view(d)
    elif section is None and isinstance(d, dict) and "sim" in d:
        d = {**d, "sim": _hash_view(d["sim"])}
    return hashlib.sha1(json.dumps(d, sort_keys=True, default=str).encode()).hexdigest()[:16]


def sim_params(cfg: DictConfig) -> SimConfig:
    """The ``sim`` section as a plain (typed) dataclass instance for the physics code."""
    return OmegaConf.to_object(cfg.sim)  # type: ignore[return-value]



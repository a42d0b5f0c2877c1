"""Fast composition of many configurations in one process (Hydra's private loader API).

:class:`Composer` composes configurations identical to :func:`hexfdi.config.compose`, faster
because Hydra's defaults-list pass runs once per distinct set of group selections and only
Hydra's own value-override rules run per configuration (figures: docs/timings.md). It lives at
the edge because it reaches into ``hydra._internal``: the index stage
(:mod:`hexfdi.stages.scenarios`), the batch runner (:mod:`hexfdi.stages.batch`) and the
workflow's parse-time checks (workflow/rules/common.smk) use it; the domain modules never do
(tests/test_edge_rules.py).
"""

from __future__ import annotations

import pickle
from collections.abc import Sequence

from omegaconf import DictConfig

from hexfdi.config import CONF_DIR, ConfigError, compose, normalise_overrides


class Composer:
    """Compose many configurations in one process, identical to :func:`hexfdi.config.compose`.

    Hydra's defaults-list pass (the costly part) runs once per distinct set of group
    selections; the value overrides are then applied to a copy with Hydra's own rules
    (``ConfigLoaderImpl``), which is what Hydra does after that pass too. Overrides Hydra treats
    specially (package or delete syntax on groups, ``hydra.*``) fall back to a full compose.
    The base is kept pickled and each configuration unpickles its own copy: the same tree as
    ``copy.deepcopy`` (node types, flags, parents), about 3× faster (docs/timings.md).
    """

    def __init__(self) -> None:
        from hydra.core.override_parser.overrides_parser import OverridesParser

        self._parser = OverridesParser.create()
        self._bases: dict[tuple[str, ...], bytes] = {}

    def _is_group(self, key: str) -> bool:
        return (CONF_DIR / key).is_dir()

    def _base(self, groups: tuple[str, ...]) -> DictConfig:
        """A fresh copy of the composed base of these group selections."""
        if groups not in self._bases:
            from hydra import compose as hydra_compose
            from hydra import initialize_config_dir

            from hexfdi.config import register_schemas

            register_schemas()  # hexfdi.config registers them only when Hydra composes
            with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
                base = hydra_compose(config_name="config", overrides=list(groups))
            self._bases[groups] = pickle.dumps(base, protocol=pickle.HIGHEST_PROTOCOL)
        return pickle.loads(self._bases[groups])

    def __call__(self, overrides: Sequence[str], validate_config: bool = True) -> DictConfig:
        from hydra._internal.config_loader_impl import ConfigLoaderImpl
        from hydra.errors import HydraException
        from omegaconf.errors import OmegaConfBaseException

        from hexfdi.config import _one_line, finish_config

        ovs = normalise_overrides(list(overrides))
        try:
            parsed = self._parser.parse_overrides(ovs)
            groups, values = [], []
            for o in parsed:
                if o.is_hydra_override() or o.package is not None:
                    return compose(overrides, validate_config)
                if self._is_group(o.key_or_group):
                    if o.is_delete() or o.is_add() or o.is_force_add():
                        return compose(overrides, validate_config)
                    groups.append(o)
                else:
                    values.append(o)
            # last selection of a group wins, as in Hydra's defaults list
            last = {o.key_or_group: o.input_line for o in groups}
            cfg = self._base(tuple(sorted(last.values())))
            ConfigLoaderImpl._apply_overrides_to_config(values, cfg)
        except (HydraException, OmegaConfBaseException) as e:
            raise ConfigError(_one_line(e)) from None
        return finish_config(cfg, validate_config)

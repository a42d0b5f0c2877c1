"""The ``hexfdi`` command: one subcommand per stage, each a Hydra application over ``conf/``.

Every subcommand composes the same configuration tree with the given Hydra overrides (through
:func:`hexfdi.config.compose`, so the Snakemake rules, the tests and the CLI see identical
configurations), validates it before any work starts, and calls the stage's ``run(cfg)``.
"""

from __future__ import annotations

import argparse
import importlib
import importlib.machinery
import importlib.util
import sys
from collections.abc import Sequence

# name: (module:function, one-line help). A stage whose module is absent is not listed.
STAGES: dict[str, tuple[str, str]] = {
    "simulate": ("hexfdi.stages.simulate:run",
                 "simulate one scenario, write paths.output (Parquet)"),
    "scenarios": ("hexfdi.stages.scenarios:run", "expand a grid into the study's scenario index"),
    "features": ("hexfdi.stages.features:run",
                 "build the training feature table from simulated records"),
    "train": ("hexfdi.stages.train:run",
              "train the perceptron and the Scheffé regressions (MLflow)"),
    "monitor": ("hexfdi.monitor.stage:run", "run the online monitor over a record or a stream"),
    "report": ("hexfdi.stages.report:run", "Table 4 and the study's figures"),
    "fidelity": ("hexfdi.report.fidelity:run", "table of the fidelity studies, reports/fidelity/"),
    "compile": ("hexfdi.sim.jit:run", "compile the simulator's numba kernels into the cache "
                "(once per install: the first simulation then starts at once)"),
}

EPILOG = """\
overrides are Hydra overrides, e.g.
  hexfdi simulate sim.flight.speed=8 sim.flight.weight=4 sim.gust=one_minus_cosine \\
      sim.gust.magnitude=10 'sim.gust.direction=[0,0,1]' paths.output=results/gust.parquet
  hexfdi simulate --cfg            print the composed configuration and exit
"""


def _module_exists(module: str) -> bool:
    """Whether the dotted ``module`` exists, looked up on disk without importing its parent
    packages (``importlib.util.find_spec`` would import ``hexfdi.monitor``, i.e. numba and
    pandas, and ``hexfdi --help`` would take seconds)."""
    parts = module.split(".")
    spec = importlib.util.find_spec(parts[0])
    for name in parts[1:]:
        if spec is None or spec.submodule_search_locations is None:
            return False
        spec = importlib.machinery.PathFinder.find_spec(name,
                                                        list(spec.submodule_search_locations))
    return spec is not None


def available_stages() -> dict[str, tuple[str, str]]:
    return {name: (target, help_) for name, (target, help_) in STAGES.items()
            if _module_exists(target.split(":")[0])}


def _stage_overrides(stage: str, overrides: Sequence[str]) -> list[str]:
    """``hexfdi monitor input=<file> model=<path>``: short forms of monitor.input/model/output."""
    if stage != "monitor":
        return list(overrides)
    from hexfdi.config import group_options

    out = []
    models = set(group_options("model"))
    for ov in overrides:
        key, sep, value = ov.partition("=")
        if sep and key == "input":
            out.append(f"monitor.input={value}")
        elif sep and key == "model" and value not in models:
            out.append(f"monitor.model={value}")
        elif sep and key == "output":
            out.append(f"monitor.output={value}")
        else:
            out.append(ov)
    return out


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="hexfdi",
        description="Online rotor fault diagnosis of multicopters from boom strain signals.",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    sub = parser.add_subparsers(dest="stage", metavar="<stage>")
    for name, (_, help_) in available_stages().items():
        p = sub.add_parser(name, help=help_, description=help_, epilog=EPILOG,
                           formatter_class=argparse.RawDescriptionHelpFormatter)
        p.add_argument("overrides", nargs="*", help="Hydra overrides key=value")
        p.add_argument("--cfg", action="store_true", help="print the composed config and exit")
    return parser


def _one_line_warning(message, category, filename, lineno, line=None) -> str:
    return f"hexfdi: warning: {message}\n"


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not args.stage:
        parser.print_help()
        return 0
    # after parsing: --help never loads Hydra; --cfg loads Hydra, never numba, pandas or torch
    from hexfdi.config import ConfigError, compose

    target, _ = STAGES[args.stage]
    import warnings

    from hexfdi.config import ConfigWarning

    warnings.simplefilter("always", ConfigWarning)
    warnings.formatwarning = _one_line_warning
    try:
        overrides = _stage_overrides(args.stage, args.overrides)
        cfg = compose(overrides)
        if args.stage == "simulate":
            from hexfdi.config import check_unselected

            check_unselected(overrides, cfg)
    except ConfigError as e:
        print(f"hexfdi {args.stage}: error: {e}", file=sys.stderr)
        return 2
    if args.cfg:
        from omegaconf import OmegaConf

        print(OmegaConf.to_yaml(cfg))
        return 0
    module, func = target.split(":")
    try:
        from hexfdi.names import prepare_outputs

        # every output under paths.results/reports and creatable, before any work; then the
        # temp files of a killed earlier run of this stage are swept (hexfdi.atomic)
        prepare_outputs(cfg, args.stage)
        rc = getattr(importlib.import_module(module), func)(cfg)
    except ConfigError as e:
        print(f"hexfdi {args.stage}: error: {e}", file=sys.stderr)
        return 2
    except Exception as e:
        # a diverged or lost simulation (SimulationDiverged, VehicleLost): its module is loaded
        # if it raised, so the non-simulating stages do not pay for importing it
        sim = sys.modules.get("hexfdi.sim.simulate")
        if sim is None or not isinstance(e, sim.SimulationDiverged):
            raise
        print(f"hexfdi {args.stage}: error: {e}; no output written "
              "(sim.on_divergence=truncate keeps a record up to the loss)", file=sys.stderr)
        return 3
    return int(rc or 0)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())

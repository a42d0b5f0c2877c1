"""Import rules between the packages, read from the sources with ``ast`` (every import statement,
those inside functions included).

hexfdi/sim is pure physics: it imports the standard library (minus the modules that do file or
process I/O), numpy, scipy, numba, pandas (``simulate`` returns a DataFrame), hexfdi.config and
itself (and threadpoolctl, to pin the design's BLAS threads) — no record I/O (hexfdi.io, pyarrow), no metadata or study logic (hexfdi.scenarios),
no MLflow, no Hydra, no disk caches (hexfdi.atomic); those live in hexfdi/stages (issue 15).
"""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))
from _imports import imported_modules  # noqa: E402

PACKAGE = Path(__file__).resolve().parents[1] / "hexfdi"

# threadpoolctl: the controller design pins its BLAS thread count (a numerical setting, no I/O)
SIM_THIRD_PARTY = {"numpy", "scipy", "numba", "pandas", "threadpoolctl"}
SIM_HEXFDI = ("hexfdi.config", "hexfdi.sim")
# standard-library modules whose job is file, archive, database or process I/O
IO_STDLIB = {"zipfile", "tarfile", "shutil", "tempfile", "pickle", "shelve", "sqlite3", "dbm",
             "subprocess", "socket", "urllib", "http", "ftplib", "gzip", "bz2", "lzma", "csv"}


def sim_rule_violations(source: str) -> list[str]:
    """The imports in a hexfdi/sim module's ``source`` that the sim rule forbids."""
    bad = []
    for line, mod in imported_modules(source):
        top = mod.split(".")[0]
        if mod == "hexfdi":  # the package root: the numeric pins (hexfdi/__init__.py)
            ok = True
        elif top == "hexfdi":
            ok = any(mod == p or mod.startswith(p + ".") for p in SIM_HEXFDI)
        elif top == "__future__":
            ok = True
        elif top in sys.stdlib_module_names:
            ok = top not in IO_STDLIB
        else:
            ok = top in SIM_THIRD_PARTY
        if not ok:
            bad.append(f"line {line}: import {mod}")
    return bad


def test_the_sim_rule_flags_record_io_metadata_mlflow_hydra_and_disk_caches():
    src = "\n".join([
        "import numpy as np", "from hexfdi.config import SimConfig",
        "from hexfdi.sim import boom", "def f():",
        "    from hexfdi.io import write_record", "    import zipfile",
        "    from hexfdi.scenarios import scenario_metadata", "    import mlflow",
        "    from hydra import compose", "    from hexfdi import atomic", "    import pyarrow",
    ])
    assert sim_rule_violations(src) == [
        "line 5: import hexfdi.io", "line 6: import zipfile", "line 7: import hexfdi.scenarios",
        "line 8: import mlflow", "line 9: import hydra", "line 10: import hexfdi.atomic",
        "line 11: import pyarrow"]


@pytest.mark.parametrize("path", sorted((PACKAGE / "sim").glob("*.py")), ids=lambda p: p.name)
def test_sim_modules_import_only_config_numerics_and_sim(path):
    assert sim_rule_violations(path.read_text(encoding="utf-8")) == []

"""The edge rule outside hexfdi/sim, read from the sources with ``ast`` (every import statement,
those inside functions included): record and table I/O (hexfdi.io, pyarrow), atomic writes and
disk caches (hexfdi.atomic), MLflow (hexfdi.tracking, mlflow), the CLI (hexfdi.cli) and Hydra's
private API (hydra._internal) are used only at the edges — hexfdi/stages, hexfdi/cli.py, the
workflow — never by the domain modules below (issue 15). A domain module never imports the
edge (hexfdi.stages) either. The sim rule is tests/test_import_rules.py.
"""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))
from _imports import imported_modules  # noqa: E402

PACKAGE = Path(__file__).resolve().parents[1] / "hexfdi"

# module prefixes a domain module must not import
EDGE_ONLY = ("hexfdi.io", "hexfdi.atomic", "hexfdi.tracking", "hexfdi.cli", "hexfdi.stages",
             "mlflow", "pyarrow", "hydra._internal")

# the packages and modules this rule covers (paths relative to hexfdi/)
CLEAN = ("report", "scenarios.py", "monitor/export.py")  # the readers moved to stages/
# stand-alone studies inside report/ with their own main()/run() that read and write their own
# files (owned by other work; each must still violate, so the list cannot go stale silently)
NOT_YET = ("report/diagnosers.py", "report/fidelity.py")


def edge_rule_violations(source: str) -> list[str]:
    """The imports in a domain module's ``source`` that only the edges may make."""
    return [f"line {line}: import {mod}" for line, mod in imported_modules(source)
            if any(mod == p or mod.startswith(p + ".") for p in EDGE_ONLY)]


def _modules(entries: tuple[str, ...]) -> list[Path]:
    out = []
    for e in entries:
        p = PACKAGE / e
        out += sorted(p.rglob("*.py")) if p.is_dir() else ([p] if p.exists() else [])
    return out


DOMAIN = [p for p in _modules(CLEAN) if str(p.relative_to(PACKAGE)) not in NOT_YET]


def test_the_edge_rule_flags_io_atomic_tracking_cli_stages_mlflow_pyarrow_and_hydra_internal():
    src = "\n".join([
        "import numpy as np", "from hexfdi.config import ConfigError",
        "from hexfdi.report import table4", "import hydra", "def f():",
        "    from hexfdi.io import read_record", "    from hexfdi import atomic",
        "    from hexfdi import tracking", "    from hexfdi.cli import STAGES",
        "    from hexfdi.stages.report import run", "    import mlflow.exceptions",
        "    import pyarrow.parquet as pq", "    from hydra._internal.config_loader_impl import X",
        "    from hexfdi.iox import y",
    ])
    assert edge_rule_violations(src) == [
        "line 6: import hexfdi.io", "line 7: import hexfdi.atomic",
        "line 8: import hexfdi.tracking", "line 9: import hexfdi.cli",
        "line 10: import hexfdi.stages.report", "line 11: import mlflow.exceptions",
        "line 12: import pyarrow.parquet", "line 13: import hydra._internal.config_loader_impl"]


def test_the_rule_covers_the_report_package_scenarios_export_and_readers():
    names = {str(p.relative_to(PACKAGE)) for p in DOMAIN}
    assert {"report/analysis.py", "report/catalogue.py", "report/rendering.py",
            "report/table4.py", "report/training.py", "report/figures.py", "scenarios.py",
            "monitor/export.py"} <= names
    assert not names & set(NOT_YET)


@pytest.mark.parametrize("path", DOMAIN, ids=lambda p: str(p.relative_to(PACKAGE)))
def test_domain_modules_leave_io_mlflow_and_hydra_internals_to_the_edges(path):
    assert edge_rule_violations(path.read_text(encoding="utf-8")) == []


@pytest.mark.parametrize("rel", NOT_YET)
def test_the_exempted_studies_still_need_their_exemption(rel):
    """Once one of them is cleaned (or moved to hexfdi/stages), drop it from NOT_YET."""
    assert edge_rule_violations((PACKAGE / rel).read_text(encoding="utf-8")) != []


def test_the_stages_exist_for_what_left_the_domain_modules():
    stages = {p.name for p in (PACKAGE / "stages").glob("*.py")}
    assert {"report.py", "scenarios.py", "batch.py", "compose.py", "bundles.py",
            "readers.py"} <= stages
    assert not (PACKAGE / "monitor" / "readers.py").exists()

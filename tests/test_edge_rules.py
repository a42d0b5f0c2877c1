"""The edge rule outside hexfdi/sim, read from the sources with ``ast`` (every import statement,
those inside functions included): record and table I/O (hexfdi.io, pyarrow), atomic writes and
disk caches (hexfdi.atomic), MLflow (hexfdi.tracking, mlflow), the CLI (hexfdi.cli) and Hydra's
private API (hydra._internal) are used only at the edges — hexfdi/stages, hexfdi/cli.py, the
workflow — never by the domain modules below (issue 15): the report package, scenarios,
monitor/export, features (record reading and table writing are the features stage's), train
and models (atomic model files and the MLflow run are the train stage's). A domain module never imports the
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

# the packages and modules this rule covers (paths relative to hexfdi/): the readers moved to
# stages/readers.py, the features stage (record reading, table writing) to stages/features.py,
# the train stage (atomic model files, the MLflow run) to stages/train.py
CLEAN = ("report", "scenarios.py", "monitor/export.py", "features.py", "train.py", "models")
# each must still violate, so the list cannot go stale silently:
# - stand-alone studies inside report/ with their own main()/run() that read and write their
#   own files (owned by other work);
# - the models' own file writers (bundle.write_bundle / write_json_atomic,
#   perceptron.save_perceptron use hexfdi.atomic): the diagnosers and the diagnoser report
#   (being extended this session) write bundles through them; they move to the edge with those
NOT_YET = ("report/diagnosers.py", "report/fidelity.py", "models/bundle.py",
           "models/perceptron.py")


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


def test_the_rule_covers_the_report_package_scenarios_export_features_train_and_models():
    names = {str(p.relative_to(PACKAGE)) for p in DOMAIN}
    assert {"report/analysis.py", "report/catalogue.py", "report/rendering.py",
            "report/table4.py", "report/training.py", "report/figures.py", "scenarios.py",
            "monitor/export.py", "features.py", "train.py", "models/regression.py"} <= names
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
    assert {"report.py", "scenarios.py", "batch.py", "bundles.py",
            "readers.py", "features.py", "train.py"} <= stages
    assert not (PACKAGE / "monitor" / "readers.py").exists()


def test_the_rule_fails_on_a_stage_import_put_back_into_features_or_train():
    """What the features and train stages took out of their domain modules, put back, is
    flagged: the rule is not vacuous for them."""
    features = (PACKAGE / "features.py").read_text(encoding="utf-8")
    train = (PACKAGE / "train.py").read_text(encoding="utf-8")
    assert edge_rule_violations(features) == [] and edge_rule_violations(train) == []
    bad_f = features + "\n\ndef run(cfg):\n    from hexfdi.io import write_table_atomic\n"
    bad_t = train + "\nfrom hexfdi.atomic import atomic_path\nfrom hexfdi import tracking\n"
    assert [v.split(": ")[1] for v in edge_rule_violations(bad_f)] == [
        "import hexfdi.io"]
    assert [v.split(": ")[1] for v in edge_rule_violations(bad_t)] == [
        "import hexfdi.atomic", "import hexfdi.tracking"]

"""SLURM for real: the smoke study through workflow/profiles/slurm on a single-node cluster
(slurmctld, slurmd, slurmdbd on MariaDB) started by ../shared/tools/local-slurm.sh, with the
account and partition given on the command line only; its Table 4 equals a local run's.

Slow (a few minutes plus the cluster's installation on first use) and root-only: it installs
and starts system daemons. Run it with ``python -m pytest tests/workflow/test_slurm.py -m slow``.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
CLUSTER = REPO.parent / "shared/tools/local-slurm.sh"
CONFIG = ["grid=smoke", "study=slurm-smoke", "code_trigger=false", 'overrides=["tracking=off"]']

pytestmark = pytest.mark.slow


def snakemake(workdir: Path, *args: str, timeout: float = 2400) -> subprocess.CompletedProcess:
    cmd = [sys.executable, "-m", "snakemake", "-s", str(REPO / "Snakefile"), "--directory",
           str(workdir), *args]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)


@pytest.fixture(scope="module")
def cluster():
    pytest.importorskip("snakemake_executor_plugin_slurm",
                        reason="the SLURM executor is the [slurm] extra (in [dev] too)")
    if os.geteuid() != 0:
        pytest.skip("starting a SLURM cluster needs root")
    if not CLUSTER.exists():
        pytest.skip(f"{CLUSTER} is not here (it ships beside the repository on the project's "
                    "machines)")
    res = subprocess.run(["bash", str(CLUSTER)], capture_output=True, text=True, timeout=1800)
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-3000:]
    assert shutil.which("sbatch") and "batch" in res.stdout
    return res.stdout


def sacct_jobs(since: str) -> list[str]:
    """Names of the SLURM jobs (not steps) started since ``since`` (sacct's time format)."""
    res = subprocess.run(["sacct", "-X", "-n", "-P", "-S", since, "--format=JobName,State,Account,"
                          "Partition"], capture_output=True, text=True, check=True)
    return [ln for ln in res.stdout.splitlines() if ln.strip()]


def test_smoke_study_runs_through_the_slurm_profile_like_a_local_run(cluster, tmp_path):
    since = subprocess.run(["date", "+%Y-%m-%dT%H:%M:%S"], capture_output=True, text=True,
                           check=True).stdout.strip()
    on_slurm = tmp_path / "slurm"
    res = snakemake(on_slurm, "all", "--workflow-profile", str(REPO / "workflow/profiles/slurm"),
                    "--config", *CONFIG, "slurm_account=hexfdi", "slurm_partition=batch")
    log = res.stdout + res.stderr
    assert res.returncode == 0, log[-6000:]
    table = on_slurm / "reports/slurm-smoke/table4.csv"
    assert table.exists()
    # every cluster rule went through sbatch, under the account and partition given: the
    # executor names all jobs of one run by the run's id; 2 simulate batches, features, train,
    # 1 monitor batch, report (scenarios, link_* and all are local rules)
    rows = [ln.split("|") for ln in sacct_jobs(since)]
    runs: dict[str, list[list[str]]] = {}
    for r in rows:
        runs.setdefault(r[0], []).append(r)
    ours = max(runs.values(), key=len)
    assert len(ours) == 6, rows
    assert all(acc == "hexfdi" and part == "batch" for _, _, acc, part in ours), ours
    assert all(state == "COMPLETED" for _, state, _, _ in ours), ours
    assert "<account>" not in log and "No SLURM account given" not in log

    local = tmp_path / "local"
    res = snakemake(local, "-j2", "all", "--config", *CONFIG)
    assert res.returncode == 0, (res.stdout + res.stderr)[-6000:]
    assert (local / "reports/slurm-smoke/table4.csv").read_bytes() == table.read_bytes()

"""Content-addressed simulations: studies with equal sim configs share one record in
results/sims/, a model-only variant plans no simulate job, a sim variant plans them all, and
removing a study's folders leaves every record another study links to."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from collections import Counter
from pathlib import Path

import pytest

from hexfdi.config import compose
from hexfdi.scenarios import batches, expand_grid

REPO = Path(__file__).resolve().parents[2]
# code_trigger=false: other engineers edit hexfdi/ while these tests run
BASE = ["grid=smoke", "code_trigger=false"]


def dry(workdir: Path, *config: str) -> str:
    cmd = [sys.executable, "-m", "snakemake", "-s", str(REPO / "Snakefile"), "--directory",
           str(workdir), "-n", "-j2", "all", "--config", *BASE, *config]
    res = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-3000:]
    return res.stdout + res.stderr


def jobs(text: str) -> dict[str, list[str]]:
    """rule -> outputs of every job block of a dry run."""
    out = {}
    for m in re.finditer(r"^(?:local)?rule (\S+):\n((?:    .*\n)*)", text, re.M):
        outs = re.search(r"^    output: (.*)$", m.group(2), re.M)
        out[m.group(1)] = outs.group(1).split(", ") if outs else []
    return out


def family(rule: str) -> str:
    return rule.split("_")[0] if rule.startswith(("simulate_", "link_", "monitor_")) else rule


def store_outputs(js: dict[str, list[str]]) -> list[str]:
    return sorted(o for r, os_ in js.items() if family(r) == "simulate" for o in os_)


@pytest.fixture(scope="module")
def first_study(tmp_path_factory):
    """A checkout where study 'a' (the smoke grid) has simulated: its store records exist.
    They are empty stand-ins, which is all a dry run looks at (existence and dates)."""
    wd = tmp_path_factory.mktemp("shared")
    js = jobs(dry(wd, "study=a"))
    store = store_outputs(js)
    for f in store:
        (wd / f).parent.mkdir(parents=True, exist_ok=True)
        (wd / f).write_bytes(b"")
    return wd, js, store


def test_every_record_of_a_study_is_made_in_the_shared_store_and_linked(first_study):
    _, js, store = first_study
    n = len(expand_grid(compose(["grid=smoke"]).grid))
    links = sorted(o for r, os_ in js.items() if family(r) == "link" for o in os_)
    assert len(store) == len(set(store)) == n
    assert all(re.fullmatch(r"results/sims/[0-9a-f]{20}\.parquet", f) for f in store)
    assert len(links) == n and all(f.startswith("results/a/sim/") for f in links)


def test_a_model_only_variant_plans_no_simulate_job(first_study):
    wd, _, store = first_study
    js = jobs(dry(wd, "study=b", 'overrides=["model.perceptron.optimizer=adam"]'))
    per = Counter(family(r) for r in js)
    assert per["simulate"] == 0, sorted(js)
    assert per["link"] >= 1 and per["train"] == 1 and per["report"] == 1
    # the links of study b point at the records study a made
    assert {f for r, os_ in js.items() if family(r) == "link" for f in os_} == {
        f"results/b/sim/{s.id}.parquet" for s in expand_grid(compose(["grid=smoke"]).grid)}


def test_a_monitor_or_features_variant_plans_no_simulate_job(first_study):
    wd, _, _ = first_study
    for ov in ('overrides=["monitor.dead_channel_window=2.0"]',
               'overrides=["features.balance=false"]'):
        per = Counter(family(r) for r in jobs(dry(wd, "study=c", ov)))
        assert per["simulate"] == 0 and per["features"] == 1


def test_a_sim_variant_plans_every_simulate_job_into_new_records(first_study):
    wd, _, store = first_study
    js = jobs(dry(wd, "study=d", 'overrides=["sim.sensors.strain_noise=1e-6"]'))
    grid = expand_grid(compose(["grid=smoke"]).grid)
    per = Counter(family(r) for r in js)
    assert per["simulate"] == len(batches(grid, 2400.0))  # the workflow default
    new = store_outputs(js)
    assert len(new) == len(grid) and not set(new) & set(store)


def test_removing_a_study_removes_nothing_another_study_uses(first_study):
    wd, js, store = first_study
    # study b's folders as a real run leaves them: relative links into the store
    links = [o for r, os_ in js.items() if family(r) == "link" for o in os_]
    targets = [t for r, os_ in js.items() if family(r) == "simulate" for t in os_]
    assert len(links) == len(targets)
    for name in links:
        link = wd / name.replace("results/a/", "results/b/")
        link.parent.mkdir(parents=True, exist_ok=True)
        link.symlink_to(os.path.relpath(wd / store[0], link.parent))
    assert (wd / "results/b/sim").is_dir()
    subprocess.run(["rm", "-rf", str(wd / "results/b"), str(wd / "reports/b")], check=True)
    assert all((wd / f).exists() for f in store)
    assert Counter(family(r) for r in jobs(dry(wd, "study=a")))["simulate"] == 0


def test_the_record_key_follows_the_sim_config_not_the_study_or_model(first_study, tmp_path):
    _, _, store = first_study
    # a fresh checkout: every record is to be made, under the same keys as study a's
    fresh = store_outputs(jobs(dry(tmp_path, "study=e", 'overrides=["model.perceptron.lr=0.2"]')))
    assert fresh == store


def _old_record(path: Path, config_hash: str) -> None:
    """A record as the simulate rule wrote it before the shared store: a regular file with the
    hexfdi.scenario metadata (a data-less stand-in: adoption reads only the footer)."""
    import json

    import pyarrow as pa
    import pyarrow.parquet as pq

    path.parent.mkdir(parents=True, exist_ok=True)
    tbl = pa.table({"t": [0.0]}).replace_schema_metadata(
        {"hexfdi.scenario": json.dumps({"config_hash": config_hash})})
    pq.write_table(tbl, path)


@pytest.mark.slow  # ~50 s each of real Snakemake runs: the default suite stays under 15 min
def test_adopt_records_moves_a_studys_own_records_into_the_store(tmp_path):
    from hexfdi.config import config_hash

    grid = expand_grid(compose(["grid=smoke"]).grid)
    study = ["study=old", "grid=smoke", "sim.on_divergence=truncate"]
    composer = compose
    stale = grid[0].id
    for s in grid:
        h = config_hash(composer([*s.overrides(), *study]), "sim")
        _old_record(tmp_path / f"results/old/sim/{s.id}.parquet", "0" * 16 if s.id == stale else h)
    before = (tmp_path / f"results/old/sim/{grid[1].id}.parquet").stat().st_mtime_ns
    cmd = [sys.executable, "-m", "snakemake", "-s", str(REPO / "Snakefile"), "--directory",
           str(tmp_path), "-j1", "adopt_records", "--config", *BASE, "study=old"]
    res = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-3000:]
    assert f"moved {len(grid) - 1} own record(s)" in res.stderr
    assert f"1 made by another config or code left to rebuild (e.g. {stale})" in res.stderr
    sim = tmp_path / "results/old/sim"
    assert not (sim / f"{stale}.parquet").is_symlink()
    for s in grid[1:]:
        link = sim / f"{s.id}.parquet"
        assert link.is_symlink() and link.resolve().parent == (tmp_path / "results/sims")
    assert (sim / f"{grid[1].id}.parquet").lstat().st_mtime_ns == before
    # only the batch holding the stale record is simulated again (batches rerun whole)
    js = jobs(dry(tmp_path, "study=old"))
    assert [r for r in js if family(r) == "simulate"] == ["simulate_b00_000"]


@pytest.mark.slow  # ~50 s each of real Snakemake runs: the default suite stays under 15 min
def test_adopt_from_hard_links_another_studys_records_of_an_equal_config(tmp_path):
    """A variant's override that became the default: the variant's records (other spelling,
    other keys) are taken for the new study after their config hash is checked, as hard links
    (the same bytes, no copy), and only the batch of the stale record is left to simulate."""
    from hexfdi.config import config_hash
    from hexfdi.scenarios import record_key

    grid = expand_grid(compose(["grid=smoke"]).grid)
    donor = ["study=v", "grid=smoke", "sim.on_divergence=truncate", "sim.boom.tip_loads=thrust"]
    mine = ["study=new", "grid=smoke", "sim.on_divergence=truncate"]
    composer = compose
    stale = grid[0].id
    for s in grid:
        h = config_hash(composer([*s.overrides(), *donor]), "sim")
        assert h == config_hash(composer([*s.overrides(), *mine]), "sim")  # equal configs
        key = record_key(s, config_hash(composer([*s.overrides(), *donor[:3]]), "sim"),
                         donor)
        store = tmp_path / f"results/sims/{key}.parquet"
        _old_record(store, "0" * 16 if s.id == stale else h)
        link = tmp_path / f"results/v/sim/{s.id}.parquet"
        link.parent.mkdir(parents=True, exist_ok=True)
        link.symlink_to(os.path.relpath(store, link.parent))
    cmd = [sys.executable, "-m", "snakemake", "-s", str(REPO / "Snakefile"), "--directory",
           str(tmp_path), "-j1", "adopt_records", "--config", *BASE, "study=new",
           "adopt_from=v"]
    res = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-3000:]
    assert f"adopted {len(grid) - 1} of study 'v'" in res.stderr
    assert f"1 made by another config or code left to rebuild (e.g. {stale})" in res.stderr
    for s in grid[1:]:
        link = tmp_path / f"results/new/sim/{s.id}.parquet"
        assert link.is_symlink() and link.resolve().parent == (tmp_path / "results/sims")
        assert os.path.samefile(link, tmp_path / f"results/v/sim/{s.id}.parquet")
        assert link.resolve() != (tmp_path / f"results/v/sim/{s.id}.parquet").resolve()
    assert not (tmp_path / f"results/new/sim/{stale}.parquet").exists()
    js = jobs(dry(tmp_path, "study=new"))
    assert [r for r in js if family(r) == "simulate"] == ["simulate_b00_000"]


def test_adopt_from_must_be_a_plain_study_name(tmp_path):
    cmd = [sys.executable, "-m", "snakemake", "-s", str(REPO / "Snakefile"), "--directory",
           str(tmp_path), "-n", "-j1", "adopt_records", "--config", *BASE, "adopt_from=../x"]
    res = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert res.returncode != 0
    assert "--config adopt_from = '../x' is not a plain name" in res.stdout + res.stderr
    assert not (tmp_path / "results").exists()


def test_adopt_from_a_study_without_records_is_a_one_line_error(tmp_path):
    cmd = [sys.executable, "-m", "snakemake", "-s", str(REPO / "Snakefile"), "--directory",
           str(tmp_path), "-n", "-j1", "adopt_records", "--config", *BASE, "adopt_from=nosuch"]
    res = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert res.returncode != 0
    assert "--config adopt_from = 'nosuch': no study records in results/nosuch/sim/" \
        in res.stdout + res.stderr

"""Issue 18, recovery: temp files of killed writers are swept at stage start, a live writer's are
kept; the controller design cache uses a file only if its key and checksum match."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

import hexfdi.sim.controller as ctl
import hexfdi.stages.simulate as stage
from hexfdi.atomic import NEW_STALE_SECONDS, atomic_path, sweep_stale
from hexfdi.cli import main
from hexfdi.config import compose, sim_params

REPO = Path(__file__).resolve().parents[2]

# a writer that stops inside atomic_path (file partly written) until it is killed
WRITER = textwrap.dedent("""
    import sys, time
    from hexfdi.atomic import atomic_path
    with atomic_path(sys.argv[1]) as tmp, open(tmp, "wb") as fh:
        fh.write(b"half a PNG"); fh.flush()
        print(tmp, flush=True)
        time.sleep(float(sys.argv[2]))
""")


def _writer(target: Path, sleep: float = 600.0) -> tuple[subprocess.Popen, Path]:
    proc = subprocess.Popen([sys.executable, "-c", WRITER, str(target), str(sleep)],
                            stdout=subprocess.PIPE, text=True,
                            env={**os.environ, "PYTHONPATH": str(REPO)})
    return proc, Path(proc.stdout.readline().strip())


def _kill(proc: subprocess.Popen) -> None:
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=10)


@pytest.mark.parametrize("name", ["fig.png", "table.pdf", "metrics.json", "model.json"])
def test_sigkilled_writers_temp_is_swept_and_the_target_never_appears(tmp_path, name):
    target = tmp_path / name
    proc, tmp = _writer(target)
    _kill(proc)
    assert tmp.exists() and tmp.name.startswith(f".{name}.") and not target.exists()
    assert sweep_stale(tmp_path) == [tmp]
    assert list(tmp_path.iterdir()) == []


def test_a_live_writers_temp_survives_the_sweep(tmp_path):
    proc, tmp = _writer(tmp_path / "fig.png")
    try:
        assert sweep_stale(tmp_path) == []
        assert tmp.exists()
    finally:
        _kill(proc)
    assert sweep_stale(tmp_path) == [tmp]


def test_a_live_writer_finishes_normally_after_a_sweep(tmp_path):
    proc, tmp = _writer(tmp_path / "fig.png", sleep=1.0)
    assert sweep_stale(tmp_path) == []
    assert proc.wait(timeout=30) == 0
    assert (tmp_path / "fig.png").read_bytes() == b"half a PNG"
    assert not tmp.exists()


def test_only_our_temp_pattern_is_swept(tmp_path):
    keep = [".gitignore", ".notes.tmp", ".fig.png.zz.tmp", "fig.png.0123456789ab.tmp",
            ".fig.png.0123456789ab.txt", "record.parquet"]
    for k in keep:
        (tmp_path / k).write_text("mine")
    old_new = tmp_path / ".fig.png.0123456789ab.new"  # a creation interrupted long ago
    fresh_new = tmp_path / ".fig.png.ba9876543210.new"  # maybe a writer between open and lock
    legacy = [tmp_path / n for n in (".rec.parquet.abc_1234.tmp",  # mkstemp, before the lock
                                     ".fig05.tmp.png", ".table4.csv.tmp")]  # the old report's
    for p in (old_new, fresh_new, *legacy):
        p.write_text("")
    t = time.time() - NEW_STALE_SECONDS - 10
    os.utime(old_new, (t, t))
    assert sorted(sweep_stale(tmp_path)) == sorted([old_new, *legacy])
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(keep + [fresh_new.name])


def test_the_target_filter_sweeps_one_targets_temps_only(tmp_path):
    a, b = tmp_path / ".a.parquet.0123456789ab.tmp", tmp_path / ".a.parquet.x.0123456789ab.tmp"
    a.write_text("")
    b.write_text("")
    assert sweep_stale(tmp_path, target="a.parquet") == [a]
    assert b.exists()


def test_a_failed_write_still_cleans_up_and_keeps_the_old_file(tmp_path):
    target = tmp_path / "m.json"
    target.write_text("old")
    with pytest.raises(RuntimeError), atomic_path(target) as tmp:
        tmp.write_text("half")
        raise RuntimeError("boom")
    assert target.read_text() == "old" and list(tmp_path.iterdir()) == [target]


def test_each_stage_sweeps_its_output_folders_at_start(tmp_path, capsys):
    """A killed report left temps in reports/<study>/figures; the next report run (here it
    fails at once for lack of inputs) has swept them before doing anything else."""
    figs = tmp_path / "reports" / "s" / "figures"
    figs.mkdir(parents=True)
    proc, tmp = _writer(figs / "fig05.png")
    _kill(proc)
    unrelated = figs / ".keep"
    unrelated.write_text("")
    over = [f"paths.results={tmp_path / 'results'}", f"paths.reports={tmp_path / 'reports'}",
            "study=s", "tracking=off"]
    assert main(["report", *over]) == 2  # no index yet: a one-line error after the sweep
    assert not tmp.exists() and unrelated.exists()
    capsys.readouterr()


# ------------------------------------------------------------------ controller design cache


@pytest.fixture
def fake_design(monkeypatch, tmp_path):
    """design_schedule_for replaced by a cheap deterministic stand-in that counts its calls."""
    monkeypatch.setenv("HEXFDI_CACHE", str(tmp_path / "cache"))
    monkeypatch.setattr(ctl, "_MEMORY", {})
    calls = []

    def fake(model_factory, speeds, weights_kg, Q=None, R=None, design="lqr"):
        calls.append(1)
        ns, nw = len(speeds), len(weights_kg)
        rng = np.random.default_rng(0)  # identical arrays on every design
        return ctl.Schedule(np.asarray(speeds, float), np.asarray(weights_kg, float),
                            rng.normal(size=(ns, nw, 10)), rng.normal(size=(ns, nw, 4)),
                            rng.normal(size=(ns, nw, 6)), rng.normal(size=(ns, nw, 4, 18)),
                            rng.normal(size=(ns, nw, 10, 10)), rng.normal(size=(ns, nw, 10, 4)),
                            rng.normal(size=(ns, nw, 18)) + 1j)

    monkeypatch.setattr(ctl, "design_schedule_for", fake)
    return calls, tmp_path / "cache"


def _fresh(sim):
    ctl._MEMORY.clear()
    return stage.design_schedule(sim)


def test_cached_design_is_reused_only_when_intact(fake_design):
    calls, cache = fake_design
    sim = sim_params(compose([]))
    first = _fresh(sim)
    (path,) = cache.glob("controller-*.npz")
    again = _fresh(sim)
    assert len(calls) == 1 and np.array_equal(again.K, first.K)
    # tamper: one gain changed in the file, checksum left as it was
    with np.load(path) as d:
        arrays = {k: d[k] for k in d.files}
    arrays["K"] = arrays["K"].copy()
    arrays["K"][0, 0, 0, 0] += 1e-3
    with open(path, "wb") as fh:
        np.savez(fh, **arrays)
    redone = _fresh(sim)
    assert len(calls) == 2 and np.array_equal(redone.K, first.K)
    assert stage.load_cached(path, stage.design_cache_key(sim)) is not None  # rewritten intact
    # truncated file, and a file of another key under this name: redesigned, not used
    path.write_bytes(path.read_bytes()[:100])
    _fresh(sim)
    assert len(calls) == 3
    other = compose(["sim.rotor.omega_max=900"])
    other_path = cache / f"controller-{stage.design_cache_key(sim_params(other))}.npz"
    path.replace(other_path)
    assert stage.load_cached(other_path, stage.design_cache_key(sim_params(other))) is None


def test_design_key_follows_the_source_of_the_design(monkeypatch):
    names = {p.relative_to(REPO / "hexfdi").as_posix() for p in stage.design_sources()}
    assert {"sim/controller.py", "sim/quasi_steady.py", "sim/trim.py", "sim/rotor.py",
            "sim/inflow.py", "sim/airframe.py", "config/schema.py"} <= names
    assert "stages/report.py" not in names and "report/analysis.py" not in names
    assert "train.py" not in names and not any(n.startswith("diagnosers/") for n in names)
    sim = sim_params(compose([]))
    key = stage.design_cache_key(sim)
    monkeypatch.setattr(stage, "_SOURCE_HASH", ["0" * 64])  # as if any of those files changed
    assert stage.design_cache_key(sim) != key

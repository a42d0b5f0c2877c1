"""Issue 18, kill -9 in each stage: a stage's process is SIGKILLed while it writes an output
(the file's bytes are in its hidden temp file, not yet renamed), then the stage is run again
with the same command. Checked: the kill left no visible output that is not complete, the
resumed outputs are byte-identical to an uninterrupted run, and no temp file is left.

The kill point is made exact, not timed: a driver process wraps ``hexfdi.atomic.atomic_path``
so that the stage stops after its ``k``-th output is fully written to the temp file and before
the rename, prints ``PAUSED``, and waits for the SIGKILL. The study is the smoke grid (15
scenarios, 70 simulated seconds) in a temporary folder, tracking off.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from hexfdi.atomic import TEMP_RE
from hexfdi.cli import main
from hexfdi.config import compose
from hexfdi.scenarios import expand_grid
from hexfdi.stages.batch import run_batch

pytestmark = pytest.mark.slow
REPO = Path(__file__).resolve().parents[2]

DRIVER = textwrap.dedent("""
    import os, sys, time
    from contextlib import contextmanager
    import hexfdi.atomic as atomic
    real, stop_at, seen = atomic.atomic_path, int(os.environ["KILL9_AT"]), [0]

    @contextmanager
    def pausing(path):
        with real(path) as tmp:
            yield tmp
            seen[0] += 1
            if seen[0] == stop_at:  # complete in the temp file, not yet renamed
                print("PAUSED", path, flush=True)
                time.sleep(3600)

    atomic.atomic_path = pausing  # before any writer module binds the name
    from hexfdi.cli import main
    sys.exit(main(sys.argv[1:]))
""")


def _env():
    return {**os.environ, "PYTHONPATH": str(REPO)}


def _killed_mid_write(argv: list[str], k: int, cwd: Path) -> str:
    """Run ``hexfdi <argv>`` until its k-th atomic write is in its temp file; SIGKILL it."""
    proc = subprocess.Popen([sys.executable, "-c", DRIVER, *argv], cwd=cwd,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env={**_env(), "KILL9_AT": str(k)})
    try:
        line = ""
        while not line.startswith("PAUSED"):
            line = proc.stdout.readline()
            if not line and proc.poll() is not None:
                raise AssertionError(f"stage ended before write {k}: {proc.stderr.read()}")
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
    assert proc.returncode == -signal.SIGKILL
    return line.split(maxsplit=1)[1].strip()


def _resume(argv: list[str], cwd: Path) -> None:
    r = subprocess.run([sys.executable, "-m", "hexfdi.cli", *argv], cwd=cwd, env=_env(),
                       capture_output=True, text=True, timeout=1800)
    assert r.returncode == 0, r.stderr


def _files(root: Path) -> dict[str, bytes]:
    return {p.relative_to(root).as_posix(): p.read_bytes() for p in sorted(root.rglob("*"))
            if p.is_file() and not TEMP_RE.match(p.name)}


def _temps(root: Path) -> list[Path]:
    return [p for p in root.rglob(".*") if TEMP_RE.match(p.name)]


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    """The uninterrupted smoke study (in this process): its folders and every stage's argv."""
    root = tmp_path_factory.mktemp("k9")
    res, rep = root / "results", root / "reports"
    over = ["grid=smoke", "study=k9", f"paths.results={res}", f"paths.reports={rep}",
            "tracking=off", "sim.on_divergence=truncate"]
    cfg = compose(over)
    scen = expand_grid(cfg.grid)
    sim_dir, mon_dir = Path(cfg.paths.sim_dir), Path(cfg.paths.monitor_dir)
    model = Path(cfg.paths.model_dir) / "model.json"
    assert main(["scenarios", *over]) == 0
    run_batch("simulate", [[*s.overrides(), *over, f"paths.output={sim_dir / s.id}.parquet"]
                           for s in scen])
    assert main(["features", *over]) == 0
    assert main(["train", *over]) == 0
    tests = [s for s in scen if s.phase == "test"]

    def monitor_args(s, plot="false"):
        return [f"scenario.id={s.id}", f"monitor.input={sim_dir / s.id}.parquet",
                f"monitor.model={model}", f"monitor.output={mon_dir / s.id}.parquet",
                f"monitor.plot={plot}", *over]

    run_batch("monitor", [monitor_args(s) for s in tests])
    assert main(["report", *over]) == 0
    sim_one = next(s for s in scen if s.kind == "fault")
    return {
        "root": root, "over": over,
        "simulate": (sim_dir, ["simulate", *sim_one.overrides(), *over,
                               f"paths.output={sim_dir / sim_one.id}.parquet"],
                     [f"{sim_one.id}.parquet"], 1),
        "features": (Path(cfg.paths.features).parent, ["features", *over], ["train.parquet"], 1),
        "train": (Path(cfg.paths.model_dir), ["train", *over], None, 2),
        # the one stage run here with its plot: decisions then PNG, killed in the PNG write
        "monitor": (mon_dir, ["monitor", *monitor_args(tests[0], plot="true")],
                    [f"{tests[0].id}.parquet", f"{tests[0].id}.png"], 2),
        "report": (Path(cfg.paths.report_dir), ["report", *over], None, 3),
    }


def _reference(study, stage) -> tuple[Path, dict[str, bytes], list[str]]:
    folder, argv, names, _ = study[stage]
    if stage == "monitor":  # the fixture's monitor run had no plot: make the reference here
        assert main(argv) == 0
    ref = _files(folder)
    names = names or sorted(ref)
    return folder, {n: ref[n] for n in names}, names


# the report's README states the stage's wall time and the benchmarks, and matplotlib writes
# the creation date into every PDF; the rest is compared byte for byte
def _volatile(name: str) -> bool:
    return name == "README.md" or name.endswith(".pdf")


@pytest.mark.parametrize("stage", ["simulate", "features", "train", "monitor", "report"])
def test_kill_9_mid_write_then_rerun_equals_an_uninterrupted_run(study, stage):
    folder, ref, names = _reference(study, stage)
    _, argv, _, k = study[stage]
    for n in names:
        (folder / n).unlink()
    killed = Path(_killed_mid_write(argv, k, study["root"]))
    # nothing half-written: every visible output is complete (identical to the reference),
    # the interrupted one exists only as its hidden temp file
    after = _files(folder)
    assert killed.relative_to(folder).as_posix() not in after
    for n, data in after.items():
        if n in ref and not _volatile(n):
            assert data == ref[n], f"{stage}: {n} visible but not complete after kill -9"
    assert _temps(folder), "the kill did not land inside a write"
    _resume(argv, study["root"])
    got = _files(folder)
    for n in names:
        assert n in got, f"{stage}: {n} missing after the rerun"
        if not _volatile(n):
            assert got[n] == ref[n], f"{stage}: {n} differs from the uninterrupted run"
    assert not _temps(folder), "the rerun left temp files"

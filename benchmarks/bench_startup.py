"""Start-up times of this checkout against another commit, measured in the same run.

    python benchmarks/bench_startup.py [--base HEAD~1] [--runs 5] [--cold-runs 1] [--no-cold]
    python benchmarks/bench_startup.py --compile-profile     # where a cold compile goes

Each figure is the wall time from spawning a fresh Python process to its exit (and that
process's CPU time), median of the runs; the sides alternate in every round, so both see the
same load on a shared machine:
- ``--help``: ``hexfdi --help``;
- ``--cfg``: ``hexfdi simulate --cfg sim.flight.speed=7 sim.turbulence=light``, its compose
  cache warm (one untimed run first), and ``--cfg, first``: the same with an empty
  ``$HEXFDI_CACHE`` every run (Hydra composes);
- cold start: a 0.2 s simulation of the default scenario with an empty numba cache
  (``NUMBA_CACHE_DIR``) and an empty ``$HEXFDI_CACHE`` (controller designs), i.e. a fresh
  install: import, numba compile, trim, controller design, then the integration, whose 100
  steps take ~10 ms of it, so this is the time to the first integration step to within that;
- warm start: the same with the caches the last cold run filled.

The base commit is checked out into a temporary git worktree (removed at the end). Its numba
cache is a fresh folder too (numba keys its index by the source path, so a new checkout always
compiles), hence every cold run costs one full compile per side: ~2 min of CPU each on this
machine; ``--no-cold`` skips them and measures warm start with each checkout's own numba cache
(~/.cache/hexfdi/numba/<key>) after one untimed run per side (a compile for the new base
worktree).

``--compile-profile``: one cold compile in this checkout with numba's compile events recorded:
per kernel and argument types, the compile CPU time inclusive and exclusive of the kernels it
compiled on the way (CPU, not wall: on a shared machine the wall time is mostly waiting), split into what ``pack.pack_model`` (trim, controller design: kernels
called from Python) and ``pack.run_pack`` (``run_loop`` and its callees) compiled.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SIM_SNIPPET = ("import hexfdi\n"
               "from hexfdi.config import compose\n"
               "from hexfdi.sim.simulate import simulate\n"
               "simulate(compose(['sim.duration=0.2']))\n")
CFG_ARGS = ["simulate", "--cfg", "sim.flight.speed=7", "sim.turbulence=light"]

PROFILE_SNIPPET = r'''
import time
T0 = time.perf_counter()
import hexfdi
import json
from numba.core import event
stack, recs, phase = [], [], {"now": "import"}

class Recorder(event.Listener):
    def on_start(self, ev):
        stack.append([ev.data["dispatcher"], ev.data["args"], time.process_time(), 0.0])

    def on_end(self, ev):
        d, args, t, child = stack.pop()
        dt = time.process_time() - t
        if stack:
            stack[-1][3] += dt
        recs.append({"phase": phase["now"], "depth": len(stack),
                     "kernel": f"{d.py_func.__module__}.{d.py_func.__qualname__}",
                     "args": str(args), "inclusive": dt, "exclusive": dt - child})

event.register("numba:compile", Recorder())
from hexfdi.config import compose, sim_params
from hexfdi.sim import pack
walls = {"import": time.perf_counter() - T0}
cpus = {"import": time.process_time()}
sim = sim_params(compose(["sim.duration=0.2"]))
for name, f in (("pack_model", lambda: pack.pack_model(sim, "profile")),
                ("run_pack", lambda: pack.run_pack(mp))):
    phase["now"] = name
    t, c = time.perf_counter(), time.process_time()
    out = f()
    walls[name], cpus[name] = time.perf_counter() - t, time.process_time() - c
    if name == "pack_model":
        mp = out
print(json.dumps({"walls": walls, "cpus": cpus, "compiles": recs}))
'''


def _env(checkout: Path, **extra: str) -> dict:
    env = dict(os.environ, PYTHONPATH=str(checkout), **extra)
    env.pop("PYTHONDONTWRITEBYTECODE", None)  # an install has its .pyc files: time with them
    return env


def timed_process(args: list[str], env: dict, cwd: Path) -> tuple[float, float]:
    """(wall s, CPU s) of one fresh ``python args`` process, spawn to exit."""
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    out = subprocess.run([sys.executable, *args], env=env, cwd=cwd, capture_output=True,
                         text=True)
    wall = time.perf_counter() - t0
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    if out.returncode != 0:
        sys.exit(f"bench_startup: {' '.join(args[:3])} failed in {cwd}:\n{out.stderr[-2000:]}")
    return wall, (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)


class Side:
    """One checkout: its caches (temporary folders) and its measurements."""

    def __init__(self, checkout: Path, tmp: Path, label: str) -> None:
        self.checkout, self.tmp, self.label = checkout, tmp, label
        self.warm_numba = str(tmp / "numba-warm")
        self.warm_cache = str(tmp / "hexfdi-warm")
        self.times: dict[str, list[tuple[float, float]]] = {}

    def run(self, metric: str, args: list[str], **env: str) -> None:
        self.times.setdefault(metric, []).append(
            timed_process(args, _env(self.checkout, **env), self.checkout))

    def fresh(self, name: str) -> str:
        return tempfile.mkdtemp(prefix=f"{name}-", dir=self.tmp)


def measure(sides: list[Side], runs: int, cold_runs: int) -> None:
    cli = ["-m", "hexfdi.cli"]
    for s in sides:  # untimed: fill the compose cache of the warm --cfg runs
        s.run("_", [*cli, *CFG_ARGS], HEXFDI_CACHE=s.warm_cache)
    for _ in range(runs):
        for s in sides:
            s.run("--help", [*cli, "--help"], HEXFDI_CACHE=s.warm_cache)
            s.run("--cfg", [*cli, *CFG_ARGS], HEXFDI_CACHE=s.warm_cache)
            s.run("--cfg, first", [*cli, *CFG_ARGS], HEXFDI_CACHE=s.fresh("hexfdi"))
    for _ in range(cold_runs):
        for s in sides:
            numba_dir, cache_dir = s.fresh("numba"), s.fresh("hexfdi")
            s.run("cold start", ["-c", SIM_SNIPPET], NUMBA_CACHE_DIR=numba_dir,
                  HEXFDI_CACHE=cache_dir)
            s.warm_numba, s.warm_cache = numba_dir, cache_dir  # warm start reuses the last
    numba = {s.label: {"NUMBA_CACHE_DIR": s.warm_numba} if cold_runs else {} for s in sides}
    if not cold_runs:
        for s in sides:  # untimed: compile into (or load from) the checkout's own numba cache
            s.run("_", ["-c", SIM_SNIPPET], HEXFDI_CACHE=s.warm_cache)
    for _ in range(runs):
        for s in sides:
            s.run("warm start", ["-c", SIM_SNIPPET], HEXFDI_CACHE=s.warm_cache,
                  **numba[s.label])


def report(sides: list[Side], runs: int, cold_runs: int) -> None:
    this, base = sides[1], sides[0]
    print(f"start-up, wall s from spawn to exit (CPU s of the process), median of {runs} "
          f"alternating fresh processes ({cold_runs} for cold start):")
    print(f"  {'':14s} {base.label:>22s} {this.label:>22s}   ratio base/this (wall)")
    for metric in ("--help", "--cfg", "--cfg, first", "cold start", "warm start"):
        if metric not in this.times:
            continue
        med = {}
        for s in sides:
            walls = [w for w, _ in s.times[metric]]
            cpus = [c for _, c in s.times[metric]]
            med[s.label] = (statistics.median(walls), statistics.median(cpus))
        cells = [f"{med[s.label][0]:8.2f} ({med[s.label][1]:6.2f} CPU)" for s in sides]
        ratio = med[base.label][0] / med[this.label][0]
        print(f"  {metric:14s} {cells[0]:>22s} {cells[1]:>22s}   {ratio:5.2f}")
    print("  (> 1: this checkout is faster; runs:", json.dumps(
        {s.label: {k: [round(w, 2) for w, _ in v] for k, v in s.times.items() if k != "_"}
         for s in sides}), ")")


def compile_profile() -> None:
    with tempfile.TemporaryDirectory(prefix="hexfdi-compile-") as tmp:
        env = _env(ROOT, NUMBA_CACHE_DIR=str(Path(tmp) / "numba"),
                   HEXFDI_CACHE=str(Path(tmp) / "hexfdi"))
        t0 = time.perf_counter()
        out = subprocess.run([sys.executable, "-c", PROFILE_SNIPPET], env=env, cwd=ROOT,
                             capture_output=True, text=True)
        wall = time.perf_counter() - t0
    if out.returncode != 0:
        sys.exit(f"bench_startup: the compile profile failed:\n{out.stderr[-2000:]}")
    data = json.loads(out.stdout.strip().splitlines()[-1])
    recs, walls, cpus = data["compiles"], data["walls"], data["cpus"]
    print(f"cold compile profile, this checkout: {wall:.1f} s wall in all; "
          + ", ".join(f"{k} {walls[k]:.1f} s wall ({cpus[k]:.1f} s CPU)" for k in walls)
          + "\ncompile times below are CPU seconds of the compiling process")
    for ph in ("pack_model", "run_pack"):
        mine = [r for r in recs if r["phase"] == ph]
        own = [r for r in mine if r["kernel"].startswith("hexfdi.")]
        print(f"\n{ph}: {len(mine)} compiles ({len(own)} of hexfdi kernels), "
              f"{sum(r['exclusive'] for r in mine):.1f} s compiling")
        by: dict[str, list[dict]] = {}
        for r in own:
            by.setdefault(r["kernel"], []).append(r)
        rows = sorted(by.items(), key=lambda kv: -sum(r["exclusive"] for r in kv[1]))
        print(f"  {'exclusive':>11s} {'inclusive':>11s} {'n':>3s} {'sigs':>4s}  kernel "
              "(exclusive: summed over its n compiles; inclusive: the largest one)")
        for name, rs in rows[:25]:
            print(f"  {sum(r['exclusive'] for r in rs):11.2f} "
                  f"{max(r['inclusive'] for r in rs):11.2f} {len(rs):3d} "
                  f"{len({r['args'] for r in rs}):4d}  {name}")
        rest = [r for r in mine if not r["kernel"].startswith("hexfdi.")]
        print(f"  {sum(r['exclusive'] for r in rest):11.2f} {'':11s} {len(rest):3d}       "
              "numba's own overloads (np.empty, np.zeros, min, max, ...)")
    multi = {}
    for r in recs:
        multi.setdefault(r["kernel"], set()).add(r["args"])
    print("\nkernels compiled for more than one argument-type signature:")
    for name, sigs in sorted(multi.items()):
        if len(sigs) > 1 and name.startswith("hexfdi."):
            print(f"  {name}: {len(sigs)}")
            for sig in sorted(sigs):
                lits = [a for a in sig.split(", ") if "Literal" in a or "readonly" in a]
                print(f"    {'; '.join(lits) or sig[:160]}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--base", default="HEAD~1", help="git revision to compare with")
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--cold-runs", type=int, default=1, help="cold starts per side")
    ap.add_argument("--no-cold", action="store_true", help="no cold start (no full compiles)")
    ap.add_argument("--compile-profile", action="store_true",
                    help="profile one cold compile of this checkout instead")
    args = ap.parse_args()
    if args.compile_profile:
        compile_profile()
        return
    cold_runs = 0 if args.no_cold else args.cold_runs
    rev = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", args.base],
                         capture_output=True, text=True, check=True).stdout.strip()
    with tempfile.TemporaryDirectory(prefix="hexfdi-startup-") as tmp:
        base = Path(tmp) / "base"
        subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", "-q", str(base),
                        rev], check=True)
        try:
            sides = []
            for checkout, label in ((base, f"base {rev}"), (ROOT, "this checkout")):
                d = Path(tmp) / f"caches-{label.split()[0]}"
                d.mkdir()
                sides.append(Side(checkout, d, label))
            measure(sides, args.runs, cold_runs)
        finally:
            subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(base)],
                           check=True)
    report(sides, args.runs, cold_runs)


if __name__ == "__main__":
    main()

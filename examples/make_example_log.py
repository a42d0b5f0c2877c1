"""Make the example flight log ``examples/px4_boom_strain.ulg`` and its 10 Hz twin.

Run from the repository root (about 10 min on one core: two simulations)::

    python examples/make_example_log.py

One scenario (rotor 1 loses 60 % from t = 5 s, 6 m/s, 3 kg, severe turbulence, 15 s, seed 2024)
is simulated twice with the same seed: at the model rate (``sim.sensors.fs=10``, the study's
record, written as ``examples/reference_10hz.csv``) and at 100 Hz (``sim.sensors.fs=100``). The
100 Hz strains are then written the way a PX4 autopilot logs a custom uORB topic:

- topic ``boom_strain``, one float32 field per gauge ``sg1`` … ``sg6`` in microstrain;
- ``timestamp`` in integer µs since boot (boot 187.3 s before the first sample);
- scheduling jitter: each sample's timestamp moves by N(0, 1 ms) clipped to ±3 ms (a 100 Hz
  driver loop on a busy flight computer), the strain value stays that of the nominal instant
  (simplification: the strains change by 0.07 µε per ms in the median, 0.8 µε at most, against
  a gauge noise of 0.5 µε), and the log is sorted by timestamp as a logger writes it;
- a ULog file (hexfdi.stages.readers.write_ulog, read back with pyulog).

The simulations run in ``results/examples/`` (outputs never escape results/); only the two
small files land in ``examples/``. ``examples/model.json`` is the model of a smoke-grid study
(``snakemake -j1 all --config grid=smoke study=monitor-smoke``: results/monitor-smoke/model/),
copied so that the example runs without a study. tests/monitor/test_example_log.py checks that
the ULog log gives the decisions of the 10 Hz record within the resampling tolerance (measured:
141 of 141 labels equal, same detection time, median |Δd̂| 0.002, max |Δp| 0.05).
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "examples"
WORK = ROOT / "results" / "examples"
SCENARIO = ["scenario.id=example-r1-d60", "sim.flight.speed=6.0", "sim.flight.weight=3.0",
            "sim.duration=15.0", "sim.seed=2024", "sim/turbulence=severe", "sim/fault=rotor",
            "sim.fault.rotor=1", "sim.fault.degradation=0.6", "sim.fault.onset=5.0",
            "sim/gust=none",
            # the numerics the committed example was made with (the default before issue 19);
            # a 100 Hz log also needs a step that divides 10 ms
            "sim/numerics=reference"]
CHANNELS = [f"strain_out_{i}" for i in range(1, 7)]
BOOT_US = 187_300_000
JITTER_S, JITTER_MAX_S = 1e-3, 3e-3


def simulate(fs: float) -> pd.DataFrame:
    from hexfdi.io import read_record

    out = WORK / f"example_{fs:g}hz.parquet"
    if not out.exists():
        subprocess.run([sys.executable, "-m", "hexfdi.cli", "simulate", *SCENARIO,
                        f"sim.sensors.fs={fs:g}", f"paths.output={out}"], check=True, cwd=ROOT)
    return read_record(out)[0]


def autopilot_log(df: pd.DataFrame, seed: int = 7) -> tuple[np.ndarray, np.ndarray]:
    """(timestamp µs uint64, strains µε float32 (n, 6)) as the logger writes them."""
    rng = np.random.default_rng(seed)
    t = df["t"].to_numpy(np.float64)
    jitter = np.clip(rng.normal(0.0, JITTER_S, t.size), -JITTER_MAX_S, JITTER_MAX_S)
    t_us = np.rint((t + jitter) * 1e6).astype(np.int64) + BOOT_US
    order = np.argsort(t_us, kind="stable")
    X = (df[CHANNELS].to_numpy(np.float64) * 1e6).astype(np.float32)
    return t_us[order].astype(np.uint64), X[order]


def main() -> int:
    from hexfdi.stages.readers import write_ulog

    ref = simulate(10.0)
    ref[["t", *CHANNELS]].to_csv(OUT / "reference_10hz.csv", index=False, float_format="%.9g")
    t_us, X = autopilot_log(simulate(100.0))
    write_ulog(OUT / "px4_boom_strain.ulg", "boom_strain", t_us,
               {f"sg{i + 1}": ("float", X[:, i]) for i in range(6)}, start_us=BOOT_US - 1000)
    for p in ("reference_10hz.csv", "px4_boom_strain.ulg"):
        print(f"{OUT / p}: {(OUT / p).stat().st_size / 1e3:.0f} kB")
    return 0


if __name__ == "__main__":
    sys.exit(main())

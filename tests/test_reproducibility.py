"""Records are bit-identical whether the numba kernels were just compiled or loaded from the
cache, and whatever vector width the compiling CPU offers (issue 18 "Reproducibility")."""

import json
import os
import platform
import subprocess
import sys

import numpy as np
import pytest

# a short scenario through every kernel that feeds a record: turbulence, a fault, booms two-way
SCENARIO = ["sim.duration=1.5", "sim/turbulence=severe", "sim/fault=rotor", "sim.fault.onset=0.5"]
SNIPPET = """
import json, sys
import numpy as np
from hexfdi.config import compose
from hexfdi.sim import loop
from hexfdi.sim.simulate import simulate
df = simulate(compose(json.loads(sys.argv[1])), "repro")
np.savez(sys.argv[2], **{c: df[c].to_numpy() for c in df.columns})
st = loop.run_loop.stats
print(json.dumps({"hits": sum(st.cache_hits.values()), "misses": sum(st.cache_misses.values())}))
"""


def _simulate(tmp_path, name, numba_dir, **env_extra):
    """Run SCENARIO in a fresh interpreter; (record columns, run_loop cache hits/misses and
    whether the compile progress line was printed)."""
    env = {k: v for k, v in os.environ.items() if not k.startswith("NUMBA_")}
    env.update(NUMBA_CACHE_DIR=str(numba_dir), HEXFDI_CACHE=str(tmp_path / "design"), **env_extra)
    out = tmp_path / f"{name}.npz"
    proc = subprocess.run([sys.executable, "-c", SNIPPET, json.dumps(SCENARIO), str(out)],
                          env=env, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr[-2000:]
    with np.load(out) as z:
        cols = {k: z[k] for k in z.files}
    stats = json.loads(proc.stdout.strip().splitlines()[-1])
    stats["progress"] = "hexfdi: compiling the simulator kernels" in proc.stderr
    return cols, stats


def _assert_bit_identical(a, b):
    assert list(a) == list(b)
    for c in a:
        assert a[c].dtype == b[c].dtype, c
        assert a[c].tobytes() == b[c].tobytes(), f"column {c} differs"


def test_a_fresh_compile_and_the_warm_cache_write_bit_identical_records(tmp_path):
    numba_dir = tmp_path / "numba"
    cold, st_cold = _simulate(tmp_path, "cold", numba_dir)
    warm, st_warm = _simulate(tmp_path, "warm", numba_dir)
    # the first run compiled the time loop (and said so on stderr), the second loaded it
    assert st_cold == {"hits": 0, "misses": 1, "progress": True}
    assert st_warm == {"hits": 1, "misses": 0, "progress": False}
    assert len(cold["strain_out_1"]) == 15
    _assert_bit_identical(cold, warm)


@pytest.mark.slow
@pytest.mark.parametrize("target", ["generic", "host"])
def test_kernels_compiled_for_another_target_write_the_records_of_the_default_target(
        tmp_path, target):
    """generic (SSE2 only) and this machine's own CPU with all its features (AVX2 and FMA on the
    x86-64 this was written on) against the package's default target (x86-64-v3 there): without
    fastmath LLVM may not reassociate or fuse, so the vector width cannot change a record — a
    stand-in for CPUs of other vector widths."""
    from llvmlite import binding

    name = binding.get_host_cpu_name() if target == "host" else target
    default, _ = _simulate(tmp_path, "default", tmp_path / "numba-default")
    other, _ = _simulate(tmp_path, target, tmp_path / f"numba-{target}", NUMBA_CPU_NAME=name)
    _assert_bit_identical(default, other)


def test_the_controller_design_cache_key_follows_the_blas_and_numpy_settings(monkeypatch):
    """A design made with other OpenBLAS kernels differs in the last bits (and so would every
    record flown with it), so it must not be loaded from the disk cache."""
    from hexfdi.config import compose, sim_params
    from hexfdi.stages import simulate as stage

    sim = sim_params(compose([]))
    k0 = stage.design_cache_key(sim)
    monkeypatch.setenv("OPENBLAS_CORETYPE", "Haswell")
    assert stage.design_cache_key(sim) != k0



DESIGN_SNIPPET = """
import hashlib
import hexfdi
from hexfdi.config import compose, sim_params
from hexfdi.sim import controller
s = controller.design(sim_params(compose([])))
print(hashlib.sha256(s.K.tobytes() + s.x_trim.tobytes() + s.c_trim.tobytes()).hexdigest())
"""


def test_the_controller_design_is_the_same_whatever_the_blas_thread_count():
    """OpenBLAS with 2 threads gave gains up to 6.8e-13 away from 1 thread's (and 67 µε in
    the records after a rotor loss): the design pins its BLAS threads, so a 1-core CI job, a
    2-core laptop and a Snakemake ``threads: 1`` job fly the same controller."""
    digests = []
    for n in ("1", "2"):
        env = dict(os.environ, OPENBLAS_NUM_THREADS=n, OMP_NUM_THREADS=n)
        proc = subprocess.run([sys.executable, "-c", DESIGN_SNIPPET], env=env,
                              capture_output=True, text=True)
        assert proc.returncode == 0, proc.stderr[-2000:]
        digests.append(proc.stdout.strip().splitlines()[-1])
    assert digests[0] == digests[1]


def test_the_controller_design_cache_key_follows_the_design_blas_thread_count(monkeypatch):
    """Designs cached before the thread count was pinned (2 threads on a 2-core machine) must
    not be loaded as if they were the pinned design."""
    from hexfdi.config import compose, sim_params
    from hexfdi.sim import controller
    from hexfdi.stages import simulate as stage

    sim = sim_params(compose([]))
    k0 = stage.design_cache_key(sim)
    monkeypatch.setattr(controller, "DESIGN_BLAS_THREADS", 2)
    assert stage.design_cache_key(sim) != k0


PIN_SNIPPET = """
import json, sys
if sys.argv[1] == "numpy-first":
    import numpy  # noqa: F401
import hexfdi
import numpy  # noqa: F401, E402 (loads OpenBLAS in the hexfdi-first order too)
from threadpoolctl import threadpool_info
print(json.dumps({"problems": hexfdi.blas_pin_problems(),
                  "arch": [i.get("architecture") for i in threadpool_info()
                           if i.get("internal_api") == "openblas"]}))
"""


def _pin_report(order):
    env = {k: v for k, v in os.environ.items() if k != "OPENBLAS_CORETYPE"}
    proc = subprocess.run([sys.executable, "-c", PIN_SNIPPET, order], env=env,
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr[-2000:]
    return json.loads(proc.stdout.strip().splitlines()[-1])


@pytest.mark.skipif(platform.machine().lower() not in ("x86_64", "amd64"),
                    reason="OPENBLAS_CORETYPE is pinned on x86-64 only")
def test_numpy_imported_before_hexfdi_is_reported_as_an_unpinned_blas():
    first = _pin_report("hexfdi-first")
    assert first["problems"] == [] and set(first["arch"]) == {"Nehalem"}
    late = _pin_report("numpy-first")
    if set(late["arch"]) == {"Nehalem"}:
        pytest.skip("this CPU's own OpenBLAS kernels are the Nehalem ones")
    assert late["problems"] and all("imported before hexfdi" in p for p in late["problems"])

# -------------------------------------------------------------------------------------------
# record keys: the layout fields (hexfdi/sim/layout.py) keep today's configs' hashes and keys
# -------------------------------------------------------------------------------------------

# what main (e00f02d, before the layout fields existed) computed for the default sim section,
# config_hash(compose([]), "sim"); its numerics are sim/numerics=reference since issue 19 made
# sim/numerics=fast the default, and that preset keeps the hash. DEFAULT_SIM_HASH and
# MAIN_R6_D100_KEY are today's default and the store key of scenario test-fault-r6-d100-v4-m2
# in the default Table 1 study (results/default/sim/<id>.parquet -> ../../sims/<key>.parquet).
# A change of a sim default changes both (and re-simulates every store): update them then,
# deliberately.
MAIN_DEFAULT_SIM_HASH = "bc6236b701047769"
DEFAULT_SIM_HASH = "4ccfb951f9017484"  # issue 19: sim/numerics=fast
MAIN_R6_D100_KEY = "aef52aff8bd75f364ef0"  # issue 19 (before it: bcdc7d3f1f0a27ebaff2)
TABLE1_STUDY = ["study=default", "grid=table1", "sim.on_divergence=truncate"]


def _v1_hash(d):
    """The hash rule before the layout fields existed (sha1 of the key-sorted JSON)."""
    import hashlib

    return hashlib.sha1(json.dumps(d, sort_keys=True, default=str).encode()).hexdigest()[:16]


def test_the_hexacopter_layout_fields_leave_the_config_hash_as_it_was_before_them():
    from hexfdi.config import compose, config_hash, to_dict

    ref = ["sim/numerics=reference"]  # the numerics of every default before issue 19
    cfg = compose([*ref, "sim/fault=rotor", "sim.fault.rotor=2"])
    sim = to_dict(cfg)["sim"]
    assert sim["vehicle"]["spin"] == [1.0, -1.0, 1.0, -1.0, 1.0, -1.0]
    old = {**sim, "vehicle": {k: v for k, v in sim["vehicle"].items()
                              if k not in ("rotor_azimuth_offset_deg", "spin")},
           # the later hash-neutral field: the Dryden grid at the integrator step (2 ms)
           "turbulence": {k: v for k, v in sim["turbulence"].items() if k != "noise_dt"}}
    assert sim["turbulence"]["noise_dt"] == sim["integrator"]["dt"] == 0.002
    assert config_hash(cfg, "sim") == _v1_hash(old)
    whole = to_dict(cfg)
    assert config_hash(cfg) == _v1_hash({**whole, "sim": old})
    assert config_hash(compose(ref), "sim") == MAIN_DEFAULT_SIM_HASH
    assert config_hash(compose([]), "sim") == DEFAULT_SIM_HASH


def test_a_layout_other_than_the_hexacopters_enters_the_config_hash():
    from hexfdi.config import compose, config_hash

    base = config_hash(compose([]), "sim")
    mirrored = config_hash(compose(["sim.vehicle.spin=[-1,1,-1,1,-1,1]"]), "sim")
    octo = config_hash(compose(["sim/vehicle=octocopter"]), "sim")
    assert len({base, mirrored, octo}) == 3


def test_the_store_key_of_a_table1_record_is_the_one_main_computes():
    from hexfdi.config import compose, config_hash, normalise_overrides
    from hexfdi.scenarios import expand_grid, record_key

    s = {s.id: s for s in expand_grid(compose(TABLE1_STUDY).grid)}["test-fault-r6-d100-v4-m2"]
    combo = tuple(o for o in normalise_overrides(s.overrides()) if o.startswith("sim/"))
    base = config_hash(compose([*combo, *TABLE1_STUDY]), "sim")  # workflow common.smk
    assert record_key(s, base, TABLE1_STUDY) == MAIN_R6_D100_KEY

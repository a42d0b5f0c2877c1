"""Each simulator kernel is compiled once per argument layout, not once per literal value.

numba specialises a jitted callee on every literal constant its callers pass (``mode=0``,
``jac=False`` …): each distinct literal is one more full compile of the callee and of what it
inlines. ``rotor._rotor_core`` was compiled three times (modes 0, 1, 3) and
``dynamics.vehicle_rhs`` twice (``jac`` a variable and the literal ``False``); the call sites
now pass ``np.int64(mode)`` and ``np.bool_(False)`` (issue 19: cold compile time).

A callee's signatures are only seen when it is compiled in the process (a cached caller loads
with its callees linked in), so the check runs in a fresh interpreter with an empty numba
cache: a full compile (about a minute of CPU), hence ``slow``.
"""

import json
import os
import subprocess
import sys

import pytest

SNIPPET = """
import json
import hexfdi
from numba import types
from numba.core.registry import CPUDispatcher
from hexfdi.sim import jit
jit.warm_up()  # what `hexfdi compile` compiles: trim, design, the time loop and its callees
import importlib, pkgutil
import hexfdi.sim as S
sigs = {}
for m in pkgutil.iter_modules(S.__path__):
    mod = importlib.import_module("hexfdi.sim." + m.name)
    for name, obj in vars(mod).items():
        if isinstance(obj, CPUDispatcher) and obj.__module__ == mod.__name__:
            # up to read-only-ness of the array arguments (a caller passing a global array)
            writable = {tuple(a.copy(readonly=False) if isinstance(a, types.Array) else a
                              for a in s) for s in obj.signatures}
            sigs[mod.__name__ + "." + name] = [len(obj.signatures), len(writable)]
print(json.dumps(sigs))
"""


@pytest.mark.slow
def test_a_cold_compile_compiles_every_kernel_once(tmp_path):
    env = {k: v for k, v in os.environ.items() if not k.startswith("NUMBA_")}
    env.update(NUMBA_CACHE_DIR=str(tmp_path / "numba"), HEXFDI_CACHE=str(tmp_path / "design"))
    proc = subprocess.run([sys.executable, "-c", SNIPPET], env=env, capture_output=True,
                          text=True)
    assert proc.returncode == 0, proc.stderr[-2000:]
    sigs = json.loads(proc.stdout.strip().splitlines()[-1])
    assert sigs["hexfdi.sim.rotor._rotor_core"] == [1, 1]  # it was compiled (modes 0, 1, 3)
    assert sigs["hexfdi.sim.dynamics.vehicle_rhs"] == [1, 1]
    # no kernel twice, except where a caller passes a read-only (global) array (boom's
    # _base_accel: 2 signatures, a small function); a single literal signature is one compile
    assert {k: v for k, v in sigs.items() if v[1] > 1} == {}

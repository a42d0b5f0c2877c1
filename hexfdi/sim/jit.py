"""A progress line on stderr while numba compiles the simulator (the first run after an install
or an edit of a kernel module; later runs load the compiled code from the cache).

    with compile_progress(model.run_loop):
        ...  # whatever triggers the compile

Warm means: the kernel is already compiled in this process, or numba's cache index for it
exists in ``NUMBA_CACHE_DIR`` (keyed by the kernel sources, hexfdi/__init__.py, so an index
there belongs to these sources). Nothing is printed then. Cold: one line up front, one every
``every`` seconds while it compiles (numba compiles in Python, so a thread gets the GIL to
print), and the time it took.

``hexfdi compile`` (:func:`run`) does that compile up front, so that it can be part of the
install (README) and the first simulation starts integrating at once: it simulates 0.2 s of the
configured scenario (default: the reference hexacopter, severe turbulence) in this process,
which compiles, or loads from the cache, every kernel the simulator calls (those the trim and
the controller design call from Python, and ``model.run_loop`` with its callees) and puts the
controller schedule into its design cache. Nothing else is written.
"""

from __future__ import annotations

import contextlib
import os
import sys
import threading
import time
from collections.abc import Iterator


def cache_is_warm(dispatcher) -> bool:
    """True when ``dispatcher`` (an ``@njit(cache=True)`` function) needs no compile: it has an
    overload in this process or an index file in the numba cache. Reads numba internals
    (``_cache._cache_file._index_path``); if they are absent it answers True (no message)."""
    if dispatcher.overloads:
        return True
    try:
        index = dispatcher._cache._cache_file._index_path
    except AttributeError:
        return True
    return os.path.exists(index)


@contextlib.contextmanager
def compile_progress(dispatcher, what: str = "the simulator kernels", every: float = 15.0,
                     stream=None) -> Iterator[None]:
    """Print progress lines to ``stream`` (stderr) while the body compiles ``dispatcher``."""
    if cache_is_warm(dispatcher):
        yield
        return
    out = stream if stream is not None else sys.stderr
    t0 = time.perf_counter()
    print(f"hexfdi: compiling {what} with numba (once per install or kernel edit; cached in "
          f"{os.environ.get('NUMBA_CACHE_DIR', 'the numba cache')}) ...", file=out, flush=True)
    stop = threading.Event()

    def tick() -> None:
        while not stop.wait(every):
            print(f"hexfdi: still compiling ({time.perf_counter() - t0:.0f} s)", file=out,
                  flush=True)

    th = threading.Thread(target=tick, daemon=True)
    th.start()
    try:
        yield
    finally:
        stop.set()
        th.join()
        print(f"hexfdi: compiled in {time.perf_counter() - t0:.0f} s", file=out, flush=True)


def warm_up(cfg=None) -> float:
    """Compile or load every simulator kernel by simulating 0.2 s of ``cfg`` (a composed config;
    None: the default scenario with severe turbulence); returns the wall seconds it took. The
    kernels' types do not depend on the scenario's values, so one scenario compiles them all."""
    from hexfdi.config import compose, sim_params
    from hexfdi.sim.simulate import simulate_detailed

    t0 = time.perf_counter()
    sim = sim_params(cfg if cfg is not None else compose(["sim/turbulence=severe"]))
    sim.duration = 0.2  # two samples at the default 10 Hz; the record is discarded
    simulate_detailed(sim, scenario_id="compile")
    return time.perf_counter() - t0


def run(cfg) -> int:
    """The ``hexfdi compile`` stage: :func:`warm_up` for the composed ``cfg``, one line after."""
    seconds = warm_up(cfg)
    print(f"hexfdi compile: the simulator kernels are ready ({seconds:.1f} s; cache "
          f"{os.environ.get('NUMBA_CACHE_DIR', 'numba default')})", file=sys.stderr, flush=True)
    return 0

"""hexfdi: online rotor fault diagnosis of multicopters from boom strain signals.

simulate → dataset → features → train → monitor → report; see docs/architecture.md.

Importing the package fixes how numba compiles the simulator, before numba is imported anywhere
(numba reads these variables when it loads and again before each compile); a variable the user
has set wins:

- ``NUMBA_CPU_NAME``: a named portable target instead of the host CPU, ``x86-64-v3`` (AVX2, FMA:
  Intel since 2013, AMD since 2015) where /proc/cpuinfo lists all its features, else ``generic``
  (the architecture's baseline, SSE2 on x86-64), with ``NUMBA_CPU_FEATURES`` empty (only what
  the name implies). The kernels use no ``fastmath``, so LLVM may neither reassociate nor
  contract and the vector width cannot change a result: records of 3 scenarios were
  bit-identical compiled for generic, x86-64-v3 and the host (znver3 with all its features),
  tests/test_reproducibility.py. x86-64-v3 is for speed only: the 6-rotor kernel took 11.8 µs
  against 18.3 µs compiled for generic (bench figures, same machine and load).
- ``NUMBA_DISABLE_INTEL_SVML=1``: numba would otherwise swap math functions for Intel's
  short-vector library whenever ``icc_rt`` happens to be installed, a different rounding.
- on x86-64, ``OPENBLAS_CORETYPE=Nehalem`` and ``NPY_DISABLE_CPU_FEATURES=X86_V4 AVX512_ICL
  AVX512_SPR``: OpenBLAS (numpy's and scipy's, used by the packing, the trim and the controller
  design) otherwise picks its kernels by the CPU, and records moved by up to 7e-17 strain between
  its Haswell, Nehalem and Katmai kernels on one machine; Nehalem kernels run on every CPU numpy's
  x86-64-v2 baseline does. numpy's AVX-512 loops (its own exp/log/trig among them) are off as
  a precaution, not a measurement (this machine has none); switching numpy's AVX2 loops off as
  well left the records bit-identical.
  These two act only if numpy is not imported yet (the CLI, the workflow's jobs and the tests'
  conftest import hexfdi first); ``blas_pin_problems`` tells afterwards whether they took, and
  a simulation warns when they did not.
- ``NUMBA_CACHE_DIR`` keyed by the sources of the modules that hold compiled kernels and by the
  target settings above (see ``_numba_cache_dir``).
"""

import hashlib
import os
import platform
from pathlib import Path

__version__ = "0.1.0"

# the CPU features of LLVM's x86-64-v3 level as /proc/cpuinfo names them (lzcnt is "abm")
X86_64_V3_FLAGS = frozenset({"avx", "avx2", "bmi1", "bmi2", "f16c", "fma", "abm", "movbe",
                             "xsave"})


def portable_cpu_name(cpuinfo: str | None = None) -> str:
    """``x86-64-v3`` if the CPU (``cpuinfo``: the text of /proc/cpuinfo, read if None) is an
    x86-64 with every ``X86_64_V3_FLAGS`` feature, else ``generic`` (also off Linux)."""
    if cpuinfo is None:
        if platform.machine().lower() not in ("x86_64", "amd64"):
            return "generic"
        try:
            cpuinfo = Path("/proc/cpuinfo").read_text(encoding="utf-8", errors="replace")
        except OSError:
            return "generic"
    for line in cpuinfo.splitlines():
        if line.startswith("flags"):
            return "x86-64-v3" if X86_64_V3_FLAGS <= set(line.split(":", 1)[-1].split()) \
                else "generic"
    return "generic"


# numba settings the compiled code depends on; their values go into the cache folder's key.
# NUMBA_CPU_FEATURES empty: the features are those the CPU name implies (numba would otherwise
# add every feature of the host, AVX-512 included, and the target would not be portable)
NUMBA_TARGET_DEFAULTS = {"NUMBA_DISABLE_INTEL_SVML": "1"}
if "NUMBA_CPU_NAME" not in os.environ:  # a user's target comes with the user's features
    NUMBA_TARGET_DEFAULTS.update(NUMBA_CPU_NAME=portable_cpu_name(), NUMBA_CPU_FEATURES="")
_KEY_VARS = ("NUMBA_CPU_NAME", "NUMBA_CPU_FEATURES", "NUMBA_DISABLE_INTEL_SVML", "NUMBA_OPT",
             "NUMBA_FASTMATH", "NUMBA_BOUNDSCHECK")


def compiled_sources() -> list[Path]:
    """The hexfdi modules that hold numba kernels (every ``*.py`` that imports numba), sorted.

    numba's ``cache=True`` checks only the timestamp of the file that holds a jitted function,
    not of the kernels it calls in other modules (an edit of ``rotor.py`` would leave the cached
    ``model.run_loop`` stale), so the cache folder is keyed by all of these files together. Only
    these: kernels call kernels, never plain Python, so editing report or monitor code does not
    force the 2–3 min recompile.
    """
    root = Path(__file__).resolve().parent
    out = []
    for p in sorted(root.rglob("*.py")):
        text = p.read_text(encoding="utf-8")
        if "\nimport numba" in text or "\nfrom numba " in text:
            out.append(p)
    return out


def _numba_cache_dir() -> str:
    """$XDG_CACHE_HOME/hexfdi/numba/<key>: the key hashes ``compiled_sources()`` (relative path
    and bytes) and the values of the numba target variables (``_KEY_VARS``)."""
    root = Path(__file__).resolve().parent
    h = hashlib.sha1()
    for p in compiled_sources():
        h.update(p.relative_to(root).as_posix().encode())
        h.update(p.read_bytes())
    for var in _KEY_VARS:
        h.update(f"{var}={os.environ.get(var, '')};".encode())
    base = Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "hexfdi" / "numba"
    return str(base / h.hexdigest()[:16])


# x86-64 only: the names mean nothing to the libraries on other architectures
X86_64_DEFAULTS = {"OPENBLAS_CORETYPE": "Nehalem",
                   "NPY_DISABLE_CPU_FEATURES": "X86_V4 AVX512_ICL AVX512_SPR"}

for _var, _value in NUMBA_TARGET_DEFAULTS.items():
    os.environ.setdefault(_var, _value)
if platform.machine().lower() in ("x86_64", "amd64"):
    for _var, _value in X86_64_DEFAULTS.items():
        os.environ.setdefault(_var, _value)
# after the target variables: they are part of the key
os.environ.setdefault("NUMBA_CACHE_DIR", _numba_cache_dir())


def blas_pin_problems() -> list[str]:
    """The loaded OpenBLAS libraries that do not run the kernels ``OPENBLAS_CORETYPE`` names,
    one line each; empty when the pin took (or nothing is pinned).

    OpenBLAS reads the variable once, when numpy or scipy loads it: a script that imports numpy
    before hexfdi gets the host's kernels, and after a rotor loss its records differed from the
    pinned ones by up to 2.4 rad/s of rotor speed (README, "Reproducibility")."""
    want = os.environ.get("OPENBLAS_CORETYPE", "")
    if not want:
        return []
    from threadpoolctl import threadpool_info

    return [f"{Path(i.get('filepath', '?')).name} runs its {i.get('architecture')} kernels, "
            f"not OPENBLAS_CORETYPE={want} (numpy was imported before hexfdi)"
            for i in threadpool_info() if i.get("internal_api") == "openblas"
            and str(i.get("architecture", "")).lower() != want.lower()]

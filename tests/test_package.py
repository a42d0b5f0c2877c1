"""Package-level behaviour: numba compiles for a portable target, its cache follows the sources
of the compiled modules and the target settings."""

import os
import shutil
import subprocess
import sys
from pathlib import Path

import hexfdi

PKG = Path(hexfdi.__file__).resolve().parent


def _python(code: str, env: dict, cwd=None) -> list[str]:
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env,
                          check=True, cwd=cwd).stdout.split()


def _clean_env(**extra) -> dict:
    env = {k: v for k, v in os.environ.items() if not k.startswith("NUMBA_")}
    env.update(extra)
    return env


def test_numba_cache_is_keyed_by_the_sources(tmp_path):
    out = _python("import hexfdi, numba, os; "
                  "print(os.environ['NUMBA_CACHE_DIR']); print(numba.config.CACHE_DIR)",
                  _clean_env(XDG_CACHE_HOME=str(tmp_path)))
    assert out[0] == out[1]
    assert out[0].startswith(str(tmp_path / "hexfdi" / "numba"))


def test_a_users_numba_cache_dir_wins(tmp_path):
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "mine"))
    out = _python("import hexfdi, numba; print(numba.config.CACHE_DIR)", env)
    assert out == [str(tmp_path / "mine")]


def test_the_package_makes_numba_compile_for_a_named_portable_target_without_svml():
    # what the code generator actually targets: (triple, cpu name, features)
    out = _python("import hexfdi, numba; from numba.core.registry import cpu_target; "
                  "t = cpu_target.target_context.codegen().magic_tuple(); "
                  "print(t[1], repr(t[2]), numba.config.DISABLE_INTEL_SVML)", _clean_env())
    assert out[0] == hexfdi.portable_cpu_name() in ("generic", "x86-64-v3")
    assert out[1:] == ["''", "1"]  # the features the name implies, not the host's


def test_x86_64_v3_is_chosen_only_when_the_cpu_has_all_its_features():
    v3 = "processor : 0\nflags : fpu sse2 avx avx2 bmi1 bmi2 f16c fma abm movbe xsave\n"
    assert hexfdi.portable_cpu_name(v3) == "x86-64-v3"
    assert hexfdi.portable_cpu_name(v3.replace(" avx2", "")) == "generic"
    assert hexfdi.portable_cpu_name("processor : 0\n") == "generic"


def test_a_users_numba_target_wins():
    out = _python("import hexfdi, numba; from numba.core.registry import cpu_target; "
                  "print(cpu_target.target_context.codegen().magic_tuple()[1], "
                  "numba.config.DISABLE_INTEL_SVML)",
                  _clean_env(NUMBA_CPU_NAME="haswell", NUMBA_DISABLE_INTEL_SVML="0"))
    assert out == ["haswell", "0"]


def test_the_compiled_sources_are_the_modules_with_numba_kernels():
    names = {p.relative_to(PKG).as_posix() for p in hexfdi.compiled_sources()}
    assert {"sim/loop.py", "sim/rotor.py", "sim/inflow.py", "monitor/batch.py"} <= names
    assert not names & {"cli.py", "config.py", "stages/report.py", "report/analysis.py",
                        "sim/simulate.py"}
    for p in hexfdi.compiled_sources():
        assert "numba" in p.read_text()


def test_the_cache_key_changes_with_a_kernel_source_or_the_target_but_not_with_report_code(
        tmp_path):
    shutil.copytree(PKG, tmp_path / "hexfdi", ignore=shutil.ignore_patterns("__pycache__"))
    code = "import hexfdi, os; print(os.path.basename(os.environ['NUMBA_CACHE_DIR']))"
    env = _clean_env(PYTHONPATH=str(tmp_path))

    def key(**extra):
        return _python(code, dict(env, **extra), cwd=tmp_path)[0]

    k0 = key()
    with open(tmp_path / "hexfdi" / "report" / "stage.py", "a") as f:
        f.write("\n# an edit of report code\n")
    assert key() == k0
    assert key(NUMBA_CPU_NAME="haswell") != k0
    assert key(NUMBA_OPT="1") != k0
    with open(tmp_path / "hexfdi" / "sim" / "rotor.py", "a") as f:
        f.write("\n# an edit of a kernel module\n")
    assert key() != k0


def test_help_and_cfg_load_neither_numba_nor_pandas_nor_torch():
    code = ("import contextlib, io, sys\n"
            "from hexfdi import cli\n"
            "with contextlib.redirect_stdout(io.StringIO()):\n"
            "    try:\n"
            "        cli.main(['--help'])\n"
            "    except SystemExit:\n"
            "        pass\n"
            "    assert cli.main(['simulate', '--cfg']) == 0\n"
            "    assert cli.main(['monitor', '--cfg']) == 0\n"
            "print(sorted(m for m in ('numba', 'pandas', 'torch', 'scipy', 'numpy')"
            " if m in sys.modules))")
    assert _python(code, _clean_env()) == ["[]"]

"""The `hexfdi` console script: help texts, config printing and clear errors."""

from __future__ import annotations

import subprocess
import sys

import pytest

from hexfdi.cli import STAGES, _stage_overrides, available_stages, main


def _run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "hexfdi.cli", *args], capture_output=True,
                          text=True, timeout=120)


def test_help_lists_the_stages_that_exist():
    r = _run("--help")
    assert r.returncode == 0
    for name in available_stages():
        assert name in r.stdout


@pytest.mark.parametrize("stage", sorted(STAGES))
def test_each_subcommand_has_help(stage, capsys):
    if stage not in available_stages():
        pytest.skip(f"stage {stage} has not landed yet")
    with pytest.raises(SystemExit) as e:
        main([stage, "--help"])
    assert e.value.code == 0
    assert "overrides" in capsys.readouterr().out


def test_cfg_flag_prints_the_composed_config(capsys):
    stage = next(iter(available_stages()), None)
    if stage is None:
        pytest.skip("no stage yet")
    assert main([stage, "--cfg", "sim.gust=one_minus_cosine", "sim.gust.magnitude=10"]) == 0
    assert "magnitude: 10.0" in capsys.readouterr().out


def test_bad_value_is_one_line_error_with_exit_code_2():
    stage = next(iter(available_stages()), None)
    if stage is None:
        pytest.skip("no stage yet")
    r = _run(stage, "sim.fault.rotor=7", "sim.fault=rotor")
    assert r.returncode == 2
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1, r.stderr
    assert "sim.fault.rotor" in lines[0] and "7" in lines[0] and "[1, 6]" in lines[0]
    assert "Traceback" not in r.stderr


def test_monitor_short_forms_map_to_monitor_keys():
    out = _stage_overrides("monitor", ["input=a.parquet", "model=m.json", "output=o.parquet",
                                       "model=default", "sim.seed=1"])
    assert out == ["monitor.input=a.parquet", "monitor.model=m.json", "monitor.output=o.parquet",
                   "model=default", "sim.seed=1"]


def test_lost_vehicle_is_one_line_error_with_exit_code_3_and_no_file(tmp_path):
    """Rotor 1 lost at 4 kg with 6 % speed margin: the vehicle sinks (tests/sim/test_simulate.py);
    the default sim.on_divergence=error reports it in one line and writes nothing."""
    out = tmp_path / "lost.parquet"
    r = _run("simulate", "sim.duration=6", "sim.flight.weight=4", "sim.flight.speed=4",
             "sim/fault=rotor", "sim.fault.rotor=1", "sim.fault.degradation=1",
             "sim.rotor.omega_max=680", f"paths.results={tmp_path}", f"paths.output={out}")
    assert r.returncode == 3
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and "lost control at t = " in lines[0], r.stderr
    assert not out.exists() and not list(tmp_path.iterdir())


# --------------------------------------------------------------------------------------------
# composition speed: the cached base tree and the plain-override path (hexfdi/config/composition.py)
# --------------------------------------------------------------------------------------------

COMPOSE_CASES = [
    [],
    ["sim.flight.speed=8", "sim.flight.weight=4", "sim.duration=20", "sim.turbulence=severe",
     "sim.fault=rotor", "sim.fault.rotor=2", "sim.fault.degradation=0.3",
     "paths.output=results/r2_d30.parquet"],
    ["sim.gust=one_minus_cosine", "sim.gust.magnitude=10", "sim.gust.direction=[0,0.5,1e0]"],
    ["grid=table1", "study=x.y-z"],
    ["sim/controller=pid", "+sim.flight.speed_final=3"],  # '+': Hydra's parser
    ["sim.turbulence=light", "sim.turbulence=severe"],  # a group twice: the last one wins
    ["sim/fault=rotor", "sim.fault.rotor=2", "sim/turbulence=severe", "sim/fault=none",
     "sim/turbulence=light"],
    ["sim.flight.speed=8", "sim.flight.speed=.5"],
    ["sim.flight.speed_final=null", "sim.rotor.inflow_vt_axisymmetric=True",
     "sim.turbulence.scale_length_override=1e1", "sim.flight.speed=+3.", "paths.results=/tmp/x"],
    ["sim.sensors.anti_alias=none", "study=nanny"],
]


@pytest.fixture
def fresh_compose_cache(tmp_path, monkeypatch):
    from hexfdi.config import composition as config  # the module that composes

    monkeypatch.setenv("HEXFDI_CACHE", str(tmp_path / "cache"))
    monkeypatch.setattr(config, "_BASES", {})
    return tmp_path / "cache" / "compose"


def _yaml_or_error(f):
    from omegaconf import OmegaConf

    from hexfdi.config import ConfigError

    try:
        return OmegaConf.to_yaml(f())
    except ConfigError as e:
        return f"ConfigError: {e}"


@pytest.mark.parametrize("overrides", COMPOSE_CASES)
def test_compose_gives_the_tree_of_one_whole_hydra_compose(overrides, fresh_compose_cache):
    from hexfdi.config import composition as config  # the module that composes

    def whole():
        from hydra.errors import HydraException
        from omegaconf.errors import OmegaConfBaseException

        try:
            cfg = config._hydra_compose(config.normalise_overrides(overrides))
        except (HydraException, OmegaConfBaseException) as e:
            raise config.ConfigError(config._one_line(e)) from None
        return config.finish_config(cfg)

    expected = _yaml_or_error(whole)
    assert _yaml_or_error(lambda: config.compose(overrides)) == expected  # composed, stored
    config._BASES.clear()
    assert _yaml_or_error(lambda: config.compose(overrides)) == expected  # from the disk cache


@pytest.mark.parametrize("overrides", [["sim.flight.speed=abc"], ["sim.flight.sped=3"],
                                       ["sim.seed=1.5"], ["~sim.flight.speed_final"],
                                       ["sim/turbulence=gale"]])
def test_a_bad_override_gets_hydras_message(overrides, fresh_compose_cache):
    from hydra.errors import HydraException
    from omegaconf.errors import OmegaConfBaseException

    from hexfdi.config import composition as config  # the module that composes

    try:
        config._hydra_compose(config.normalise_overrides(overrides))
        pytest.fail("Hydra accepted it")
    except (HydraException, OmegaConfBaseException) as e:
        expected = config._one_line(e)
    with pytest.raises(config.ConfigError) as e:
        config.compose(overrides)
    assert str(e.value) == expected


@pytest.mark.parametrize("text", ["0", "-3", "+12", "1.", ".5", "+3.", "-0.25", "1e3", "2.5E-3",
                                  "true", "False", "NULL", "none", "light", "a-1", "x.y-z",
                                  "results/r2_d30.parquet", "/tmp/x-1.parquet", "a.5", "e5",
                                  "_x", "[0,0,1]", "[0,0.5,1e0]", "[-1,2]",
                                  # not plain: left to Hydra's parser
                                  "1_000", "007", "nan", "-inf", "Info", "a b", "'q'", "${x}",
                                  "[a,b]", "[]", "{a:1}", "1,2", "a\\,b", "abc]"])
def test_plain_values_read_as_hydras_parser_reads_them(text):
    from hydra.core.override_parser.overrides_parser import OverridesParser

    from hexfdi.config.composition import _NOT_PLAIN, _plain_value

    value = _plain_value(text)
    if value is _NOT_PLAIN:
        return
    hydra_value = OverridesParser.create().parse_override(f"k={text}").value()
    assert value == hydra_value and type(value) is type(hydra_value)
    if isinstance(value, list):
        assert [type(x) for x in value] == [type(x) for x in hydra_value]


def test_non_plain_values_are_left_to_hydra():
    from hexfdi.config.composition import _NOT_PLAIN, _plain_value

    for text in ("1_000", "007", "nan", "-inf", "Info", "a b", "'q'", "${x}", "[a,b]", "{a:1}"):
        assert _plain_value(text) is _NOT_PLAIN, text


def test_an_unreadable_compose_cache_file_is_composed_anew(fresh_compose_cache):
    from hexfdi.config import composition as config  # the module that composes

    expected = _yaml_or_error(lambda: config.compose(["sim.flight.speed=7"]))
    (pkl,) = fresh_compose_cache.glob("*.pkl")
    pkl.write_bytes(b"not a pickle")
    config._BASES.clear()
    assert _yaml_or_error(lambda: config.compose(["sim.flight.speed=7"])) == expected
    assert pkl.read_bytes() != b"not a pickle"


def test_the_compose_cache_key_changes_with_a_conf_file_and_the_selections(tmp_path, monkeypatch):
    import shutil

    from hexfdi.config import composition as config  # the module that composes

    conf = tmp_path / "conf"
    shutil.copytree(config.CONF_DIR, conf)
    monkeypatch.setattr(config, "CONF_DIR", conf)
    k0 = config._compose_key(())
    assert config._compose_key(()) == k0
    assert config._compose_key(("sim/turbulence=light",)) != k0
    with open(conf / "sim" / "turbulence" / "light.yaml", "a") as f:
        f.write("\n# an edit\n")
    assert config._compose_key(()) != k0


def test_cfg_with_a_cached_base_imports_no_hydra_numba_pandas_or_torch(tmp_path):
    import json
    import os

    code = ("import contextlib, io, sys\n"
            "from hexfdi import cli\n"
            "with contextlib.redirect_stdout(io.StringIO()):\n"
            "    assert cli.main(['simulate', '--cfg', 'sim.flight.speed=7',"
            " 'sim.turbulence=light', 'paths.output=results/a.parquet']) == 0\n"
            "import json; print(json.dumps(sorted({m.split('.')[0] for m in sys.modules}"
            " & {'hydra', 'numba', 'pandas', 'torch', 'mlflow', 'numpy'})))")
    env = dict(os.environ, HEXFDI_CACHE=str(tmp_path))
    first, second = (subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                                    text=True, timeout=120, check=True) for _ in range(2))
    assert json.loads(first.stdout) == ["hydra"]  # the first composes the base with Hydra
    assert json.loads(second.stdout) == []


def test_compile_stage_readies_the_kernels_and_writes_nothing(tmp_path):
    """``hexfdi compile`` (the install's warm-up, hexfdi/sim/jit.py) simulates without output;
    with this checkout's numba cache warm it only loads the kernels."""
    import os

    env = dict(os.environ, HEXFDI_CACHE=str(tmp_path / "cache"))
    r = subprocess.run([sys.executable, "-m", "hexfdi.cli", "compile"], capture_output=True,
                       text=True, timeout=600, cwd=tmp_path, env=env)
    assert r.returncode == 0, r.stderr
    assert "hexfdi compile: the simulator kernels are ready" in r.stderr.splitlines()[-1]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cache"]  # no record, no results/

"""Issue 18, bad inputs: unsafe names, outputs outside results/ and reports/, impossible configs.

Every case must end in one line on stderr naming the key, exit code 2, and nothing written.
"""

from __future__ import annotations

import subprocess
import sys
import warnings
from pathlib import Path

import pytest

from hexfdi.cli import main
from hexfdi.config import ConfigError, ConfigWarning, compose
from hexfdi.names import check_name, check_outputs, monitor_default_output

REPO = Path(__file__).resolve().parents[2]


def _error(capsys) -> str:
    err = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]
    assert len(err) == 1, err
    assert "Traceback" not in err[0]
    return err[0]


def _tree(root: Path) -> list[str]:
    return sorted(str(p.relative_to(root)) for p in root.rglob("*"))


# ------------------------------------------------------------------ names


@pytest.mark.parametrize("name", ["default", "gust10", "r2_d30", "Table-1.v2", "0"])
def test_plain_study_names_are_accepted(name):
    assert check_name("study", name) == name


@pytest.mark.parametrize("name", ["..", ".", "", "a/b", "../x", ".hidden", "-x", "a b", "a\\b",
                                  "x" * 101, "é"])
def test_unsafe_study_names_are_refused(name):
    with pytest.raises(ConfigError, match="study = .* is not a plain name"):
        check_name("study", name)


@pytest.mark.parametrize("override", ["study=..", "study=.", "study=a/b", "grid=../sim/default"])
def test_cli_refuses_unsafe_names_in_one_line_and_writes_nothing(override, tmp_path, capsys,
                                                                 monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["features", override]) == 2
    line = _error(capsys)
    assert override.split("=")[0] in line and "not a plain name" in line
    assert _tree(tmp_path) == []


@pytest.mark.parametrize("study", [".."])  # "." is the same check (test above), 10 s a run
def test_workflow_refuses_unsafe_study_names_before_anything_is_written(study, tmp_path):
    """``snakemake all --config study=..`` overwrote the checkout's README.md (issue 18)."""
    before = (REPO / "README.md").read_bytes()
    r = subprocess.run([sys.executable, "-m", "snakemake", "-s", str(REPO / "Snakefile"),
                        "--directory", str(tmp_path), "-j1", "all", "--config", "grid=smoke",
                        f"study={study}"], capture_output=True, text=True, timeout=300)
    assert r.returncode != 0
    assert f"--config study = '{study}' is not a plain name" in r.stdout + r.stderr
    assert (REPO / "README.md").read_bytes() == before
    assert not (tmp_path / "results").exists() and not (tmp_path / "reports").exists()


# ------------------------------------------------------------------ output paths


@pytest.mark.parametrize("stage, override, key", [
    ("simulate", "paths.output=/etc/hexfdi-x.parquet", "paths.output"),
    ("simulate", "paths.output=results/../README.md", "paths.output"),
    ("scenarios", "paths.index=/tmp/../etc/index.parquet", "paths.index"),
    ("features", "paths.features=features.parquet", "paths.features"),
    ("train", "paths.model_dir=model", "paths.model_dir"),
    ("report", "paths.report_dir=reports", "paths.report_dir"),
    ("report", "paths.report_dir=..", "paths.report_dir"),
    ("monitor", "monitor.output=/tmp/x.parquet", "monitor.output"),
])
def test_output_outside_results_and_reports_is_refused(stage, override, key, tmp_path, capsys,
                                                       monkeypatch):
    monkeypatch.chdir(tmp_path)
    extra = ["monitor.input=results/in.parquet", "monitor.model=m.json"] if stage == "monitor" \
        else []
    assert main([stage, override, *extra]) == 2
    line = _error(capsys)
    assert key in line and "outside paths.results" in line
    assert _tree(tmp_path) == []


def test_monitor_default_output_of_an_outside_input_goes_under_results(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    cfg = compose(["monitor.input=/elsewhere/flight.csv"])
    assert monitor_default_output(cfg) == Path("results/monitor/flight.decisions.parquet")
    [(key, path, _), *_] = check_outputs(cfg, "monitor")
    assert key == "monitor.output" and (tmp_path / "results") in path.parents
    inside = compose([f"monitor.input={tmp_path / 'results' / 'x' / 'rec.parquet'}"])
    assert monitor_default_output(inside) == tmp_path / "results" / "x" / "rec.decisions.parquet"


def test_monitor_output_outside_results_is_refused(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["monitor", f"input={tmp_path / 'flight.csv'}", "model=m.json",
                 f"output={tmp_path / 'flight.decisions.parquet'}"]) == 2
    assert "monitor.output = " in _error(capsys)


def test_a_symlink_out_of_results_is_refused(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "results").mkdir()
    (tmp_path / "elsewhere").mkdir()
    (tmp_path / "results" / "link").symlink_to(tmp_path / "elsewhere")
    cfg = compose(["paths.output=results/link/x.parquet"])
    with pytest.raises(ConfigError, match="outside paths.results"):
        check_outputs(cfg, "simulate")


@pytest.mark.parametrize("root", [".", "..", "/"])
def test_a_root_that_contains_the_checkout_is_refused(root, capsys):
    assert main(["simulate", f"paths.results={root}", "paths.output=README.md"]) == 2
    assert "paths.results" in _error(capsys)


def test_a_file_where_the_output_folder_must_be_is_refused_before_simulating(tmp_path, capsys):
    (tmp_path / "blocker").write_text("x")
    out = tmp_path / "blocker" / "sim.parquet"
    assert main(["simulate", f"paths.results={tmp_path}", f"paths.output={out}"]) == 2
    assert "cannot be created" in _error(capsys)
    assert (tmp_path / "blocker").read_text() == "x"


@pytest.mark.skipif(sys.platform == "win32" or __import__("os").geteuid() == 0,
                    reason="root writes into read-only folders")
def test_an_unwritable_output_folder_is_refused_before_simulating(tmp_path, capsys):
    ro = tmp_path / "ro"
    ro.mkdir(mode=0o555)
    assert main(["simulate", f"paths.results={tmp_path}", f"paths.output={ro / 'x.parquet'}"]) == 2
    assert "not writable" in _error(capsys)


def test_default_simulate_output_lies_under_results():
    cfg = compose([])
    assert Path(cfg.paths.output) == Path("results/simulation.parquet")
    check_outputs(cfg, "simulate")


# ------------------------------------------------------------------ impossible configs


@pytest.mark.parametrize("overrides, key, words", [
    (["sim.integrator.dt=-0.002"], "sim.integrator.dt", "(0, 0.01]"),
    (["sim.integrator.dt=0.003", "sim.controller.rate=500"], "sim.controller.rate",
     "1/sim.integrator.dt = 333.333 Hz"),
    (["sim.integrator.dt=0.004", "sim.controller.rate=250", "sim.sensors.fs=100"],
     "sim.sensors.fs", "whole number"),
    (["sim.controller.rate=200"], "sim.controller.rate", "whole number"),
    (["sim.controller.rate=1000"], "sim.controller.rate", "at most the integrator rate"),
    (["sim.sensors.fs=-500"], "sim.sensors.fs", "(0, 250]"),
    (["sim.sensors.fs=30"], "sim.sensors.fs", "whole number"),
    (["sim.duration=4.05"], "sim.duration", "whole number of output samples"),
    (["sim.fault=rotor", "sim.fault.onset=50", "sim.duration=5"], "sim.fault.onset", "[0, 5)"),
    (["sim.fault=rotor", "sim.fault.onset=5", "sim.duration=5"], "sim.fault.onset", "[0, 5)"),
    (["sim/gust=one_minus_cosine", "sim.gust.start=9", "sim.duration=5"], "sim.gust.start",
     "within the record"),
    (["+sim.flight.sped=9"], "+sim.flight.sped", "did you mean 'sim.flight.speed'"),
    (["+sim.wind.speed=9"], "+sim.wind.speed", "sim has no key 'wind'"),
])
def test_impossible_config_names_the_key_at_fault(overrides, key, words, capsys):
    assert main(["simulate", *overrides]) == 2
    line = _error(capsys)
    assert key in line and words in line, line


@pytest.mark.parametrize("overrides, group", [
    (["sim.fault.rotor=1", "sim.fault.degradation=1.0"], "sim.fault=rotor"),
    (["sim.fault.onset=3"], "sim.fault=rotor"),
    (["sim.gust.magnitude=10"], "sim.gust=one_minus_cosine"),
    (["sim.gust.direction=[0,0,1]"], "sim.gust=one_minus_cosine"),
])
def test_fields_of_an_unselected_group_are_refused_by_simulate(overrides, group, capsys):
    assert main(["simulate", *overrides]) == 2
    line = _error(capsys)
    assert overrides[0].split("=")[0] in line and group in line


def test_selected_groups_and_study_wide_overrides_still_compose():
    """The README's study variant applies a gust field to every scenario, healthy ones too."""
    compose(["sim.gust.magnitude=10"])  # the workflow's study composition: no refusal
    cfg = compose(["sim.fault=rotor", "sim.fault.rotor=2", "sim.fault.degradation=1.0"])
    assert cfg.sim.fault.kind == "rotor"
    assert compose(["++sim.flight.speed=7"]).sim.flight.speed == 7.0


def test_late_onset_warns_with_the_number_of_windows_left():
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        compose(["sim.fault=rotor", "sim.fault.onset=3", "sim.duration=5"])
        compose(["sim.fault=rotor", "sim.fault.onset=2", "sim.duration=5"])
    msgs = [str(x.message) for x in w if issubclass(x.category, ConfigWarning)]
    assert len(msgs) == 1 and "leaves 2 whole 1 s window(s)" in msgs[0]


def test_a_late_onset_in_a_study_fails_at_the_index_not_at_train(tmp_path, capsys):
    """overrides=["sim.fault.onset=6"] on 5 s records: refused when the index composes the
    fault scenarios, naming the key, not a traceback at train (issue 18)."""
    over = ["grid=smoke", "study=late", f"paths.results={tmp_path}",
            'grid.overrides=["sim.fault.onset=6"]']
    assert main(["scenarios", *over]) == 2
    line = _error(capsys)
    assert "sim.fault.onset = 6.0" in line and "[0, 5)" in line
    assert not (tmp_path / "late").exists()

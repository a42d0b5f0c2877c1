"""hexfdi.scenarios: the Table 1 grid, ids, seeds, overrides, metadata; hexfdi.config.compose
(fast composition) and hexfdi.stages.scenarios (the index stage)."""

from __future__ import annotations

import hashlib
import json
import math
import os
import re
import subprocess
import sys
from collections import Counter

import pandas as pd
import pytest
from omegaconf import OmegaConf
from omegaconf.errors import ValidationError

from hexfdi.config import ConfigError, compose, config_hash, to_dict
from hexfdi.scenarios import (
    batches,
    chunks,
    derive_seed,
    expand_grid,
    grid_summary,
    monitor_batches,
    scenario_metadata,
    scenario_overrides,
)
from hexfdi.stages.scenarios import index_frame, run


@pytest.fixture(scope="module")
def table1():
    return expand_grid(compose(["grid=table1"]).grid)


@pytest.fixture(scope="module")
def smoke():
    return expand_grid(compose(["grid=smoke"]).grid)


@pytest.fixture(scope="module")
def composer():
    return compose  # what the index and the batch jobs compose with


def _whole_hydra_compose(ovs):
    from hexfdi.config import composition

    return composition.finish_config(
        composition._hydra_compose(composition.normalise_overrides(ovs)))


def test_table1_has_752_scenarios_198_train_554_test_22680_seconds(table1):
    s = grid_summary(table1)
    # Table 1 itself, plus the 2 figure-only scenarios of Fig. 12a (20 s) appended after it
    assert (s["train_scenarios"], s["test_scenarios"], s["figure_scenarios"]) == (198, 554, 2)
    assert s["scenarios"] - s["figure_scenarios"] == 752
    assert s["seconds"] - s["figure_seconds"] == 22680.0
    assert (s["train_seconds"], s["test_seconds"]) == (7980.0, 14700.0)


def test_table1_rows_match_mission_table(table1):
    rows = Counter((s.phase, s.kind, s.turbulence, s.label, s.duration) for s in table1)
    assert rows == {
        ("train", "healthy", "severe", "modeled", 50.0): 15,
        ("train", "gust", "severe", "modeled", 10.0): 48,
        ("train", "fault", "severe", "modeled", 50.0): 135,
        ("test", "healthy", "severe", "unmodeled", 30.0): 8,
        ("test", "healthy", "light", "modeled", 30.0): 15,
        ("test", "gust", "severe", "unmodeled", 10.0): 96,
        ("test", "fault", "severe", "modeled", 30.0): 315,
        ("test", "fault", "severe", "unmodeled", 30.0): 120,
        ("figure", "gust", "severe", "unmodeled", 10.0): 2,
    }
    faults = [s for s in table1 if s.kind == "fault"]
    assert {s.rotor for s in faults} == {1, 2, 6}
    train_d = sorted({round(s.degradation, 9) for s in faults if s.phase == "train"})
    assert train_d == [0.1, 0.5, 0.9]
    unmod = {round(s.degradation, 9) for s in faults if s.label == "unmodeled"}
    assert unmod == {0.2, 0.4, 0.6, 0.8, 1.0}


def test_gust_sets_are_cube_diagonals_and_axes(table1):
    train = [s for s in table1 if s.kind == "gust" and s.phase == "train"]
    assert {round(s.gust_magnitude, 9) for s in train} == {round(5 * math.sqrt(3), 9)}
    diag = {tuple(round(c * math.sqrt(3), 9) for c in s.gust_direction) for s in train}
    assert diag == {(x, y, z) for x in (1, -1) for y in (1, -1) for z in (1, -1)}
    test = [s for s in table1 if s.kind == "gust" and s.phase == "test"]
    assert {s.gust_magnitude for s in test} == {5.0, 10.0}
    axes = {tuple(round(c, 9) for c in s.gust_direction) for s in test}
    assert len(axes) == 6 and all(sorted(map(abs, a)) == [0, 0, 1] for a in axes)


def test_ids_are_unique_and_readable(table1):
    ids = [s.id for s in table1]
    assert len(set(ids)) == len(ids)
    for sid in ("train-fault-r1-d50-v6-m3", "train-healthy-v4-m2", "test-healthy-light-v8-m4",
                "test-healthy-v4.5-m2.5", "test-gust-g5-mz-v4.5-m3.5",
                "train-gust-g8.66-pxpymz-v8-m4", "test-fault-r6-d100-v7.5-m3.5"):
        assert sid in ids


def test_seeds_are_sha256_of_grid_seed_and_id(table1):
    s = next(x for x in table1 if x.id == "train-fault-r1-d50-v6-m3")
    expect = int.from_bytes(hashlib.sha256(b"2022/train-fault-r1-d50-v6-m3").digest()[:8],
                            "big") >> 1
    assert s.seed == expect == derive_seed(2022, s.id)
    assert len({x.seed for x in table1}) == len(table1)
    assert all(0 <= x.seed < 2**63 for x in table1)
    assert derive_seed(2023, s.id) != s.seed


def test_figure_block_is_appended_so_table1_ids_and_seeds_do_not_move(table1):
    fig = [s for s in table1 if s.phase == "figure"]
    assert [s.id for s in fig] == ["figure-gust-g8.66-pxpymz-v5.5-m2.5",
                                   "figure-gust-g8.66-mxmypz-v5.5-m2.5"]
    assert table1[-2:] == fig  # the last block: every earlier scenario keeps its block index
    assert all(s.seed == derive_seed(2022, s.id) for s in table1)


def test_seeds_do_not_depend_on_python_hash_salt():
    code = ("from hexfdi.scenarios import derive_seed; "
            "print(derive_seed(2022, 'test-gust-g5-px-v4.5-m2.5'))")
    outs = {subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                           env={**os.environ, "PYTHONHASHSEED": h}).stdout for h in ("1", "2")}
    assert outs == {f"{derive_seed(2022, 'test-gust-g5-px-v4.5-m2.5')}\n"}


def test_smoke_grid_has_every_phase_class_and_label_in_short_records(smoke):
    assert len(smoke) <= 20
    for phase in ("train", "test"):
        health = {s.health for s in smoke if s.phase == phase}
        assert health == {"healthy", "gust", "rotor1", "rotor2", "rotor6"}
    assert {s.label for s in smoke if s.phase == "test"} == {"modeled", "unmodeled"}
    assert {s.turbulence for s in smoke} == {"severe", "light"}
    assert max(s.duration for s in smoke) <= 5.0
    onset = float(compose(["sim/fault=rotor"]).sim.fault.onset)
    # at least two whole 1 s windows after the onset, for every fault record
    assert all(s.duration - onset >= 2.0 for s in smoke if s.kind == "fault")
    for k in (1, 2, 6):  # each regression needs two degradations to fit a slope
        assert len({s.degradation for s in smoke if s.phase == "train" and s.rotor == k}) >= 2


def test_overrides_compose_to_the_scenario(table1, composer):
    for sid in ("train-fault-r2-d90-v7-m4", "test-gust-g10-mx-v6.5-m2.5",
                "test-healthy-light-v5-m3"):
        s = next(x for x in table1 if x.id == sid)
        cfg = composer(s.overrides())
        m = scenario_metadata(cfg)
        assert (m["id"], m["phase"], m["label"], m["health"]) == (s.id, s.phase, s.label,
                                                                  s.health)
        assert (m["speed"], m["weight"], m["duration"], m["seed"]) == (s.speed, s.weight,
                                                                      s.duration, s.seed)
        assert m["turbulence"] == s.turbulence == cfg.sim.turbulence.level
        assert m["gust_magnitude"] == pytest.approx(s.gust_magnitude)
        assert m["rotor"] == s.rotor
        assert m["config_hash"] == config_hash(cfg, "sim")


def test_metadata_of_healthy_gust_and_fault_configs():
    h = scenario_metadata(compose([]))
    assert (h["health"], h["rotor"], h["onset"], h["gust_magnitude"], h["gust_direction"]) == (
        "healthy", None, None, 0.0, None)
    g = scenario_metadata(compose(["sim/gust=one_minus_cosine", "sim.gust.magnitude=10",
                                   "sim.gust.direction=[0.0,3.0,4.0]"]))
    assert g["health"] == "gust" and g["gust_magnitude"] == 10.0
    assert g["gust_direction"] == pytest.approx([0.0, 0.6, 0.8])
    f = scenario_metadata(compose(["sim/fault=rotor", "sim.fault.rotor=6",
                                   "sim.fault.degradation=0.3", "sim/gust=one_minus_cosine"]))
    assert (f["health"], f["rotor"], f["degradation"], f["onset"]) == ("rotor6", 6, 0.3, 2.0)
    assert set(f) >= {"id", "phase", "health", "rotor", "degradation", "onset", "speed",
                      "weight", "turbulence", "gust_magnitude", "gust_direction", "duration",
                      "seed", "config_hash", "hexfdi_version", "label"}
    json.dumps(f)  # plain JSON types


def test_scenario_configs_equal_a_whole_hydra_compose_and_study_overrides_win(table1, composer):
    study = ["study=v", "sim.gust.magnitude=10", "sim.turbulence=light"]
    for s in table1[::97]:
        ovs = s.overrides() + study
        assert to_dict(composer(ovs)) == to_dict(_whole_hydra_compose(ovs))
    gust = next(x for x in table1 if x.kind == "gust")
    cfg = composer(gust.overrides() + study)
    assert cfg.sim.gust.magnitude == 10.0 and cfg.sim.turbulence.level == "light"


def test_scenario_configs_are_typed_read_only_and_independent_copies(table1, composer):
    # the base is unpickled per configuration: the same typed tree as Hydra's, never shared
    s = next(x for x in table1 if x.kind == "fault")
    a, b = composer(s.overrides()), composer(s.overrides())
    ref = _whole_hydra_compose(s.overrides())
    for node in ("sim", "sim.fault", "sim.flight", "model", "features"):
        assert OmegaConf.get_type(OmegaConf.select(a, node)) is OmegaConf.get_type(
            OmegaConf.select(ref, node)), node
    assert OmegaConf.is_readonly(a) and a.sim is not b.sim
    OmegaConf.set_readonly(b, False)
    b.sim.flight.speed = 5.0
    assert a.sim.flight.speed == ref.sim.flight.speed != 5.0
    with pytest.raises(ValidationError):  # a typed float field still refuses a string
        b.sim.flight.speed = "fast"


def test_composer_reports_bad_values_as_config_errors(composer):
    with pytest.raises(ConfigError, match="sim.flight.weight"):
        composer(["sim.flight.weight=9.0"])
    with pytest.raises(ConfigError):
        composer(["sim.flight.nope=1"])
    with pytest.raises(ConfigError, match="sim.turbulence"):
        composer(["sim.turbulence=stormy"])


def _grid(*blocks):
    return {"name": "t", "seed": 1, "blocks": list(blocks)}


BLOCK = {"phase": "train", "health": "fault", "speeds": [6.0], "weights": [3.0],
         "duration": 5.0, "rotors": [1], "degradations": [0.5]}


def test_bad_blocks_fail_with_the_field_named():
    with pytest.raises(ConfigError, match=r"grid.blocks\[0\].*rotors and degradations"):
        expand_grid(_grid({**BLOCK, "rotors": []}))
    with pytest.raises(ConfigError, match=r"grid.blocks\[0\].phase"):
        expand_grid(_grid({**BLOCK, "phase": "dev"}))
    with pytest.raises(ConfigError, match=r"already made by grid.blocks\[0\]"):
        expand_grid(_grid(BLOCK, BLOCK))
    with pytest.raises(ConfigError, match="gust_directions"):
        expand_grid(_grid({**BLOCK, "health": "gust", "gust_directions": [[0.0, 0.0, 0.0]]}))


def test_batches_cover_each_scenario_once_and_never_mix_phases(table1, smoke):
    for grid in (table1, smoke):
        bs = batches(grid, 600.0)
        ids = [s.id for _, g in bs for s in g]
        assert sorted(ids) == sorted(s.id for s in grid)
        assert len({name for name, _ in bs}) == len(bs)
        for _, g in bs:
            assert len({s.phase for s in g}) == 1
            blocks = {s.block for s in g}
            # either whole small blocks packed together, or a chunk of one long block
            assert len(blocks) == 1 or sum(s.duration for s in g) <= 600.0
    bs = batches(table1, 600.0)
    for b in {s.block for s in table1}:
        secs = sum(s.duration for s in table1 if s.block == b)
        if secs > 600.0:
            sizes = [len(g) for _, g in bs if {s.block for s in g} == {b}]
            assert len(sizes) == math.ceil(secs / 600.0) and max(sizes) - min(sizes) <= 1
    assert [len(g) for _, g in batches(smoke, 600.0)] == [8, 7]  # train | test
    assert len(batches(table1, 0)) == 754  # 752 of Table 1 + 2 figure-only
    assert [len(c) for c in chunks(list(range(554)), 60)] == [56] * 4 + [55] * 6


@pytest.mark.parametrize("seconds,size", [(2400.0, 140), (600.0, 30), (0, 0), (2400.0, 1)])
def test_monitor_jobs_cover_each_test_record_once_from_whole_consecutive_simulate_jobs(table1, seconds,
                                                                            size):
    sim = batches(table1, seconds)
    job_of = {s.id: name for name, g in sim for s in g}
    mon = monitor_batches(sim, size)
    ids = [s.id for _, g in mon for s in g]
    assert sorted(ids) == sorted(s.id for s in table1 if s.phase == "test")
    assert [name for name, _ in mon] == [f"c{k:03d}" for k in range(len(mon))]
    order = [name for name, g in sim if any(s.phase == "test" for s in g)]
    for _, g in mon:
        jobs = sorted({order.index(job_of[s.id]) for s in g})
        assert len(g) <= max(1, size)
        assert jobs == list(range(jobs[0], jobs[-1] + 1))  # whole consecutive simulate jobs
        if len(jobs) > 1:  # merged only whole: no other monitor job reads those jobs' records
            assert all(sum(job_of[s.id] == order[j] for s in g) ==
                       sum(s.phase == "test" for s in sim[[n for n, _ in sim].index(order[j])][1])
                       for j in jobs)
    if (seconds, size) == (2400.0, 140):  # the workflow's defaults
        assert len(mon) == 6


def test_index_rows_equal_record_metadata(tmp_path, smoke, composer):
    cfg = compose(["grid=smoke", "study=s", f"paths.results={tmp_path}",
                   "grid.overrides=[\"sim.gust.magnitude=7\"]"])
    df = index_frame(cfg)
    assert len(df) == len(smoke) and df["id"].is_unique
    row = df.set_index("id").loc["test-gust-g5-pz-v6.5-m3.5"]
    s = next(x for x in smoke if x.id == "test-gust-g5-pz-v6.5-m3.5")
    meta = scenario_metadata(composer(s.overrides() + ["sim.gust.magnitude=7"]))
    assert row["gust_magnitude"] == 7.0 == meta["gust_magnitude"]  # the study override wins
    assert row["config_hash"] == meta["config_hash"]
    assert json.loads(row["overrides"]) == s.overrides()
    assert run(cfg) == 0
    back = pd.read_parquet(cfg.paths.index)
    assert back["id"].tolist() == [s.id for s in smoke]
    assert str(back["rotor"].dtype) == "Int64"


# ------------------------------------------------------------------ per-block axes and overrides


def _two_onset_grid():
    """Two test fault blocks on the same flight state, faults from 1.5 s and from 4.7 s; the
    second also doubles the strain noise (a held-out sensitivity block)."""
    fault = {"phase": "test", "health": "fault", "speeds": [6], "weights": [3], "duration": 8,
             "rotors": [2], "degradations": [0.6]}
    return {"seed": 2022, "blocks": [
        {**fault, "onsets": [1.5]},
        {**fault, "overrides": ["sim.fault.onset=4.7", "sim.sensors.strain_noise=1e-6"],
         "tag": "late"}]}


def test_two_fault_blocks_with_different_onsets_make_distinct_scenarios(composer):
    early, late = expand_grid(_two_onset_grid())
    assert early.id == "test-fault-r2-d60-v6-m3-o1.5"
    assert late.id == "test-fault-r2-d60-v6-m3-late"
    assert early.seed == derive_seed(2022, early.id) and late.seed == derive_seed(2022, late.id)
    assert early.seed != late.seed
    c_early = composer([*early.overrides(), "grid=smoke"])
    c_late = composer([*late.overrides(), "grid=smoke"])
    assert c_early.sim.fault.onset == 1.5 and c_late.sim.fault.onset == 4.7
    assert c_late.sim.sensors.strain_noise == 1e-6
    assert c_early.sim.sensors.strain_noise != 1e-6
    assert scenario_metadata(c_late)["onset"] == 4.7
    assert scenario_metadata(c_early)["config_hash"] != scenario_metadata(c_late)["config_hash"]


def test_block_overrides_come_after_the_scenarios_own_and_before_the_studys(composer):
    _, late = expand_grid(_two_onset_grid())
    ovs = late.overrides()
    assert ovs[-2:] == ["sim.fault.onset=4.7", "sim.sensors.strain_noise=1e-6"]
    assert ovs.index("sim.fault.degradation=0.6") < ovs.index("sim.fault.onset=4.7")
    study = ["sim.sensors.strain_noise=2e-6"]  # the study's override wins
    assert composer([*scenario_overrides(late, study), "grid=smoke"]).sim.sensors.strain_noise \
        == 2e-6


def test_an_untagged_overridden_block_gets_a_hash_suffix_that_follows_its_overrides():
    g = _two_onset_grid()
    del g["blocks"][1]["tag"]
    a = expand_grid(g)[1].id
    g["blocks"][1]["overrides"] = ["sim.fault.onset=4.8"]
    b = expand_grid(g)[1].id
    assert re.fullmatch(r"test-fault-r2-d60-v6-m3-x[0-9a-f]{6}", a) and a != b


def test_onset_axis_multiplies_the_block_and_keeps_axis_order():
    g = {"seed": 1, "blocks": [{"phase": "test", "health": "fault", "speeds": [6],
                                "weights": [3], "duration": 8, "rotors": [1, 2],
                                "degradations": [0.5], "onsets": [2.0, 4.7]}]}
    ids = [s.id for s in expand_grid(g)]
    assert ids == ["test-fault-r1-d50-v6-m3-o2", "test-fault-r1-d50-v6-m3-o4.7",
                   "test-fault-r2-d50-v6-m3-o2", "test-fault-r2-d50-v6-m3-o4.7"]


def test_gust_start_axis_sets_the_gust_timing(composer):
    g = {"seed": 1, "blocks": [{"phase": "test", "health": "gust", "speeds": [6],
                                "weights": [3], "duration": 10, "gust_magnitudes": [5],
                                "gust_directions": [[0.0, 0.0, 1.0]], "gust_starts": [3.5]}]}
    (s,) = expand_grid(g)
    assert s.id == "test-gust-g5-pz-v6-m3-s3.5"
    assert composer([*s.overrides(), "grid=smoke"]).sim.gust.start == 3.5


@pytest.mark.parametrize(("change", "message"), [
    ({"onsets": [9.0]}, r"grid\.blocks\[0\]\.onsets: 9\.0 must lie in \[0, duration = 8\)"),
    ({"health": "healthy", "onsets": [1.0]}, r"onsets = \[1\.0\] applies to fault blocks only"),
    ({"overrides": ["sim.seed=3"]}, r"overrides\[0\] = 'sim\.seed=3' sets sim\.seed"),
    ({"overrides": ["sim.flight.speed=7"]}, r"sets sim\.flight\.speed"),
    ({"overrides": ["model.perceptron.lr=0.1"]}, r"must be a Hydra override of a sim key"),
    ({"overrides": ["sim.fault.onset=1"], "tag": "a/b"}, r"tag = 'a/b' may hold"),
])
def test_bad_block_axes_and_overrides_are_refused_naming_the_field(change, message):
    blk = {"phase": "test", "health": "fault", "speeds": [6], "weights": [3], "duration": 8,
           "rotors": [2], "degradations": [0.6], **change}
    with pytest.raises(ConfigError, match=message):
        expand_grid({"seed": 1, "blocks": [blk]})


def test_block_axes_load_through_the_grid_schema():
    cfg = compose(["grid=smoke", "grid.blocks.6.onsets=[1.5,3.0]",
                   "grid.blocks.7.overrides=['sim.fault.onset=4.0']", "grid.blocks.7.tag=late"])
    ids = [s.id for s in expand_grid(cfg.grid)]
    assert "test-fault-r1-d60-v6-m3-o1.5" in ids and "test-fault-r1-d60-v6-m3-o3" in ids
    assert "test-fault-r2-d80-v6.5-m3.5-late" in ids and len(ids) == 18


def test_record_key_follows_sim_inputs_only(smoke):
    from hexfdi.scenarios import record_key

    s = smoke[0]
    k = record_key(s, "base", ["study=a", "grid=smoke", "model.perceptron.lr=0.1"])
    assert re.fullmatch(r"[0-9a-f]{20}", k)
    assert k == record_key(s, "base", ["study=b", "monitor.plot=false", "features.balance=false"])
    # a study sim override counts even when it leaves the base sim section as it was (it is
    # applied after the scenario's own values, so it can still change the record)
    assert k != record_key(s, "base", ["sim.flight.speed=6.0"])
    assert k != record_key(s, "base", ["+sim.x=1"]) != record_key(s, "base", ["sim/gust=none"])
    assert k != record_key(s, "other", []) and k != record_key(smoke[1], "base", [])

"""conf/grid/table1_every_rotor.yaml: Table 1 plus rotors 3, 4 and 5 at Table 1's fault levels
(issue 14, "every rotor as a class"). Table 1's scenarios must come out unchanged (ids, seeds,
overrides: so their records are reused from the store), the new ones must mirror Table 1's fault
blocks rotor for rotor, and no id or seed may collide."""

from __future__ import annotations

from collections import Counter

import pytest

from hexfdi.config import compose
from hexfdi.scenarios import expand_grid


@pytest.fixture(scope="module")
def grids():
    return (expand_grid(compose(["grid=table1"]).grid),
            expand_grid(compose(["grid=table1_every_rotor"]).grid))


def test_table1_scenarios_are_reproduced_with_their_ids_seeds_and_overrides(grids):
    t1, every = grids
    head = every[:len(t1)]
    assert [s.id for s in head] == [s.id for s in t1]
    assert [s.seed for s in head] == [s.seed for s in t1]
    assert [s.overrides() for s in head] == [s.overrides() for s in t1]
    assert [s.block for s in head] == [s.block for s in t1]


def test_new_scenarios_are_rotors_3_4_5_at_table1_fault_levels_states_and_durations(grids):
    t1, every = grids
    new = every[len(t1):]
    assert len(new) == 570 and sum(s.duration for s in new) == 19800.0
    assert {s.rotor for s in new} == {3, 4, 5} and {s.kind for s in new} == {"fault"}

    def cell(s):  # everything but the rotor
        return (s.phase, s.label, s.turbulence, s.speed, s.weight, s.duration, s.degradation)

    ref = Counter(cell(s) for s in t1 if s.kind == "fault" and s.rotor == 1)
    for k in (3, 4, 5):
        assert Counter(cell(s) for s in new if s.rotor == k) == ref


def test_no_id_or_seed_collides_with_table1(grids):
    t1, every = grids
    assert len({s.id for s in every}) == len(every)
    assert len({s.seed for s in every}) == len(every)
    assert not {s.seed for s in every[len(t1):]} & {s.seed for s in t1}


def test_gust_augmentation_adds_only_training_gusts_and_leaves_table1_and_its_test_grid(grids):
    import math

    t1, _ = grids
    aug = expand_grid(compose(["grid=table1_gust_aug"]).grid)
    assert [(s.id, s.seed, s.overrides()) for s in aug[:len(t1)]] == [
        (s.id, s.seed, s.overrides()) for s in t1]
    new = aug[len(t1):]
    assert len(new) == 48 and sum(s.duration for s in new) == 480.0
    assert {(s.phase, s.kind, s.turbulence) for s in new} == {("train", "gust", "severe")}
    assert {s.gust_magnitude for s in new} == {4.0, 12.0}
    test_dirs = {s.gust_direction for s in t1 if s.phase == "test" and s.kind == "gust"}
    for s in new:  # face diagonals: two components of 1/sqrt(2), none a test direction
        assert sorted(abs(c) for c in s.gust_direction) == pytest.approx(
            [0.0, math.sqrt(0.5), math.sqrt(0.5)])
        assert s.gust_direction not in test_dirs
    assert not {s.seed for s in new} & {s.seed for s in t1}

"""Another vehicle and another class set are configuration (issue 15): the features follow the
vehicle's booms, the class set is declared once (model.regression.rotors), and training, the
bundle and the plots are sized from them."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from hexfdi import labels
from hexfdi.config import ConfigError, compose, config_hash
from hexfdi.features import feature_columns, table_channels

OCTO = ["sim/vehicle=octocopter", "model.regression.rotors=[1,2,3,4,5,6,7,8]"]
# config_hash(compose([]), "features") before features.channels followed the vehicle (main
# 1b596b1): the hexacopter's features section must keep it, or every study's features rerun
MAIN_FEATURES_HASH = "700557029048760b"


def test_features_channels_are_the_booms_of_the_vehicle():
    assert list(compose([]).features.channels) == [f"strain_out_{i}" for i in range(1, 7)]
    assert list(compose(OCTO).features.channels) == [f"strain_out_{i}" for i in range(1, 9)]


def test_listed_channels_win_over_the_vehicles():
    cfg = compose(["features.channels=[strain_out_2,strain_out_1]",
                   "model.regression.rotors=[1,2]"])
    assert list(cfg.features.channels) == ["strain_out_2", "strain_out_1"]


def test_the_hexacopter_features_section_keeps_its_hash():
    assert config_hash(compose([]), "features") == MAIN_FEATURES_HASH


def test_a_fault_class_without_its_boom_channel_is_a_one_line_error():
    with pytest.raises(ConfigError, match=r"model.regression.rotors\[2\] = 6 needs strain_out_6 "
                                          r"in features.channels") as e:
        compose(["features.channels=[strain_out_1,strain_out_2,strain_out_3]"])
    assert "\n" not in str(e.value)


def test_every_class_has_a_plot_style_and_the_papers_keep_theirs():
    assert labels.plot_style(0) == ("+", "tab:green")
    assert labels.plot_style(6) == ("x", "darkviolet")
    styles = {labels.plot_style(k) for k in range(0, 9)}
    assert len(styles) == 9  # nine classes, nine looks


@pytest.mark.parametrize("column, label", [("p_healthy", 0), ("p_rotor3", 3), ("p_rotor12", 12),
                                           ("d_hat", None), ("p_rotor0", None), ("p_", None)])
def test_prob_column_class_reads_the_decision_columns(column, label):
    assert labels.prob_column_class(column) == label


def _octo_table(seed=0, per=40):
    """Window means of an octocopter: healthy at −40 µε per boom, a degraded rotor's boom
    unloaded by d and its load shared by the other seven (physics-shaped, not simulated)."""
    rng = np.random.default_rng(seed)
    rows = []
    for k in range(0, 9):
        for d in ((0.0,) if k == 0 else (0.1, 0.5, 0.9)):
            for s in range(3):
                eps = np.full((per, 8), -40e-6) * (1 + rng.normal(0, 0.01, (per, 1)))
                if k:
                    eps[:, k - 1] *= 1 - d
                    eps[:, [j for j in range(8) if j != k - 1]] *= 1 + d / 7
                eps += rng.normal(0, 0.2e-6, eps.shape)
                for w in eps:
                    rows.append({"scenario_id": f"train-{k}-{d}-{s}", "label": k,
                                 "degradation": d,
                                 "health": "healthy" if k == 0 else f"rotor{k}",
                                 **dict(zip(feature_columns(
                                     [f"strain_out_{i}" for i in range(1, 9)]), w,
                                     strict=True))})
    t = pd.DataFrame(rows)
    t["balanced"] = True
    return t


def test_training_sizes_the_perceptron_and_the_bundle_from_the_octocopters_booms():
    from hexfdi.models import bundle as bm
    from hexfdi.train import train_models

    table = _octo_table()
    assert table_channels(table) == tuple(f"strain_out_{i}" for i in range(1, 9))
    out = train_models(table, compose(OCTO))
    b = out.bundle
    assert b.channels == tuple(f"strain_out_{i}" for i in range(1, 9))
    assert tuple(b.classes) == tuple(range(9)) and b.weight.shape == (9, 8)
    assert sorted(b.regressions) == list(range(1, 9))
    X = table[list(feature_columns(b.channels))].to_numpy()
    acc = np.mean(bm.predict(b, X) == table["label"].to_numpy())
    assert acc > 0.95  # chance is 1/9


@pytest.mark.slow
def test_the_octocopter_smoke_study_runs_from_records_to_report(tmp_path):
    """The README's octocopter command, end to end in a copy of the checkout (Snakemake,
    Parquet, MLflow and the report: 619 s on the shared 2-core machine under load, warm numba
    cache, 2026-12-18)."""
    root = Path(__file__).resolve().parents[1]
    work = tmp_path / "repo"
    subprocess.run(["git", "-C", str(root), "worktree", "add", "--detach", str(work)],
                   check=True, capture_output=True)
    try:
        for d in ("hexfdi", "conf", "workflow", "Snakefile", "profiles"):
            src, dst = root / d, work / d
            subprocess.run(["rm", "-rf", str(dst)], check=True)
            subprocess.run(["cp", "-r", str(src), str(dst)], check=True)  # uncommitted edits too
        env = dict(os.environ, PYTHONPATH=str(work))
        proc = subprocess.run(
            [sys.executable, "-m", "snakemake", "-j2", "all", "--config", "grid=smoke_octocopter",
             "study=octo", "overrides=[\"" + '","'.join(OCTO) + "\"]"],
            cwd=work, env=env, capture_output=True, text=True)
        assert proc.returncode == 0, proc.stderr[-3000:]
        t4 = pd.read_csv(work / "reports" / "octo" / "table4.csv")
        assert {f"rotor{k}/modeled" for k in range(1, 9)} <= set(t4["set"])
        faults = t4[t4["set"].str.startswith("rotor")]
        assert (faults["classification"] > 50).all()  # chance: 1 in 9
    finally:
        subprocess.run(["git", "-C", str(root), "worktree", "remove", "--force", str(work)],
                       capture_output=True)

"""``hexfdi monitor`` with another diagnoser's bundle (model.json of format hexfdi.diagnoser/1,
written by ``hexfdi train model=<name>``): decided as the diagnoser's batch path, batch equal to
the stdin stream, a malformed bundle one line with exit code 2."""

from __future__ import annotations

import io
import json
import sys

import numpy as np
import pandas as pd
import pytest

from hexfdi import diagnosers, labels
from hexfdi.cli import main
from hexfdi.diagnosers import base, stream
from hexfdi.diagnosers.fitting import linear_from_bundle, poly_from_bundle
from hexfdi.io import write_record
from hexfdi.models.bundle import bundle_from_dict
from hexfdi.monitor.stage import read_decisions
from tests.monitor.conftest import make_bundle_dict, make_record

META = {"id": "r1_60", "phase": "test", "health": "rotor1", "rotor": 1, "degradation": 0.6,
        "onset": 10.0, "speed": 5.0, "weight": 3.0}


def kofn_document(k: int = 2, n: int = 3) -> dict:
    b = bundle_from_dict(make_bundle_dict())
    ctx = base.FitContext(classes=labels.PAPER, channels=tuple(b.channels), window_s=b.window_s,
                          stride_s=b.stride_s, fs=b.fs, provenance={"study": "t"})
    return base.document("kofn", ctx, linear_from_bundle(b), poly_from_bundle(b),
                         {"kind": "k_of_n", "k": k, "n": n})


@pytest.fixture
def study(tmp_path):
    doc = kofn_document()
    (tmp_path / "model.json").write_text(json.dumps(doc))
    t, X = make_record(rotor=1, degradation=0.6, onset=10.0)
    df = pd.DataFrame({"t": t, **{f"strain_out_{i + 1}": X[:, i] for i in range(6)}})
    write_record(tmp_path / "rec.parquet", df, META, {})
    return tmp_path, diagnosers.load(doc), t, X, df


def test_monitor_stage_decides_with_a_diagnoser_bundle_as_its_batch_path(study):
    d, dec, t, X, _ = study
    out = d / "monitor" / "r1_60.parquet"
    assert main(["monitor", f"paths.results={d}", f"input={d / 'rec.parquet'}",
                 f"model={d / 'model.json'}", f"output={out}", "monitor.plot=false"]) == 0
    got, meta = read_decisions(out)
    assert meta == META
    ref = stream.decide_record(dec, t, X.astype(np.float32).astype(np.float64))
    pd.testing.assert_frame_equal(got.reset_index(drop=True), ref, check_exact=True)
    # the rule is the diagnoser's, not the paper's argmax: 2 of 3 windows before it alarms
    first = got.index[got["label"] == 1][0]
    assert got.loc[first - 1, "label"] == 0


def test_diagnoser_stdin_stream_equals_its_batch_decisions(study, monkeypatch, capsys):
    d, dec, t, X, df = study
    buf = io.StringIO()
    df.iloc[80:160].to_csv(buf, index=False)
    monkeypatch.setattr(sys, "stdin", io.StringIO(buf.getvalue()))
    assert main(["monitor", f"paths.results={d}", "input=-", f"model={d / 'model.json'}"]) == 0
    rows = [json.loads(s) for s in capsys.readouterr().out.strip().splitlines()]
    ref = stream.decide_record(dec, t[80:160], df.iloc[80:160, 1:7].to_numpy())
    assert len(rows) == len(ref) > 0
    assert [r["label"] for r in rows] == ref["label"].tolist()
    assert [r["p_rotor1"] for r in rows] == ref["p_rotor1"].tolist()
    assert (ref["label"] == 1).any()


def test_a_malformed_diagnoser_bundle_is_one_line_and_exit_2(study, capsys):
    d, *_ = study
    doc = kofn_document()
    doc["rule"] = {"kind": "k_of_n", "k": 5, "n": 2}
    (d / "bad.json").write_text(json.dumps(doc))
    assert main(["monitor", f"paths.results={d}", f"input={d / 'rec.parquet'}",
                 f"model={d / 'bad.json'}"]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "not a valid diagnoser bundle" in err and "rule" in err

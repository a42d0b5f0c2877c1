"""``model=<name>`` selects the diagnoser the train stage fits (conf/model/<name>.yaml), the
paper's method stays the default, and an unknown method is one line with exit code 2."""

from __future__ import annotations

import json

import pytest

from hexfdi import diagnosers
from hexfdi.config import ConfigError, compose


def test_the_papers_method_is_the_default_and_composes_as_model_paper():
    a, b = compose(), compose(["model=paper"])
    assert a.model.name == b.model.name == "paper" and dict(a.model.params) == {}
    assert json.dumps(dict(a.model), default=str) == json.dumps(dict(b.model), default=str)


@pytest.mark.parametrize("name", [n for n in diagnosers.names() if n != "paper"])
def test_model_option_sets_the_method_and_its_params(name):
    cfg = compose([f"model={name}"])
    assert cfg.model.name == name
    assert dict(cfg.model.params) == diagnosers.method_config(name)["params"]
    # the paper's settings stay there for the parts a method shares with it
    assert cfg.model.perceptron.optimizer == compose().model.perceptron.optimizer


def test_an_unknown_method_name_is_a_one_line_config_error():
    with pytest.raises(ConfigError, match=r"model.name = 'svm' is not one of paper\|") as e:
        compose(["model.name=svm"])
    assert "\n" not in str(e.value)


@pytest.mark.parametrize("args", [["model=svm"], ["model.name=svm"]])
def test_train_with_an_unknown_method_exits_2_with_one_line(args, capsys):
    from hexfdi.cli import main

    assert main(["train", "tracking=off", *args]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "svm" in err


@pytest.mark.parametrize("name", ["quad", "kofn"])
def test_fit_diagnoser_fits_the_selected_method(name, train_table, train_streams, ctx):
    from hexfdi.train import fit_diagnoser, train_models

    cfg = compose([f"model={name}"])
    paper = train_models(train_table, cfg, {}).bundle
    doc = fit_diagnoser(train_table, cfg, paper, {"study": "t"}, train_records=train_streams)
    assert doc["method"] == name and doc["format"] == "hexfdi.diagnoser/1"
    # the same fit as the method's own, with the params of conf/model/<name>.yaml
    ref = diagnosers.get(name).fit(train_table, diagnosers.method_config(name)["params"],
                                   _ctx(ctx, cfg, paper))
    assert doc["classifier"] == ref["classifier"] and doc["rule"] == ref["rule"]
    assert doc["quantifier"] == ref["quantifier"]


def _ctx(ctx, cfg, paper):
    from dataclasses import replace

    return replace(ctx, cfg=cfg, paper=paper, provenance={"study": "t"}, seed=int(cfg.grid.seed))

"""The ``train`` stage: the study's feature table in, the model folder and the MLflow run out.

``hexfdi train <overrides>`` reads ``cfg.paths.features``, fits the models
(:func:`hexfdi.train.train_models`, :func:`hexfdi.train.fit_diagnoser`; what is fitted and
written: that module's docstring), writes ``cfg.paths.model_dir`` (each file atomically) and,
with ``tracking.enabled``, logs the run ``train <study> <model>``.

Why here: atomic writes and MLflow are the edge's (tests/test_edge_rules.py); hexfdi/train.py
keeps the fitting.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from hexfdi import labels
from hexfdi.atomic import atomic_path
from hexfdi.models import bundle as bundle_mod
from hexfdi.models import perceptron as pmod
from hexfdi.train import TrainOutputs, fit_diagnoser, model_label, train_models


def _save_figure(fig: Any, path: Path) -> None:
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=120)


def write_outputs(out: TrainOutputs, model_dir: str | os.PathLike,
                  diagnoser: dict[str, Any] | None = None) -> list[Path]:
    """model.json (the paper's bundle, or the ``diagnoser`` document), perceptron.pt,
    metrics.json and the figures; the paths written."""
    d = Path(model_dir)
    d.mkdir(parents=True, exist_ok=True)
    files = [d / "model.json", d / "perceptron.pt", d / "metrics.json"]
    if diagnoser is None:
        bundle_mod.write_bundle(files[0], out.bundle)
    else:
        bundle_mod.write_json_atomic(files[0], diagnoser)
    pmod.save_perceptron(files[1], out.result)
    bundle_mod.write_json_atomic(files[2], out.metrics)
    for name, fig in out.figures.items():
        _save_figure(fig, d / name)
        files.append(d / name)
    return files


def _log(tr: Any, out: TrainOutputs) -> None:
    h = out.result.history
    for key in ("learn_loss", "val_loss", "learn_accuracy", "val_accuracy"):
        tr.log_series(key, h[key])
    p = out.metrics["perceptron"]
    m = {f"accuracy_{s}": p[f"accuracy_{s}"] for s in ("learn", "val", "test")}
    m.update(val_loss_best=p["val_loss_best"])
    # counts are facts of the run, not measures to plot: params (MLflow shows them as text)
    counts = {"train.epochs": p["epochs"], "train.best_epoch": p["best_epoch"],
              "train.n_test_windows": p["n_test"]}
    for k, s in out.metrics["regression"].items():
        m.update({f"r2_r{k}": s["r2"], f"rmse_pct_r{k}": s["rmse_pct"],
                  f"mean_width_pct_r{k}": s["mean_width_pct"],
                  f"multiplier_r{k}": s["multiplier"]})
        counts[f"train.n_windows_r{k}"] = s["n"]
    tr.log_metrics(m)
    tr.log_params(counts)
    for name, fig in out.figures.items():
        tr.log_figure(fig, f"plots/{name}")


def run(cfg: Any) -> int:
    """The ``train`` stage (module docstring)."""
    from omegaconf import OmegaConf

    from hexfdi import tracking
    from hexfdi.config import ConfigError, config_hash, to_dict

    path = Path(cfg.paths.features)
    if not path.exists():
        raise ConfigError(f"paths.features = {str(path)!r} does not exist "
                          "(run `hexfdi features` first)")
    table = pd.read_parquet(path)
    with tracking.start_run(cfg, "train", run_name=f"train {cfg.study} {model_label(cfg)}") as tr:
        provenance = {"study": str(cfg.study), "config_hash": config_hash(to_dict(cfg)),
                      "git_commit": tracking.git_commit(), "mlflow_run_id": tr.run_id}
        out = train_models(table, cfg, provenance)
        doc = None
        if str(cfg.model.name) != "paper":
            doc = fit_diagnoser(table, cfg, out.bundle, provenance)
            out.metrics["diagnoser"] = {
                "method": doc["method"], "format": doc["format"],
                "params": OmegaConf.to_container(cfg.model.params, resolve=True),
                "fit": doc.get("fit", {}),
                "note": "perceptron, regression: the paper's models of the same table "
                        "(perceptron.pt, figures); model.json is the diagnoser's bundle"}
        files = write_outputs(out, cfg.paths.model_dir, doc)
        if tr.enabled:
            _log(tr, out)
            tr.log_dataset(table, path, f"features-{cfg.study}", targets="label")
            # several rows, or torch.export specialises the batch dimension to the example's
            example = out.bundle.mean + np.outer(np.arange(-2.0, 3.0), out.bundle.scale)
            if doc is None:
                tr.log_torch_model(pmod.ProbabilityModule(out.result), "perceptron", example)
            else:
                tr.log_params({"diagnoser.method": doc["method"], **{
                    f"diagnoser.chosen.{k}": v for k, v in
                    ((doc.get("fit") or {}).get("chosen") or {}).items()}})
            tr.log_artifacts(files, "model")
            # the whole monitor (model.json: the paper's bundle or the diagnoser's), registered:
            # models:/hexfdi-<study>/latest (or @champion)
            chans = list(doc["channels"]) if doc else list(out.bundle.channels)
            tr.log_monitor_model(
                files[0], chans, list(doc["classes"]) if doc else out.bundle.classes,
                # the example is the paper's strain scale: for a bundle of other inputs, none
                pd.DataFrame(example, columns=chans) if chans == list(out.bundle.channels)
                else None,
                registered_model_name=tracking.experiment_name(cfg),
                alias=(tracking.CHAMPION_ALIAS if str(cfg.study) == tracking.CHAMPION_STUDY
                       else None))
    if doc is not None:
        print(f"hexfdi train: diagnoser {doc['method']} fitted (model.json: {doc['format']}); "
              "the paper's models of the same table follow")
    p = out.metrics["perceptron"]
    print(f"hexfdi train: test accuracy {100 * p['accuracy_test']:.2f} % on {p['n_test']} "
          f"windows (epochs {p['epochs']}, best {p['best_epoch']})")
    print("  confusion (rows true, columns predicted; "
          + ", ".join(labels.class_name(c) for c in out.bundle.classes) + "):")
    for row in p["confusion_test"]:
        print("   " + " ".join(f"{v:6d}" for v in row))
    for k, s in out.metrics["regression"].items():
        print(f"  rotor {k}: R² {s['r2']:.3f} (paper {s['paper_r2']}), RMSE "
              f"{s['rmse_pct']:.2f} % (paper {s['paper_rmse_pct']} %), mean "
              f"{100 * (1 - s['alpha']):g} % band width {s['mean_width_pct']:.1f} %")
    print(f"  -> {cfg.paths.model_dir}" + (f" (MLflow run {tr.run_id})" if tr.enabled else ""))
    return 0

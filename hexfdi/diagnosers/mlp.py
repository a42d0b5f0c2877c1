"""A small nonlinear classifier (issue 14, variant 4): one hidden layer (tanh) in torch on the
standardised window means, softmax output, the paper's quantifier.

Hyper-parameters (hidden width, L2 weight decay) are chosen on the validation split of the
training scenarios (hexfdi.diagnosers.fitting.scenario_split) by the validation cross-entropy;
each candidate is trained on the balanced windows of the other training scenarios with full-batch
L-BFGS and early stopping on that validation loss, and the chosen candidate *is* the model (no
refit on all scenarios: the early-stopping epoch belongs to that split). Simplification: the
grid is small (``params.hidden`` × ``params.weight_decay``, 6 fits) to fit the session's CPU.
Decisions are evaluated in numpy (hexfdi.diagnosers.base.MLP), float64 as trained.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
import torch

from hexfdi.diagnosers import base, fitting


def _train(Xl: np.ndarray, yl: np.ndarray, Xv: np.ndarray, yv: np.ndarray, K: int,
           hidden: int, wd: float, seed: int, max_epochs: int = 300, patience: int = 15
           ) -> tuple[dict[str, Any], float, int]:
    """One candidate: (classifier dict, best validation loss, its epoch)."""
    from hexfdi.models.perceptron import fit_scaler

    sc = fit_scaler(Xl)
    xl = torch.as_tensor(sc.transform(Xl))
    xv = torch.as_tensor(sc.transform(Xv))
    tl, tv = torch.as_tensor(yl), torch.as_tensor(yv)
    threads = torch.get_num_threads()
    torch.set_num_threads(1)  # tiny model: threads only add synchronisation (perceptron.py)
    try:
        with torch.random.fork_rng(devices=[]):
            torch.manual_seed(seed)
            net = torch.nn.Sequential(torch.nn.Linear(Xl.shape[1], hidden, dtype=torch.float64),
                                      torch.nn.Tanh(),
                                      torch.nn.Linear(hidden, K, dtype=torch.float64))
        loss_fn = torch.nn.CrossEntropyLoss()
        opt = torch.optim.LBFGS(net.parameters(), lr=1.0, max_iter=20, history_size=20,
                                line_search_fn="strong_wolfe")

        def objective() -> torch.Tensor:
            opt.zero_grad()
            w = sum((p ** 2).sum() for n, p in net.named_parameters() if n.endswith("weight"))
            loss = loss_fn(net(xl), tl) + 0.5 * wd * w
            loss.backward()
            return loss

        best, best_state, best_epoch, wait = float("inf"), None, 0, 0
        for epoch in range(1, max_epochs + 1):
            opt.step(objective)
            with torch.no_grad():
                lv = float(loss_fn(net(xv), tv))
            if lv < best * (1 - 1e-9):
                best, best_epoch, wait = lv, epoch, 0
                best_state = {k: v.clone() for k, v in net.state_dict().items()}
            else:
                wait += 1
                if wait >= patience:
                    break
        net.load_state_dict(best_state)
    finally:
        torch.set_num_threads(threads)
    sd = {k: v.numpy().tolist() for k, v in net.state_dict().items()}
    clf = {"kind": "mlp", "features": "raw", "activation": "tanh", "mean": sc.mean.tolist(),
           "scale": sc.scale.tolist(), "w1": sd["0.weight"], "b1": sd["0.bias"],
           "w2": sd["2.weight"], "b2": sd["2.bias"]}
    return clf, best, best_epoch


class MLPMethod:
    name = "mlp"

    def fit(self, table: Any, params: Mapping[str, Any], ctx: base.FitContext) -> dict[str, Any]:
        fit_m, val_m = fitting.scenario_split(table, ctx.seed)
        Xl, yl = fitting.xy(fitting.rebalance(table[fit_m], ctx.seed))
        Xv, yv = fitting.xy(table[val_m], balanced=False)
        yl, yv = fitting.class_index(yl, ctx.classes), fitting.class_index(yv, ctx.classes)
        trials = []
        for h in params.get("hidden", (8, 16, 32)):
            for wd in params.get("weight_decay", (1e-4, 1e-3)):
                clf, lv, ep = _train(Xl, yl, Xv, yv, len(ctx.classes), int(h), float(wd),
                                     ctx.seed)
                trials.append({"hidden": int(h), "weight_decay": float(wd), "val_loss": lv,
                               "best_epoch": ep, "clf": clf})
        best = min(trials, key=lambda r: r["val_loss"])
        quant = fitting.poly_from_bundle(ctx.paper_bundle(table))
        sel = [{k: v for k, v in r.items() if k != "clf"} for r in trials]
        return base.document(self.name, ctx, best["clf"], quant,
                             extra={"selection": sel, "chosen": {"hidden": best["hidden"],
                                                                  "weight_decay":
                                                                      best["weight_decay"]},
                                    "n_fit_windows": int(yl.size),
                                    "n_val_windows": int(yv.size)})


METHOD = MLPMethod()

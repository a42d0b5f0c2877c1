"""``allocation``: the paper's perceptron and line, with the line fitted in the degradation that
the vehicle's own thrust allocation predicts from the normalised strain x, not in x itself
(issue 14, variant 5: "a transform argued from the physics").

Why x(d) is S-shaped (issue 14 measured it on the default study: the steady-state x of the
rotor-1 test records is 0.175, 0.263, 0.355, 0.596, 0.733, 0.853 at d = 0.2, 0.3, 0.4, 0.6, 0.7,
0.8, so x − d runs from −0.045 to +0.053). In steady hover of the hexacopter:

1. the mixer is linear in rotor *speed*, Ω_cmd = M c with the columns 1, −sin β_i, cos β_i, s_i
   (hexfdi/sim/airframe.py ``mixer_matrix``, β_i = (i − 1)·60°, s_i = ±1 alternating);
2. the fault multiplies the commanded speed, Ω_k = (1 − d)·Ω_cmd,k (hexfdi/sim/fault.py);
3. thrust and torque go as Ω² (blade-element hover), and the booms carry the thrust alone
   (sim.boom.tip_loads = thrust), so ε_i ∝ T_i and x = (μ_ε − ε_k)/μ_ε = 1 − T_k/T̄;
4. the closed loop settles where the realised thrust balances the weight and the realised roll,
   pitch and yaw moments vanish, whatever its gains.

By the symmetry about the axis through rotor k and its opposite k', the balance has Ω_k = Ω_k'
= a and the four others at b (the moments then cancel pairwise, yaw too: s_k = −s_k'). The
commands (a/(1 − d), b, b, a, b, b) must lie in the range of M, whose orthogonal complement on
the hexagon is spanned by cos 2β and sin 2β; the cos 2β condition reads a/(1 − d) + a − 2b = 0,
so

    r = a/b = 2(1 − d)/(2 − d)                   (speed ratio, faulty to healthy rotor)
    x(d) = 1 − 6a²/(2a² + 4b²) = 2(1 − r²)/(2 + r²)

(``steady_x``; checked against a numerical solution of the four balance equations with the
package's own mixer, tests/diagnosers/test_allocation.py). It is S-shaped about x = d:
x − d = −0.050, −0.060, −0.059, −0.021, +0.011, +0.042 at d = 0.2, 0.3, 0.4, 0.6, 0.7, 0.8 — the
shape and size the records show. Had the fault scaled the thrust instead (T_k = (1 − d)·T_cmd,k),
x(d) would bend far more (x = 0.17 at d = 0.4, 0.52 at d = 0.8): the paper's straight line
fits because its degradation acts on speed. Its inverse, z(x) = 2(1 − r)/(2 − r) with
r² = 2(1 − x)/(2 + x) (``hexfdi.diagnosers.base.allocation_degradation``), has no free
parameter; this method fits the paper's line d̂ = β₁ + β₂ z with the paper's Scheffé observation
band (same α) on every training fault window.

Chosen on the training scenarios only, by leaving one degradation level out (as the quad and
huber rows, hexfdi/diagnosers/quantifiers.py): on the default study's feature table the line in
z has a held-out-level RMSE of 4.42 / 4.72 / 4.07 % for rotors 1 / 2 / 6 against 9.25 / 9.22 /
8.87 % for the paper's line in x (the fit's ``selection`` rows repeat it for each study). It was
not looked up on the test grid.

Simplifications, stated: hover symmetry (in forward flight the healthy rotors differ and the
healthy x_k is not 0 — the line's intercept and slope absorb the mean offset; the scatter
with flight state stays), no saturation (a heavy fault at high weight drives the faulty
rotor's command to omega_max, and the re-allocating mixer leaves the symmetric solution), T ∝ Ω²
exactly (the inflow makes the BET thrust slightly steeper: the records' x sits 0.01–0.03
above ``steady_x`` at d ≤ 0.4). Near d = 1, x(d) is flat (x ≈ 1 − 6(1 − d)²), so z amplifies
the scatter of x there: the band, constant in z, is the paper's homoscedastic band.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from hexfdi.config import ConfigError
from hexfdi.diagnosers import base, fitting
from hexfdi.diagnosers.quantifiers import level_folds


def steady_x(d: Any) -> np.ndarray:
    """x(d) of a steadily hovering hexacopter with rotor speed degraded by d (module docstring)."""
    d = np.asarray(d, dtype=np.float64)
    r = 2.0 * (1.0 - d) / (2.0 - d)  # Ω_k/Ω_other from the mixer's range (cos 2β condition)
    return 2.0 * (1.0 - r * r) / (2.0 + r * r)  # 1 − T_k/T̄ with T ∝ Ω²


def z_of(x: np.ndarray) -> np.ndarray:
    """allocation_degradation over an array of x."""
    return np.array([base.allocation_degradation(v) for v in np.asarray(x, np.float64)])


def held_out_level_rmse(u: np.ndarray, y: np.ndarray) -> float:
    """RMSE of a straight line in u over every degradation level, each predicted by the line
    fitted on the other levels' windows."""
    sq = []
    for _level, held in level_folds(y):
        beta = fitting.fit_poly(u[~held], y[~held], 1)["beta"]
        sq.append((fitting.vander(u[held], 1) @ np.asarray(beta) - y[held]) ** 2)
    return float(np.sqrt(np.mean(np.concatenate(sq))))


class Allocation:
    name = "allocation"

    def fit(self, table: Any, params: Mapping[str, Any], ctx: base.FitContext) -> dict[str, Any]:
        n = int(ctx.cfg.sim.vehicle.n_rotors)
        if n != 6:  # x(d) is derived for the hexagon's mixer (module docstring)
            raise ConfigError(f"model.name = 'allocation' needs the hexacopter's 6 rotors, got "
                              f"sim.vehicle.n_rotors = {n}; use model=paper for this vehicle")
        alpha = float(ctx.cfg.model.regression.alpha)
        rotors, sel = {}, []
        for k in ctx.classes.rotors:
            x, y = fitting.rotor_xy(table, k)
            z = z_of(x)
            rotors[str(k)] = fitting.fit_poly(z, y, 1, alpha)
            sel += [{"rotor": int(k), "input": name, "val_rmse": held_out_level_rmse(u, y)}
                    for name, u in (("x", x), ("z", z))]
        paper = ctx.paper_bundle(table)
        return base.document(self.name, ctx, fitting.linear_from_bundle(paper),
                             {"kind": "poly_allocation", "rotors": rotors},
                             extra={"selection": sel})


METHOD = Allocation()

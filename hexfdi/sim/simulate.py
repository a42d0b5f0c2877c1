"""simulate(cfg) → pandas.DataFrame: one scenario's record (the ``hexfdi simulate`` stage that
writes it is hexfdi/stages/simulate.py).

The record (architecture.md "Simulation record") is sampled at ``sim.sensors.fs``: t_k = k/fs,
k = 1 … duration·fs, each sample the block mean over (t_k − 1/fs, t_k] of the full-rate signals
(``sim.sensors.anti_alias = block_mean``; ``none`` samples at t_k), accumulated inside the njit
loop, then sensor bias and noise are added (hexfdi.sim.sensors) from a stream seeded by
(sim.seed, scenario id). ``fault_active`` is the fault state at t_k. Truth columns are noise-free.

Strain tare (``sim.sensors.tare``, default true): a bridge is zeroed on the ground before flight,
when the boom already carries its own weight and the motor/rotor's. ``ground_tare_strain`` is that
static root strain — booms at rest, level, gravity only (specific force (0, 0, −g) in body axes),
no rotor loads — from boom.py's static modal response; it is subtracted from ``strain_out_k`` and
``strain_in_k`` of the record (before the sensor noise) and of the full-rate frame. So a healthy
boom reads the thrust and hub-moment strain alone, ≈ −T·L·(a/2)/EI, and a failed rotor's boom
(d = 1) reads ≈ 0 as the paper's "δ = 1 ⇒ strain 0" (mission.md §1, Fig. 8) has it. With the
default boom the tare is +10.9 µε out-of-plane and 0 in-plane (gravity has no in-plane part
when level); tare = false gives the untared strains.

The initial state is the trim at the commanded speed and weight (inflow at its steady state,
booms at their static deflection under the trim loads), so a calm healthy record starts steady.
A full-rate, noise-free record of every integrator step (t = 0, dt, …) is returned by
``simulate_detailed`` when ``sim.sensors.full_rate`` is true; the stage then also writes it
next to the record as ``<stem>.full.parquet``.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
import pandas as pd

import hexfdi
from hexfdi.config import ConfigError, SimConfig, sim_params, validate_sim
from hexfdi.sim import boom, pack, state
from hexfdi.sim.airframe import AP_G
from hexfdi.sim.atmosphere import scenario_seed_sequence
from hexfdi.sim.jit import compile_progress
from hexfdi.sim.loop import run_loop
from hexfdi.sim.sensors import SensorParams, apply_sensor_errors


class SimulationDiverged(RuntimeError):  # noqa: N818 - the name the project uses
    """The integration left the finite / divergence-limit range (message: time and state)."""

    def __init__(self, t: float, state: str, value: float, scenario_id: str):
        self.t, self.state, self.value = t, state, value
        super().__init__(f"simulation '{scenario_id}' diverged at t = {t:.4f} s: state {state} = "
                         f"{value:.6g} (non-finite or beyond sim.integrator.divergence_limit)")


class VehicleLost(SimulationDiverged):
    """The vehicle left controlled flight (tilt or altitude error beyond the LOST_* limits)
    while the integration itself stayed finite."""

    def __init__(self, t: float, state: str, value: float, limit: float, unit: str,
                 scenario_id: str):
        self.t, self.state, self.value = t, state, value
        RuntimeError.__init__(self, f"simulation '{scenario_id}' lost control at t = {t:.4f} s: "
                              f"{state} = {value:.3g} {unit} (limit {limit:g} {unit})")


# beyond these a record is no longer controlled flight and must not reach a training or test
# window. The worst controlled excursions measured over the Table 1 grid (severe turbulence,
# complete and 90 % losses, 2–4 kg) are 0.92 rad and 2.5 m (controller.py, "Spin regime").
# The checks run on the fs-rate record (block means); the full-rate frame is cut at the same
# time, so it may hold up to one interval of samples beyond a limit.
LOST_TILT = 1.0  # rad (57°), |φ| or |θ|
LOST_ALTITUDE = 5.0  # m, |altitude − commanded altitude|; and never below the ground (Z > 0)


@dataclass(frozen=True)
class SimResult:
    record: pd.DataFrame  # fs-rate record with sensor errors
    full: pd.DataFrame | None  # full-rate noise-free signals (sensors.full_rate), else None
    pack: pack.ModelPack
    status: str = "ok"  # or the divergence / lost-control message (sim.on_divergence=truncate)


def _as_sim(cfg) -> tuple[SimConfig, str | None]:
    """The sim section as a SimConfig (and the scenario id, if the config has one), validated
    however it was made: composed without validation, or built in Python (the physics
    parameter objects have no range checks of their own, hexfdi.config is the one)."""
    if isinstance(cfg, SimConfig):
        sim, sid = cfg, None
    elif hasattr(cfg, "sim"):
        try:
            sid = str(cfg.scenario.id)
        except Exception:  # noqa: BLE001 - a bare sim section carries no scenario id
            sid = None
        sim = sim_params(cfg)
    else:
        raise ConfigError("simulate() needs a composed config or a SimConfig, got "
                          f"{type(cfg).__name__}")
    validate_sim(sim)
    return sim, sid


def _columns(rows: np.ndarray, columns: list[str],
             tare: tuple[np.ndarray, np.ndarray] | None) -> dict[str, np.ndarray]:
    """The output columns of ``rows`` by name, the ground tare subtracted from the root
    strains (columns are views of ``rows`` unless tared)."""
    data = {name: rows[:, k] for k, name in enumerate(columns)}
    if tare is not None:
        for i in range(len(tare[0])):
            data[f"strain_out_{i + 1}"] = data[f"strain_out_{i + 1}"] - tare[0][i]
            data[f"strain_in_{i + 1}"] = data[f"strain_in_{i + 1}"] - tare[1][i]
    return data


def _frame(t: np.ndarray, data: dict[str, np.ndarray]) -> pd.DataFrame:
    """The record's frame, built once from finished columns (a column assigned to a
    DataFrame one by one costs more than the rest of the post-processing together)."""
    out = {"t": t.astype(np.float64), **data}
    out["fault_active"] = np.asarray(data["fault_active"]) > 0.5
    return pd.DataFrame(out)


def ground_tare_strain(mp: pack.ModelPack) -> tuple[np.ndarray, np.ndarray]:
    """(ε_out (n,), ε_in (n,)): root strains of the n booms at rest on level ground — gravity
    only (f_cg = (0, 0, −g), no body rates) and no rotor loads — at static equilibrium."""
    n_b = mp.boom_geom.shape[0]
    f_cg = np.array([0.0, 0.0, -float(mp.ap[AP_G])])
    Q = np.zeros(boom.N_DM * n_b)
    boom.boom_generalised_forces(np.zeros((n_b, 8)), f_cg, np.zeros(3), np.zeros(3),
                                 mp.boom_geom, mp.boom_modal, Q)
    x = boom.initial_state(Q, mp.boom_modal)  # η = Q/(m ω²), boom.static_modal_response
    eps_out, eps_in = np.zeros(n_b), np.zeros(n_b)
    boom.root_strain(x, mp.boom_modal, eps_out, eps_in)
    return eps_out, eps_in


def _first_lost_sample(rec: np.ndarray, altitude: float, cols: list[str]):
    """(index of the first fs-rate sample beyond a LOST_* limit, (state, value, limit, unit)),
    or (None, None) if the record stays in controlled flight."""
    checks = (("phi", np.abs(rec[:, cols.index("phi")]), LOST_TILT, "rad"),
              ("theta", np.abs(rec[:, cols.index("theta")]), LOST_TILT, "rad"),
              ("altitude error", np.abs(-rec[:, cols.index("Z")] - altitude), LOST_ALTITUDE, "m"),
              ("depth below ground", rec[:, cols.index("Z")], 0.0, "m"))
    first, what = None, None
    for name, v, limit, unit in checks:
        over = np.flatnonzero(v > limit)
        if over.size and (first is None or over[0] < first):
            first, what = int(over[0]), (name, float(v[over[0]]), limit, unit)
    return first, what


def simulate_detailed(cfg, scenario_id: str | None = None, schedule=None,
                      trim=None, tables=None, booms=None) -> SimResult:
    """Run one scenario: ``cfg`` is a composed config (``hexfdi.config.compose``) or a SimConfig.

    ``scenario_id`` defaults to cfg.scenario.id (or "adhoc"); with sim.seed it seeds the
    turbulence and the sensor noise, so the same (seed, id) reproduces the record bit for bit.
    ``schedule`` / ``trim`` / ``tables`` / ``booms``: the controller schedule, the trim point, the
    rotor tables and the packed booms of ``cfg`` when the caller already has them (a batch reuses
    them across scenarios; ``pack.pack_model``).
    """
    sim, sid = _as_sim(cfg)
    sid = scenario_id or sid or "adhoc"
    for problem in hexfdi.blas_pin_problems():  # the record may differ in its last bits
        warnings.warn(f"hexfdi simulate: {problem}; import hexfdi first for reproducible "
                      "records", RuntimeWarning, stacklevel=2)
    with compile_progress(run_loop):  # a line on stderr while numba compiles (cold)
        mp = pack.pack_model(sim, sid, schedule=schedule, trim=trim, tables=tables, booms=booms)
        rec, full, (code, step, idx, value) = pack.run_pack(mp)
    fs = float(sim.sensors.fs)
    status = "ok"
    lost: SimulationDiverged | None = None
    n_keep = rec.shape[0]
    n_block = int(mp.opts[state.LO_N_BLOCK])  # integrator steps per output interval
    if code != 0:
        name = mp.names[idx] if 0 <= idx < len(mp.names) else f"state[{idx}]"
        lost = SimulationDiverged(step * mp.dt, name, float(value), sid)
        # the whole output intervals whose samples (steps k·n_block + 1 … (k+1)·n_block) all
        # precede the diverged state y_step
        n_keep = max(0, min(mp.n_records, (step - 1) // n_block))
    # a loss of control before (or without) a numerical divergence: the first sample beyond
    # LOST_TILT / LOST_ALTITUDE ends the controlled record
    cols = mp.output_columns
    k_lost, what = _first_lost_sample(rec[:n_keep], float(sim.flight.altitude), cols)
    if k_lost is not None:
        name, value, limit, unit = what
        lost = VehicleLost((k_lost + 1) / fs, name, value, limit, unit, sid)
        n_keep = k_lost
    if lost is not None:
        if sim.on_divergence != "truncate" or n_keep == 0:
            raise lost
        rec = rec[:n_keep]
        # the full-rate frame (rows t = 0, dt, …) ends with the record's last sample
        full = None if full is None else full[:n_keep * n_block + 1]
        status = str(lost)
    t = np.arange(1, rec.shape[0] + 1) / fs
    tare = ground_tare_strain(mp) if sim.sensors.tare else None
    data = _columns(rec, cols, tare)
    seed = int(scenario_seed_sequence(int(sim.seed), sid, "sensors").generate_state(1)[0])
    sensed = cols[:state.n_sensor_outputs(mp.n_rotors)]
    data.update(apply_sensor_errors({c: data[c] for c in sensed},
                                    SensorParams.from_config(sim.sensors), seed))
    truth = _frame(t, data)
    full_df = None
    if full is not None:
        full_df = _frame(np.arange(full.shape[0]) * mp.dt, _columns(full, cols, tare))
    return SimResult(truth, full_df, mp, status)


def simulate(cfg, scenario_id: str | None = None) -> pd.DataFrame:
    """The fs-rate record of one scenario (architecture.md columns; float64 here, float32 on
    disk). Raises ``SimulationDiverged`` naming the time and the state that blew up."""
    return simulate_detailed(cfg, scenario_id).record

"""The coupled multicopter model under its former single-module name: re-exports of the modules
it was split into, for callers (tests, benchmarks, notebooks) written against
``hexfdi.sim.model``. New code imports the concern it needs:

    state.py         state vector / output row layouts, loop options, the kernels' array groups
    dynamics.py      vehicle right-hand side (rigid body, motors, inflow, rotor loads), Jacobian
    integrators.py   Rosenbrock-W tableaux and stage step, RK4 bound, stiffness estimates
    loop.py          the njit time loop
    quasi_steady.py  steady-inflow vehicle for trim, linearisation and the initial state
    pack.py          SimConfig → ModelPack, run_pack
"""

from hexfdi.sim.dynamics import vehicle_jacobian, vehicle_rhs
from hexfdi.sim.integrators import (
    JAC_OMEGA_TOL,
    JAC_VHUB_TOL,
    N_JAC_DEFAULT,
    RK4_STABLE_RADIUS,
    ROSW_DEFAULT,
    ROSW_EXPLICIT_MARGIN,
    ROSW_METHODS,
    RW_GAMMA,
    RW_HEAD,
    RW_S,
    explicit_stability_radius,
    inflow_stiffness,
    invert_stage_matrices,
    rk4_substeps,
    rosw_substep,
    rosw_substeps,
    rosw_tableau,
    slow_stiffness,
)
from hexfdi.sim.loop import run_loop
from hexfdi.sim.pack import (
    METHODS,
    ModelPack,
    pack_model,
    rhs_evaluations,
    run_pack,
    run_pack_stats,
)
from hexfdi.sim.quasi_steady import (
    QuasiSteadyVehicle,
    momentum_inflow_guess,
    rotor_tables,
    steady_rotor,
    steady_vehicle,
    total_loads,
)
from hexfdi.sim.state import (
    CMD_PSI,
    CMD_T_CHANGE,
    CMD_U0,
    CMD_U1,
    CMD_V,
    CMD_Z,
    I_OMEGA,
    LO_ALPHA,
    LO_BLOCK_MEAN,
    LO_BOOM_THRUST,
    LO_FULL,
    LO_LIMIT,
    LO_METHOD,
    LO_N_BLOCK,
    LO_N_CTRL,
    LO_N_JAC,
    LO_N_STEPS,
    LO_N_SUB,
    LO_TWO_WAY,
    LO_VEL_AIR,
    METHOD_RK4,
    METHOD_ROSW,
    N_HUB_LOADS,
    N_LO,
    N_RB,
    BoomArrays,
    ControlArrays,
    Disturbances,
    RotorArrays,
    RunArrays,
    VehicleArrays,
    inflow_offset,
    n_outputs,
    n_sensor_outputs,
    out_offsets,
    output_columns,
    state_names,
)

__all__ = [
    "BoomArrays", "CMD_PSI", "CMD_T_CHANGE", "CMD_U0", "CMD_U1", "CMD_V", "CMD_Z",
    "ControlArrays", "Disturbances", "I_OMEGA", "JAC_OMEGA_TOL", "JAC_VHUB_TOL", "LO_ALPHA",
    "LO_BLOCK_MEAN", "LO_BOOM_THRUST", "LO_FULL", "LO_LIMIT", "LO_METHOD", "LO_N_BLOCK",
    "LO_N_CTRL", "LO_N_JAC", "LO_N_STEPS", "LO_N_SUB", "LO_TWO_WAY", "LO_VEL_AIR", "METHODS",
    "METHOD_RK4", "METHOD_ROSW", "ModelPack", "N_HUB_LOADS", "N_JAC_DEFAULT", "N_LO", "N_RB",
    "QuasiSteadyVehicle", "RK4_STABLE_RADIUS", "ROSW_DEFAULT", "ROSW_EXPLICIT_MARGIN",
    "ROSW_METHODS", "RW_GAMMA", "RW_HEAD", "RW_S", "RotorArrays", "RunArrays", "VehicleArrays",
    "explicit_stability_radius", "inflow_offset", "inflow_stiffness", "invert_stage_matrices",
    "momentum_inflow_guess", "n_outputs", "n_sensor_outputs", "out_offsets", "output_columns",
    "pack_model", "rhs_evaluations", "rk4_substeps", "rosw_substep", "rosw_substeps",
    "rosw_tableau", "rotor_tables", "run_loop", "run_pack", "run_pack_stats", "slow_stiffness",
    "state_names", "steady_rotor", "steady_vehicle", "total_loads", "vehicle_jacobian",
    "vehicle_rhs",
]

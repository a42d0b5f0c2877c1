# Rosenbrock-W step: inflow states linearly implicit, rigid body and motors explicit; booms
# advanced exactly (ZOH). One step per dt: ROS34PW2 4 rotor evaluations (default), ROS3Pw 3
# (sim.integrator.rosw_tableau=ros3pw; order 2 with our W, hexfdi/sim/integrators.py; its cost at
# 2-5 ms against RK4: benchmarks/bench_numerics.py, docs/timings.md).
defaults:
  - base_integrator
  - _self_
method: rosw
dt: 0.002

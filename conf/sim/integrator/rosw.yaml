# Rosenbrock-W step: inflow states linearly implicit, rigid body and motors explicit; booms
# advanced exactly (ZOH). One step per dt: ROS34PW2 4 rotor evaluations, ROS3Pw 3 (order 2 with
# our W, hexfdi/sim/integrators.py). The tableau, step, quadrature and controller rate of the
# default come from conf/sim/numerics/ (fast: ROS3Pw at 4 ms; reference: ROS34PW2 at 2 ms, the
# values below and the schema's); their cost against RK4: benchmarks/bench_numerics.py,
# docs/timings.md.
defaults:
  - base_integrator
  - _self_
method: rosw
dt: 0.002

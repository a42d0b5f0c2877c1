# @package sim
# The reference-grade numerics (the default until issue 19's decision, docs/timings.md):
# Rosenbrock-W ROS34PW2 at a 2 ms step (4 rotor evaluations per step), 8 x 12 blade-element
# points per rotor, the controller at 500 Hz. Every record and report made before that decision
# used these; with sim/integrator=rk4 it is the explicit RK4 reference of
# benchmarks/bench_numerics.py. About 2.1x slower than the default (sim/numerics=fast).
integrator:
  rosw_tableau: ros34pw2
  dt: 0.002
controller:
  rate: 500.0
rotor:
  n_radial: 8
  n_azimuth: 12

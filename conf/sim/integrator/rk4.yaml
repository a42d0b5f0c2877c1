# Reference: fixed-step RK4 with automatic sub-steps for the stiff inflow; booms exact (ZOH).
# The default numerics (conf/sim/numerics/fast.yaml) set dt to 4 ms after this file: the
# explicit reference of benchmarks/bench_numerics.py is sim/numerics=reference sim/integrator=rk4.
defaults:
  - base_integrator
  - _self_
method: rk4
dt: 0.002

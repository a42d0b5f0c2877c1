# @package sim
# Cheaper numerics for quick iteration (issue 19): Rosenbrock-W ROS3Pw at a 4 ms step (3 rotor
# evaluations per step instead of ROS34PW2's 4 at 2 ms), 8 × 8 blade-element points per rotor
# instead of 8 × 12, the controller at 250 Hz (a whole number of steps per control period). The
# Dryden turbulence keeps its 2 ms grid (sim.turbulence.noise_dt), so a record flies through the
# same weather as with the default numerics. Not the default: on the heaviest training case
# (90 % loss of rotor 2 at 8 m/s, 4 kg) its 10 Hz root strain differs from the reference RK4 by
# up to 1.45 sigma_n and its 1 s window means by 1.18 of their noise floor
# (benchmarks/bench_numerics.py; figures and the study it gives: docs/timings.md).
integrator:
  method: rosw
  rosw_tableau: ros3pw
  dt: 0.004
controller:
  rate: 250.0
rotor:
  n_azimuth: 8

# @package sim
# The default numerics (issue 19): Rosenbrock-W ROS3Pw at a 4 ms step (3 rotor evaluations per
# step instead of ROS34PW2's 4 at 2 ms), 8 x 8 blade-element points per rotor instead of 8 x 12,
# the controller at 250 Hz (a whole number of steps per control period). The Dryden turbulence
# keeps its 2 ms grid (sim.turbulence.noise_dt), so a record flies through the same weather as
# with sim/numerics=reference. Against the RK4 reference, on the training cases measured, the
# rms change of the 10 Hz root strain is at most 0.29 sigma_n (0.62 sigma_n on an ad hoc
# complete rotor loss) and of the 1 s window means at most 0.30 (0.48) of their noise floor;
# the largest single sample differs by 1.45 sigma_n, at a 90 % loss's onset
# (benchmarks/bench_numerics.py; the criterion and every variant: docs/timings.md).
# 8 azimuth stations are fewer than physics-reference.md's 12-24 (its quadrature item, [E]): the
# steady loads stay within 0.03 % (T, Q) and 0.3 % (hub moment) of a dense 24 x 48 grid at 8 m/s,
# as with 12 (benchmarks/bench_rotor.py); the dynamic cost is the strain figures above.
# At 4 ms an output rate must divide 250 Hz: sim.sensors.fs = 10, 25, 50, 125 Hz, ... (not 20 or
# 100 Hz: those need a 2 ms step, e.g. sim/numerics=reference).
# It leaves sim.integrator.method alone: sim/integrator=rk4 runs RK4 at this step and quadrature
# (the explicit reference is sim/numerics=reference sim/integrator=rk4).
integrator:
  rosw_tableau: ros3pw
  dt: 0.004
controller:
  rate: 250.0
rotor:
  n_radial: 8
  n_azimuth: 8

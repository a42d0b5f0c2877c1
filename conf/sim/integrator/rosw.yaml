# Rosenbrock-W step: inflow states linearly implicit, rigid body and motors explicit; booms
# advanced exactly (ZOH). One step per dt: ROS34PW2 4 rotor evaluations (default), ROS3Pw 3
# (sim.integrator.rosw_tableau=ros3pw; less accurate, hexfdi/sim/model.py).
defaults:
  - base_integrator
  - _self_
method: rosw
dt: 0.002

# The reference hexacopter of the study (mission.md §1).
defaults:
  - base_sim
  - vehicle: hexacopter
  - rotor: apc10x47
  - boom: aluminium_square
  - controller: lqr_scheduled
  - turbulence: none
  - gust: none
  - fault: none
  - sensors: default
  - integrator: rosw
  - numerics: fast     # step, tableau, quadrature, controller rate; sim/numerics=reference: the
                       # numerics before issue 19 (conf/sim/numerics/, docs/timings.md)
  - _self_

flight:
  speed: 6.0
  weight: 3.0
  altitude: 5.0
  heading: 0.0
duration: 30.0
seed: 0

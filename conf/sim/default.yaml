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
  - numerics: null     # sim/numerics=fast: cheaper step and quadrature (conf/sim/numerics/)
  - _self_

flight:
  speed: 6.0
  weight: 3.0
  altitude: 5.0
  heading: 0.0
duration: 30.0
seed: 0

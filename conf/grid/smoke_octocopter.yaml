# The smoke grid (conf/grid/smoke.yaml) flown by the octocopter (conf/sim/vehicle/octocopter.yaml)
# with every rotor a fault class: the generality check of issue 15 (a vehicle and a class set
# are config, not code). Run it with the study-level selections the grid cannot carry:
#   snakemake -j2 all --config grid=smoke_octocopter study=octo-smoke \
#       'overrides=[sim/vehicle=octocopter,model.regression.rotors=[1,2,3,4,5,6,7,8]]'
defaults:
  - smoke
  - _self_
name: smoke_octocopter
blocks:
  - phase: train
    health: healthy
    speeds: [6]
    weights: [3]
    duration: 4
    label: modeled
  - phase: train
    health: gust
    speeds: [6]
    weights: [3]
    duration: 4
    gust_directions:
      - [5.0, 5.0, 5.0]
    label: modeled
  - phase: train
    health: fault
    speeds: [6]
    weights: [3]
    duration: 5
    rotors: [1, 2, 3, 4, 5, 6, 7, 8]
    degradations: [0.3, 0.8]
    label: modeled
  - phase: test
    health: healthy
    speeds: [6.5]
    weights: [3.5]
    duration: 4
    label: unmodeled
  - phase: test
    health: fault
    speeds: [6]
    weights: [3]
    duration: 5
    rotors: [1, 2, 3, 4, 5, 6, 7, 8]
    degradations: [0.6]
    label: modeled

# Table 1 with every rotor a fault class (issue 14, "every rotor as a class"): the 754 scenarios
# of conf/grid/table1.yaml, copied block for block (same ids, seeds and overrides, so their records
# are the ones already in results/sims/), followed by rotors 3, 4 and 5 at exactly Table 1's fault
# levels, flight states, durations and phases: 3 x (45 train x 50 s + 105 + 40 test x 30 s) =
# 570 new scenarios (135 train, 435 test; 19,800 simulated seconds). Their ids
# (train-fault-r3-d50-v6-m3, ...) are new, so their seeds (sha256 of the grid seed and the id)
# collide with none of Table 1's. The new blocks come last so that no block index of Table 1 moves.
# Keep the first nine blocks (Table 1 and its figure block) equal to table1.yaml (tests/diagnosers/test_every_rotor_grid.py checks it).
# Train the 7-class problem on it with model.regression.rotors=[1,2,3,4,5,6] (hexfdi/labels.py:
# the class set is healthy + the rotors that have a quantifier).
defaults:
  - base_grid
  - _self_
name: table1_every_rotor
seed: 2022
blocks:
  # ---------------- training (198 scenarios, 7,980 s)
  - phase: train                       # 15 × 50 s
    health: healthy
    speeds: [4, 5, 6, 7, 8]
    weights: [2, 3, 4]
    turbulence: severe
    duration: 50
    label: modeled
  - phase: train                       # 3·2·8 = 48 × 10 s; 5(±i ±j ±k): |v| = 8.66 m/s
    health: gust
    speeds: [4, 6, 8]
    weights: [2, 4]
    turbulence: severe
    duration: 10
    gust_directions:                   # floats (nested lists are not coerced); no gust_magnitudes: each vector is the gust itself
      - [5.0, 5.0, 5.0]
      - [5.0, 5.0, -5.0]
      - [5.0, -5.0, 5.0]
      - [5.0, -5.0, -5.0]
      - [-5.0, 5.0, 5.0]
      - [-5.0, 5.0, -5.0]
      - [-5.0, -5.0, 5.0]
      - [-5.0, -5.0, -5.0]
    label: modeled
  - phase: train                       # 15·3·3 = 135 × 50 s
    health: fault
    speeds: [4, 5, 6, 7, 8]
    weights: [2, 3, 4]
    turbulence: severe
    duration: 50
    rotors: [1, 2, 6]
    degradations: [0.1, 0.5, 0.9]
    label: modeled
  # ---------------- test (554 scenarios, 14,700 s)
  - phase: test                        # 8 × 30 s
    health: healthy
    speeds: [4.5, 5.5, 6.5, 7.5]
    weights: [2.5, 3.5]
    turbulence: severe
    duration: 30
    label: unmodeled
  - phase: test                        # 15 × 30 s
    health: healthy
    speeds: [4, 5, 6, 7, 8]
    weights: [2, 3, 4]
    turbulence: light
    duration: 30
    label: modeled
  - phase: test                        # 8·2·6 = 96 × 10 s: 5 and 10 m/s along ±i, ±j, ±k
    health: gust
    speeds: [4.5, 5.5, 6.5, 7.5]
    weights: [2.5, 3.5]
    turbulence: severe
    duration: 10
    gust_magnitudes: [5, 10]
    gust_directions:
      - [1.0, 0.0, 0.0]
      - [-1.0, 0.0, 0.0]
      - [0.0, 1.0, 0.0]
      - [0.0, -1.0, 0.0]
      - [0.0, 0.0, 1.0]
      - [0.0, 0.0, -1.0]
    label: unmodeled
  - phase: test                        # 15·3·7 = 315 × 30 s
    health: fault
    speeds: [4, 5, 6, 7, 8]
    weights: [2, 3, 4]
    turbulence: severe
    duration: 30
    rotors: [1, 2, 6]
    degradations: [0.2, 0.3, 0.4, 0.6, 0.7, 0.8, 1.0]
    label: modeled
  - phase: test                        # 8·3·5 = 120 × 30 s
    health: fault
    speeds: [4.5, 5.5, 6.5, 7.5]
    weights: [2.5, 3.5]
    turbulence: severe
    duration: 30
    rotors: [1, 2, 6]
    degradations: [0.2, 0.4, 0.6, 0.8, 1.0]
    label: unmodeled
  # ---------------- figure only (2 scenarios, 20 s): never scored in Table 4 (hexfdi/report)
  - phase: figure                      # Fig. 12a: the paper's 5(−i −j +k) gust at an unmodeled state
    health: gust
    speeds: [5.5]
    weights: [2.5]
    turbulence: severe
    duration: 10
    gust_directions:                   # both readings of the paper's vector (sim.gust.direction is
      - [5.0, 5.0, -5.0]               # where the air moves): reversed, the report's convention,
      - [-5.0, -5.0, 5.0]              # and as written (issue 13, hypothesis 2)
    label: unmodeled
  # ---------------- rotors 3, 4, 5 at Table 1's fault levels (appended: no Table 1 index moved)
  - phase: train                       # 15·3·3 = 135 × 50 s
    health: fault
    speeds: [4, 5, 6, 7, 8]
    weights: [2, 3, 4]
    turbulence: severe
    duration: 50
    rotors: [3, 4, 5]
    degradations: [0.1, 0.5, 0.9]
    label: modeled
  - phase: test                        # 15·3·7 = 315 × 30 s
    health: fault
    speeds: [4, 5, 6, 7, 8]
    weights: [2, 3, 4]
    turbulence: severe
    duration: 30
    rotors: [3, 4, 5]
    degradations: [0.2, 0.3, 0.4, 0.6, 0.7, 0.8, 1.0]
    label: modeled
  - phase: test                        # 8·3·5 = 120 × 30 s
    health: fault
    speeds: [4.5, 5.5, 6.5, 7.5]
    weights: [2.5, 3.5]
    turbulence: severe
    duration: 30
    rotors: [3, 4, 5]
    degradations: [0.2, 0.4, 0.6, 0.8, 1.0]
    label: unmodeled

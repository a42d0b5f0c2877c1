# Table 1 plus training-set augmentation of the healthy class with more gust directions and
# magnitudes (issue 14, item 6): the 754 scenarios of conf/grid/table1.yaml copied block for block
# (same ids, seeds and overrides: their records are reused from results/sims/; the test grid is
# untouched), then one extra *training* gust block. Its directions are the 12 face diagonals of
# the cube, (±1, ±1, 0), (±1, 0, ±1), (0, ±1, ±1) normalised: between Table 1's 8 training
# cube diagonals and not the test grid's 6 axis directions (so the test gusts stay unseen
# directions); its magnitudes 4 and 12 m/s bracket the test's 5 and 10 m/s and Table 1's
# 8.66 m/s training gusts; 2 modeled flight states (4 and 8 m/s at 3 kg) in severe turbulence,
# 10 s records as Table 1's gusts: 2·12·2 = 48 records, 480 simulated seconds. Not chosen by
# any score (the choice is stated here before any run). Keep the first nine blocks equal to
# table1.yaml (tests/diagnosers/test_every_rotor_grid.py checks it).
defaults:
  - base_grid
  - _self_
name: table1_gust_aug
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
  # ---------------- augmentation: extra training gusts of the healthy class (appended)
  - phase: train                       # 2·12·2 = 48 × 10 s: 4 and 12 m/s along the face diagonals
    health: gust
    speeds: [4, 8]
    weights: [3]
    turbulence: severe
    duration: 10
    gust_magnitudes: [4, 12]
    gust_directions:                   # unit length after normalisation (hexfdi/scenarios.py)
      - [1.0, 1.0, 0.0]
      - [1.0, -1.0, 0.0]
      - [-1.0, 1.0, 0.0]
      - [-1.0, -1.0, 0.0]
      - [1.0, 0.0, 1.0]
      - [1.0, 0.0, -1.0]
      - [-1.0, 0.0, 1.0]
      - [-1.0, 0.0, -1.0]
      - [0.0, 1.0, 1.0]
      - [0.0, 1.0, -1.0]
      - [0.0, -1.0, 1.0]
      - [0.0, -1.0, -1.0]
    label: modeled

# The fidelity study of issue 13: one study per variant, one row of reports/fidelity/table.csv.
# Read by hexfdi/report/fidelity.py (not a Hydra config group: nothing here enters a composed
# config). Each variant becomes the study `fid-<name>`:
#   snakemake -j2 all --config study=fid-<name> 'overrides=[...]'
# Every override list is validated by composing it (hexfdi.config.compose) before anything runs,
# so a wrong key or value fails at once with one line naming the variant and the key.
# Variants that leave the composed `sim` section unchanged (training-only: features.*, model.*)
# reuse the baseline's records through the shared store results/sims/ (workflow/rules/common.smk):
# their dry run plans no simulate job.
#
# Two series, each variant one change against its base, every base spelled out:
# - on the defaults before the H5 decision (sim.boom.tip_loads=all: hub loads on the booms):
#   baseline, h1, h2, h3-lqr-soft, h4, h7 (measured at commit 926652b);
# - on the decided defaults (sim.boom.tip_loads=thrust, the default since H5 was decided; the
#   study of reports/default/ until issue 19 changed its numerics): h5 itself, h3-lqr-stiff,
#   h3-pid, h6;
# and the combinations h1h2 (first series) and h1h5.
# Every variant but h8 spells out sim/numerics=reference: the default numerics when they ran,
# before issue 19 made sim/numerics=fast the default (docs/timings.md); h8 compares the two.
# That override changed every variant's store keys: a rerun simulates again (bit for bit the
# committed rows' records) unless it adopts equal-config records (below).
# (The store key hashes the override strings: a rerun of the first series simulates again under
# the spelled-out base; `snakemake -j1 adopt_records --config study=<fid-x> adopt_from=<study>`
# takes equal-config records instead.)
#
# Fields: name (folder-safe: [a-z0-9][a-z0-9_-]*), hypothesis (0 = baseline, 1-7 = issue 13's
# numbering, 8 = the numerics of issue 19: is any of the gap a numerical artefact, and what does
# cheaper numerics cost), overrides (Hydra overrides of the study), description (one line).
variants:
  - name: baseline
    hypothesis: 0
    overrides: [sim/numerics=reference, sim.boom.tip_loads=all]
    description: the defaults before the H5 decision (turbulence length scales from the altitude and wingspan, ground-speed loops, scheduled LQR, hub loads on the booms)
  - name: h1-length-0p6096
    hypothesis: 1
    overrides: [sim/numerics=reference, sim.boom.tip_loads=all, sim.turbulence.scale_length_override=0.6096]
    description: the paper's "length scale 0.6096 m" read literally as L_u = L_v = L_w; hub loads on the booms (the defaults before H5)
  - name: h2-air-reference
    hypothesis: 2
    overrides: [sim/numerics=reference, sim.boom.tip_loads=all, sim.controller.velocity_reference=air]
    description: horizontal speed loops on the air-relative body velocity (altitude and climb rate inertial); hub loads on the booms (the defaults before H5)
  - name: h3-lqr-soft
    hypothesis: 3
    overrides: [sim/numerics=reference, sim.boom.tip_loads=all, sim/controller=lqr_soft]
    description: softer LQR weighting (loop bandwidths about x0.5); hub loads on the booms (the defaults before H5)
  - name: h3-lqr-stiff
    hypothesis: 3
    overrides: [sim/numerics=reference, sim.boom.tip_loads=thrust, sim/controller=lqr_stiff]
    description: stiffer LQR weighting (loop bandwidths about x2); on the decided defaults (thrust-only booms, H5)
  - name: h3-pid
    hypothesis: 3
    overrides: [sim/numerics=reference, sim.boom.tip_loads=thrust, sim/controller=pid]
    description: the McKay-Niemiec-Gandhi PID cascade (attitude PD, u/v PI, altitude and heading PID) instead of the LQR; on the decided defaults (thrust-only booms, H5)
  - name: h4-inflow-other
    hypothesis: 4
    overrides: [sim/numerics=reference, sim.boom.tip_loads=all, sim.rotor.inflow_form=linv_v]
    description: the other Peters-He ordering, L^-1 [V] instead of the published [V] L^-1; hub loads on the booms (the defaults before H5)
  - name: h5-no-hub-loads
    hypothesis: 5
    overrides: [sim/numerics=reference, sim.boom.tip_loads=thrust]
    description: root strain from thrust only (hub moments and in-plane forces left out)
  - name: h6-noise-0
    hypothesis: 6
    overrides: [sim/numerics=reference, sim.boom.tip_loads=thrust, sim.sensors.strain_noise=0.0]
    description: no strain noise (today 0.5 microstrain rms); on the decided defaults (thrust-only booms, H5)
  - name: h6-noise-1u
    hypothesis: 6
    overrides: [sim/numerics=reference, sim.boom.tip_loads=thrust, sim.sensors.strain_noise=1.0e-6]
    description: strain noise 1 microstrain rms; on the decided defaults (thrust-only booms, H5)
  - name: h6-no-anti-alias
    hypothesis: 6
    overrides: [sim/numerics=reference, sim.boom.tip_loads=thrust, sim.sensors.anti_alias=none]
    description: point sampling at sim.sensors.fs instead of block means; on the decided defaults (thrust-only booms, H5)
  - name: h7-adam
    hypothesis: 7
    overrides: [sim/numerics=reference, sim.boom.tip_loads=all, model.perceptron.optimizer=adam]
    description: perceptron trained with Adam instead of L-BFGS (training only, baseline records); hub loads on the booms (the defaults before H5)
  - name: h7-unbalanced
    hypothesis: 7
    overrides: [sim/numerics=reference, sim.boom.tip_loads=all, features.balance=false]
    description: perceptron trained on every window, no class balancing (training only, baseline records); hub loads on the booms (the defaults before H5)
  - name: h1h2-length-air
    hypothesis: 2
    overrides: [sim/numerics=reference, sim.boom.tip_loads=all, sim.turbulence.scale_length_override=0.6096, sim.controller.velocity_reference=air]
    description: combination of H1 and H2 (the two readings of the paper's text together); hub loads on the booms (the defaults before H5)
  - name: h1h5-length-thrust
    hypothesis: 5
    overrides: [sim/numerics=reference, sim.turbulence.scale_length_override=0.6096, sim.boom.tip_loads=thrust]
    description: combination of H1 and H5 (literal length scale, root strain from thrust only)
  - name: h8-numerics-fast
    hypothesis: 8
    overrides: [sim.boom.tip_loads=thrust, sim/numerics=fast]
    description: cheaper numerics (ROS3Pw at a 4 ms step, 8 x 8 blade-element points, the controller at 250 Hz; conf/sim/numerics/fast.yaml), the same turbulence realisation; on the decided defaults (thrust-only booms, H5)

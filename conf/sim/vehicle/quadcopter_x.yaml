# A quadcopter in X on the hexacopter's booms, rotors and hub-to-hub span ([E]: no published
# vehicle; for generality checks, not for the study). Rotor 1 front-right at 45°, then clockwise
# (rear-right, rear-left, front-left); diagonal pairs spin alike (1, 3 CCW; 2, 4 CW).
# Inertia [E]: the hexacopter's scaled by n·R_arm² (rotor/motor masses at the hubs dominate):
# 4/6 of it. Thrust: 4 rotors carry the weight, so the hexacopter's 2–4 kg become ~1.3–2.7 kg
# at the same rotor loading; the controller schedule must lie inside that (e.g.
# sim.controller.schedule_weights=[1.5,2.0,2.5]). A quad cannot lose a rotor with the
# 4-channel controller (yaw and roll/pitch are no longer independent): tests/sim/test_layouts.py.
defaults:
  - base_vehicle
  - _self_
name: quadcopter_x
n_rotors: 4
rotor_azimuth_offset_deg: 45.0
spin: [1.0, -1.0, 1.0, -1.0]
hub_to_hub: 0.6096
boom_plane_offset: 0.03
inertia_ref: [0.0187, 0.0187, 0.036]
inertia_ref_weight: 1.5
drag_area: [0.012, 0.012, 0.012]

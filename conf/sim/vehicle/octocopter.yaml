# A flat octocopter with the hexacopter's booms and rotors ([E]: no published vehicle; for
# generality checks, not for the study). Rotor 1 at the nose, then every 45° clockwise, PNPNPNPN.
# hub_to_hub 0.80 m: at the hexacopter's 0.6096 m neighbouring 10" discs would overlap
# (hub spacing 2·R_arm·sin 22.5° = 0.233 m < 2R = 0.254 m); at 0.80 m it is 0.306 m. The
# booms keep their length, so the centre plate grows (boom root at 0.138 m).
# Inertia [E]: the hexacopter's scaled by n·R_arm² (8·0.4² / 6·0.3048² = 2.3).
defaults:
  - base_vehicle
  - _self_
name: octocopter
n_rotors: 8
rotor_azimuth_offset_deg: 0.0
spin: [1.0, -1.0, 1.0, -1.0, 1.0, -1.0, 1.0, -1.0]
hub_to_hub: 0.80
boom_plane_offset: 0.03
inertia_ref: [0.064, 0.064, 0.124]
inertia_ref_weight: 2.0
drag_area: [0.018, 0.018, 0.018]

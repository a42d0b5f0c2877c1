# RPI 2-ft hexacopter (physics-reference §1.2; [E] values where nothing was published).
# Layout (hexfdi/sim/layout.py): rotor i at (i−1)·60° clockwise from the nose, PNPNPN spins.
defaults:
  - base_vehicle
  - _self_
name: rpi_hexacopter
n_rotors: 6
rotor_azimuth_offset_deg: 0.0
spin: [1.0, -1.0, 1.0, -1.0, 1.0, -1.0]
hub_to_hub: 0.6096
boom_plane_offset: 0.03
inertia_ref: [0.028, 0.028, 0.054]
inertia_ref_weight: 2.0
drag_area: [0.015, 0.015, 0.015]

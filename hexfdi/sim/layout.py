"""VehicleLayout: how many rotors a multicopter has, where they sit, which way they spin and which
boom carries each — the one place the simulator learns the vehicle's shape.

Built from ``sim.vehicle`` (``conf/sim/vehicle/<name>.yaml``, Hydra group ``sim/vehicle``):
``n_rotors`` rotors evenly spaced in azimuth, rotor 1 at ``rotor_azimuth_offset_deg``
clockwise from the nose seen from above, rotor i at β_i = offset + (i−1)·360°/n
(physics-reference §1.3, generalised from the hexacopter's 60° spacing), hub
r_i = (R_arm cos β_i, R_arm sin β_i, −d) with R_arm = hub_to_hub/2, spin s_i = ``spin[i]``
(+1 CCW seen from above). Every layout here has one boom per rotor, boom i along β_i carrying
rotor i (``boom_of_rotor`` = 0 … n−1); a coaxial or Y layout would need a boom map and is not
provided. Everything sized by the rotor count (state vector, kernels' loops, record columns,
controller mixer, fault range) reads it from here.

Why two azimuth arrays: the hub positions and the mixer use β_i = deg2rad(offset + k·360/n)
while the boom axes use offset + b·2π/n (their historical spellings). They agree to the last
bit or two, and the records of the default hexacopter depend on each as written, so each
consumer keeps its own (``azimuths`` and ``boom_azimuths``); for offset 0 both reduce exactly
to the hexacopter's former ``60°·k`` and ``b·2π/6``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class VehicleLayout:
    """Rotor count, azimuths, hub positions, spin directions and the boom of every rotor."""

    n_rotors: int
    azimuths: np.ndarray  # (n,) β_i, rad, clockwise from the nose seen from above
    hubs: np.ndarray  # (n, 3) hub positions r_i, body axes, m
    spin: np.ndarray  # (n,) s_i = +1 (CCW from above) or −1
    boom_of_rotor: np.ndarray  # (n,) int, index of the boom carrying rotor i
    boom_azimuths: np.ndarray  # (n_booms,) rad, axis of boom b

    @property
    def n_booms(self) -> int:
        return int(self.boom_azimuths.shape[0])

    @classmethod
    def from_config(cls, vehicle) -> VehicleLayout:
        """From ``sim.vehicle`` (``hexfdi.config.VehicleConfig``, validated: n_rotors,
        rotor_azimuth_offset_deg, spin, hub_to_hub, boom_plane_offset; the rotor count, the
        offset and the spins are checked by hexfdi.config.validate_sim)."""
        n = int(vehicle.n_rotors)
        offset = float(vehicle.rotor_azimuth_offset_deg)
        spin = np.asarray(list(vehicle.spin), dtype=float)
        # β_i = offset + (i−1)·360°/n (physics-reference §1.3)
        beta = np.deg2rad(offset + (360.0 / n) * np.arange(n))
        r_arm = 0.5 * vehicle.hub_to_hub
        hubs = np.column_stack([r_arm * np.cos(beta), r_arm * np.sin(beta),
                                np.full(n, -vehicle.boom_plane_offset)])
        off = math.radians(offset)
        boom_beta = np.array([off + b * 2.0 * np.pi / n for b in range(n)])
        return cls(n, beta, np.ascontiguousarray(hubs), spin, np.arange(n), boom_beta)


def hexacopter_layout() -> VehicleLayout:
    """The default vehicle's layout (conf/sim/vehicle/hexacopter.yaml), for tests and tools."""
    from hexfdi.config import VehicleConfig

    return VehicleLayout.from_config(VehicleConfig())

"""TEST-ONLY momentum-theory vehicle: T = k_T Ω², Q = k_Q Ω², H = c_H Ω V_x (independent of BET).

Same interface as hexfdi.sim.quasi_steady.QuasiSteadyVehicle (``airframe``, ``loads``), so the trim and
linearisation machinery can be checked against closed forms.
"""

import numpy as np

from hexfdi.config import RotorConfig, VehicleConfig
from hexfdi.sim.airframe import pack_airframe
from hexfdi.sim.trim import QuasiSteadyLoads

K_T = 1.6e-5  # N/(rad/s)², APC 10-in class (peers.md §4.2)
K_Q = 2.4e-7  # N m/(rad/s)²


class MomentumVehicle:
    def __init__(self, weight, c_h=0.0, drag_area=0.015):
        self.airframe = pack_airframe(VehicleConfig(drag_area=[drag_area] * 3), RotorConfig(),
                                      weight)
        self.c_h = c_h
        self.rho = 1.225

    def loads(self, x12, omega6):
        a = self.airframe
        L = np.zeros((6, 8))
        v_hub = x12[6:9] + np.cross(x12[9:12], a.hubs)
        T = K_T * omega6**2
        Q = K_Q * omega6**2
        L[:, 0] = -self.c_h * omega6 * v_hub[:, 0]  # H opposes the in-plane air velocity
        L[:, 1] = -self.c_h * omega6 * v_hub[:, 1]
        L[:, 2] = -T
        L[:, 5] = a.spin * Q
        L[:, 6], L[:, 7] = T, Q
        # Glauert inflow v_i: v_i = T / (2ρA sqrt(V_xy² + (v_i − V_z)²)), by fixed point
        A = np.pi * 0.127**2
        vi = np.sqrt(T / (2 * self.rho * A))
        for _ in range(200):
            vi = 0.5 * vi + 0.5 * T / (2 * self.rho * A * np.sqrt(
                v_hub[:, 0]**2 + v_hub[:, 1]**2 + (vi - v_hub[:, 2])**2))
        drag = -0.5 * self.rho * np.linalg.norm(x12[6:9]) * a.params[6:9] * x12[6:9]
        F = L[:, :3].sum(0) + drag
        M = (np.cross(a.hubs, L[:, :3]) + L[:, 3:6]).sum(0)
        return QuasiSteadyLoads(F, M, L, vi[:, None] / np.sqrt(3.0), drag)

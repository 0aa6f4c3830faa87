"""An independent numpy model of the planar 3-link arm, the oracle of the simulator and URDF
tests: frames, centres of mass, tooth tip, energies, gravity torques, mass matrix from the
kinetic energy, cylinder lengths through the bucket four-bar, moment arms."""

from __future__ import annotations

import numpy as np
from excavator import config


def rot(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s], [s, c]])


class ArmOracle:
    """Planar 3-link arm from a configuration dict (boom absolute, stick and bucket relative)."""

    NAMES = ("boom", "stick", "bucket")

    def __init__(self, cfg: config.Config):
        d = cfg.to_dict()
        links = d["links"]
        self.length = np.array([links[n]["length"] for n in self.NAMES])
        self.mass = np.array([links[n]["mass"] for n in self.NAMES])
        self.com = np.array([links[n]["com"] for n in self.NAMES])
        self.inertia = np.array([links[n]["inertia_com"] for n in self.NAMES])
        self.g = d["simulation"]["gravity"]
        self.cyl = d["cylinders"]

    def frames(self, q):
        angles = np.cumsum(q)
        origins = [np.zeros(2)]
        for i in range(2):
            origins.append(origins[-1] + rot(angles[i]) @ np.array([self.length[i], 0.0]))
        return np.array(origins), angles

    def coms(self, q):
        o, a = self.frames(q)
        return np.array([o[i] + rot(a[i]) @ self.com[i] for i in range(3)])

    def tip(self, q):
        o, a = self.frames(q)
        return o[2] + rot(a[2]) @ np.array([self.length[2], 0.0])

    def potential(self, q) -> float:
        return self.g * float(self.mass @ self.coms(q)[:, 1])

    def kinetic(self, q, qd) -> float:
        o, _ = self.frames(q)
        c = self.coms(q)
        w = np.cumsum(qd)
        total = 0.0
        for i in range(3):
            v = np.zeros(2)
            for j in range(i + 1):
                r = c[i] - o[j]
                v += qd[j] * np.array([-r[1], r[0]])
            total += 0.5 * self.mass[i] * v @ v + 0.5 * self.inertia[i] * w[i] ** 2
        return total

    def energy(self, q, qd) -> float:
        return self.kinetic(q, qd) + self.potential(q)

    def gravity_torque(self, q) -> np.ndarray:
        """dV/dq: the torque each joint must supply to hold the arm against gravity."""
        o, _ = self.frames(q)
        c = self.coms(q)
        return np.array(
            [
                self.g * sum(self.mass[i] * (c[i, 0] - o[j, 0]) for i in range(j, 3))
                for j in range(3)
            ]
        )

    def cylinder_lengths(self, q) -> np.ndarray:
        o, a = self.frames(q)
        boom, stick, bucket = self.cyl["boom"], self.cyl["stick"], self.cyl["bucket"]
        l1 = np.linalg.norm(rot(a[0]) @ np.array(boom["rod"]) - np.array(boom["base"]))
        base = o[0] + rot(a[0]) @ np.array(stick["base"])
        rod = o[1] + rot(a[1]) @ np.array(stick["rod"])
        l2 = np.linalg.norm(rod - base)
        # bucket four-bar, in the stick frame: H on the circles about J and K, on G's side
        G = np.array(bucket["base"])
        J = np.array(bucket["rocker_pivot"])
        K = np.array([self.length[1], 0.0]) + rot(q[2]) @ np.array(bucket["bucket_pin"])
        r, link = bucket["rocker_length"], bucket["link_length"]
        jk = K - J
        djk = np.linalg.norm(jk)
        turn = np.arccos((djk**2 + r**2 - link**2) / (2 * djk * r))
        H = J + r * (rot(turn) @ (jk / djk))
        return np.array([l1, l2, np.linalg.norm(H - G)])

    def moment_arms(self, q, h=1e-6) -> np.ndarray:
        """dL_i/dtheta_i by central differences of the numpy cylinder lengths."""
        q = np.asarray(q, dtype=float)
        e = np.eye(3) * h
        return np.array(
            [
                (self.cylinder_lengths(q + e[i])[i] - self.cylinder_lengths(q - e[i])[i]) / (2 * h)
                for i in range(3)
            ]
        )

    def mass_matrix(self, q):
        o, _ = self.frames(q)
        c = self.coms(q)
        M = np.zeros((3, 3))
        for i in range(3):
            jac = np.zeros((2, 3))
            for j in range(i + 1):
                r = c[i] - o[j]
                jac[:, j] = [-r[1], r[0]]
            w = np.zeros(3)
            w[: i + 1] = 1.0
            M += self.mass[i] * jac.T @ jac + self.inertia[i] * np.outer(w, w)
        return M

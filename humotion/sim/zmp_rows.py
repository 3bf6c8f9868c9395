"""The zero-moment point along a path, as rows of the retimer's linear constraint.

On a path ``q(s)`` run at path speed ``sd`` and acceleration ``u = sdd`` (``x = sd^2``), the
CoM moves as ``c' sd`` and accelerates as ``c' u + c'' x``; the angular momentum about it is
``L1 sd`` (``L1`` the momentum at unit path speed) and changes as ``L1 u + L1' x``. The ZMP of
:func:`humotion.sim.balance.zmp_from_com`, with ``z'' + g`` taken as ``g`` (the CoM's height
barely accelerates in a gesture), is then linear in ``(u, x)``::

    zmp = p0 + pa u + pb x,   p0 = c_xy,
    pa = -(z / g) c'_xy + R(L1) / (m g),   pb = -(z / g) c''_xy + R(L1') / (m g),
    R(L) = (-L_y, L_x),

and "the ZMP ``margin`` inside each edge ``n . p <= o`` of the support polygon" is one linear
row per edge, which TOPP-RA takes beside the servo rows. Where the CoM itself is not that far
inside (a static lean), timing cannot help: that gridpoint gets no rows, and the check says so.
Derivatives along ``s`` are central differences on the grid.

Shapes: N+1 gridpoints, K the most polygon edges of any gridpoint.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from humotion.geometry import edge_normals
from humotion.sim.balance import com_and_momentum, supports_along
from humotion.sim.scene import SimRobot

ZMP_SCALE = 0.05  # metres of ZMP room that count as one unit of a row (rows are <= 1 at the margin)


@dataclass
class PathBalance:
    """The ZMP's terms and the support polygons at the gridpoints.

    Attributes:
        p0, pa, pb: (N+1, 2) the ZMP as ``p0 + pa u + pb x``, metres.
        normals: per gridpoint (V, 2) outward edge normals of its support polygon (V = 0: none).
        offsets: per gridpoint (V,) edge offsets (inside: ``normals @ p <= offsets``).
    """

    p0: np.ndarray
    pa: np.ndarray
    pb: np.ndarray
    normals: list
    offsets: list

    @property
    def edges(self) -> int:
        return max((len(n) for n in self.normals), default=0)

    def rows(self, margin: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(a, b, c, static): (N+1, K) rows ``a u + b x + c <= 1`` keeping the ZMP ``margin``
        (N+1,) metres inside every edge, zero rows where there is no polygon, and (N+1,) bool
        ``static``: gridpoints where the CoM itself is not ``margin`` inside (no rows there)."""
        n_grid, K = len(self.p0), self.edges
        a, b, c = np.zeros((n_grid, K)), np.zeros((n_grid, K)), np.zeros((n_grid, K))
        static = np.zeros(n_grid, bool)
        for i, (n, off) in enumerate(zip(self.normals, self.offsets)):
            if not len(n):
                continue
            ci = (n @ self.p0[i] - off + margin[i]) / ZMP_SCALE + 1.0
            if (ci > 1.0).any():
                static[i] = True
                continue
            k = len(n)
            a[i, :k], b[i, :k], c[i, :k] = n @ self.pa[i] / ZMP_SCALE, n @ self.pb[i] / ZMP_SCALE, ci
        return a, b, c, static


def path_balance(sim: SimRobot, qpos: np.ndarray, ps: np.ndarray, grid: np.ndarray,
                 contact_height: float) -> PathBalance:
    """:class:`PathBalance` of the configurations ``qpos`` (N+1, nq) at path times ``grid``
    (N+1,), with ``ps`` (N+1, nv) the path's derivative there (the velocity at unit speed)."""
    com, L1 = com_and_momentum(sim, qpos, ps)
    g = float(np.linalg.norm(sim.model.opt.gravity)) or 9.81
    mass = sim.total_mass
    cs = np.gradient(com, grid, axis=0)
    css = np.gradient(cs, grid, axis=0)
    dL = np.gradient(L1, grid, axis=0)
    h = (com[:, 2] / g)[:, None]

    def turned(L):
        return np.stack([-L[:, 1], L[:, 0]], axis=1) / (mass * g)

    normals, offsets = [], []
    for s in supports_along(sim, qpos, contact_height):
        n, off = edge_normals(s.polygon) if len(s.polygon) >= 3 else (np.zeros((0, 2)), np.zeros(0))
        normals.append(n)
        offsets.append(off)
    return PathBalance(p0=com[:, :2], pa=-h * cs[:, :2] + turned(L1), pb=-h * css[:, :2] + turned(dL),
                       normals=normals, offsets=offsets)

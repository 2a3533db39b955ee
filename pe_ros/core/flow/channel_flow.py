"""Unsteady analytic flow in a channel past a circular island (section 4.5, Fig. 30).

The dissertation takes its channel flow from a Navier-Stokes simulation (its Ref. [86]) and
states only the geometry: flow enters from the left edge, passes a circular island of
radius 0.5 centred at [4.5, 1.5] and sheds vortices downstream. That data set is not
available, so this module builds a plausible *analytic* substitute, superposing three
classical pieces (complex velocity ``u - i v = dF/dz``, ``z = x + i y``):

1. **Uniform inflow past a cylinder**, the potential flow
   ``dF/dz = U (1 - a^2 / (z - z_c)^2)`` (Milne-Thomson, *Theoretical Hydrodynamics*,
   section 6.22); the channel walls ``y = 0`` and ``y = H`` are made (nearly) impermeable
   by the method of images: the doublet is repeated at ``z_c + i k H``,
   ``|k| <= images`` (for a doublet on the channel's centre line the reflections in both
   walls are doublets of the same sign, so the images are a row along ``x = x_c``).
2. **A von Karman vortex street** of Lamb-Oseen vortices (core radius ``r_c``), shed
   alternately from the top (clockwise, ``-Gamma``) and the bottom (``+Gamma``) of the
   island every half period ``T_s / 2``, with the Strouhal relation ``T_s = D / (St U)``
   (``St ~ 0.2`` for ``Re ~ 10^2 .. 10^5``, Williamson 1996, Annu. Rev. Fluid Mech. 28).
   The vortices are born at ``x_f = x_c + 2 a`` with zero strength (their circulation
   grows as ``1 - exp(-age / tau)``, so w is continuous in t), travel downstream at
   ``U_c = c U`` on the rows ``y = y_c +- b / 2``, with the spacing ``l = U_c T_s`` and
   von Karman's stable ratio ``b / l = 0.281``. Unless given, ``Gamma`` follows from von
   Karman's street speed ``U - U_c = Gamma / (2 l) tanh(pi b / l)`` (Lamb, *Hydrodynamics*,
   section 156), so the street is self-consistent. Each vortex has its mirror images (of
   opposite sign) in both walls, and fades out smoothly after leaving the channel.
3. **The island is solid:** w = 0 inside it; :attr:`ChannelFlow.obstacles` lists it as a
   :class:`~.level_set.obstacles.DiskObstacle`, which the reachability solver reads and
   masks (its fronts stop at the island, section 4.5).

The model is inviscid and kinematic (no boundary layers, no wake deficit); it reproduces
the qualitative picture of Fig. 30 (acceleration past the island's sides, a stagnation
point in front of it, an unsteady wake of alternating eddies), not the data of Ref. [86].
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..domain import Box, DiskObstacle
from .flow_field import FlowField

KARMAN_RATIO = 0.281   # b / l of von Karman's stable street


@dataclass(frozen=True)
class ChannelParameters:
    """Parameters of :class:`ChannelFlow` [m, s]; the defaults are the Fig. 30 geometry."""

    length: float = 10.0            # channel 0 <= x <= length
    width: float = 3.0              # channel 0 <= y <= width (H)
    inflow: float = 1.0             # U [m/s]
    island_center: tuple[float, float] = (4.5, 1.5)
    island_radius: float = 0.5      # a
    strouhal: float = 0.2           # St = D / (U T_s)
    convection: float = 0.8         # U_c / U
    core_radius: float = 0.35       # r_c of the Lamb-Oseen vortices
    circulation: float | None = None   # Gamma; None: von Karman's street-speed relation
    growth_time: float | None = None   # tau; None: T_s / 4
    images: int = 3                 # doublet images per side
    phase: float = 0.0              # shedding phase [s]

    def __post_init__(self) -> None:
        if min(self.length, self.width, self.inflow, self.island_radius, self.strouhal,
               self.core_radius) <= 0:
            raise ValueError("channel flow: length, width, inflow, island_radius, strouhal "
                             "and core_radius must be > 0")
        if not 0 < self.convection < 1:
            raise ValueError("channel flow: convection (U_c / U) must be in (0, 1)")
        (xc, yc), a = self.island_center, self.island_radius
        if not (a < xc < self.length - a and a < yc < self.width - a):
            raise ValueError("channel flow: the island must lie inside the channel")
        if self.images < 0:
            raise ValueError("channel flow: images must be >= 0")


class ChannelFlow(FlowField):
    """The channel-with-island flow of the module docstring; ``obstacles``: the island."""

    is_steady = False
    name = "channel"

    def __init__(self, params: ChannelParameters | None = None) -> None:
        p = params or ChannelParameters()
        self.params = p
        self.dimension = 2
        U, a = p.inflow, p.island_radius
        self.z_c = complex(*p.island_center)
        self.period = 2.0 * a / (p.strouhal * U)                    # T_s
        self.u_c = p.convection * U
        self.spacing = self.u_c * self.period                       # l
        self.half_b = 0.5 * KARMAN_RATIO * self.spacing
        if p.circulation is None:
            self.gamma = (2.0 * self.spacing * (U - self.u_c)
                          / math.tanh(math.pi * KARMAN_RATIO))
        else:
            self.gamma = float(p.circulation)
        self.tau = p.growth_time if p.growth_time is not None else 0.25 * self.period
        self.x_form = p.island_center[0] + 2.0 * a
        self.x_fade = p.length + 1.0
        self.lifetime = (self.x_fade + 6.0 - self.x_form) / self.u_c
        k = np.arange(-p.images, p.images + 1)
        self._doublets = self.z_c + 1j * p.width * k

    @property
    def obstacles(self) -> tuple[DiskObstacle, ...]:
        p = self.params
        return (DiskObstacle(tuple(p.island_center), p.island_radius),)

    @property
    def domain(self) -> Box:
        p = self.params
        return Box((0.0, 0.0), (p.length, p.width))

    def vortices(self, t: float) -> tuple[NDArray[np.complex128], NDArray[np.float64]]:
        """Positions ``z_k`` and circulations ``Gamma_k`` of the street at time ``t``."""
        half = 0.5 * self.period
        s = t - self.params.phase
        k = np.arange(math.ceil((s - self.lifetime) / half), math.floor(s / half) + 1)
        age = s - k * half
        top = (k % 2) == 0
        x = self.x_form + self.u_c * age
        y = self.params.island_center[1] + np.where(top, self.half_b, -self.half_b)
        fade = 0.5 * (1.0 - np.tanh((x - self.x_fade) / 0.5))
        g = np.where(top, -self.gamma, self.gamma) * (1.0 - np.exp(-age / self.tau)) * fade
        return x + 1j * y, g

    def velocity(self, x: ArrayLike, t: float) -> NDArray[np.float64]:
        pts = np.asarray(x, dtype=float)
        z = pts[..., 0] + 1j * pts[..., 1]
        p = self.params
        a2 = p.island_radius ** 2
        dz = z[..., None] - self._doublets
        dz = np.where(np.abs(dz) < 1e-12, 1.0, dz)    # the island's centre: masked below
        conj_w = p.inflow * (1.0 - a2 * np.sum(1.0 / dz ** 2, axis=-1))
        u, v = conj_w.real, -conj_w.imag
        zk, gk = self.vortices(t)
        if zk.size:
            H = p.width
            # the street and its mirror images in y = 0 and y = H (opposite circulation)
            zs = np.concatenate([zk, zk.conj(), zk.conj() + 2j * H])
            gs = np.concatenate([gk, -gk, -gk])
            d = z[..., None] - zs
            r2 = np.maximum((d * d.conj()).real, 1e-300)
            f = gs / (2.0 * np.pi) * (-np.expm1(-r2 / p.core_radius ** 2)) / r2
            u = u - np.sum(f * d.imag, axis=-1)
            v = v + np.sum(f * d.real, axis=-1)
        out = np.stack([u, v], axis=-1)
        inside = np.abs(z - self.z_c) < p.island_radius
        return np.where(inside[..., None], 0.0, out)

    def speed_bound(self, domain: Box | None = None) -> float:
        # doublet row: |U (1 - sum a^2 / dz^2)| <= U (1 + 1 + 2 sum_k (a / kH)^2) outside the
        # island; Lamb-Oseen: u_theta <= 0.6382 Gamma / (2 pi r_c), at most n live vortices
        p = self.params
        row = sum((p.island_radius / (k * p.width)) ** 2 for k in range(1, p.images + 1))
        n = 3 * (math.floor(self.lifetime / (0.5 * self.period)) + 2)
        peak = 0.6382 * abs(self.gamma) / (2.0 * math.pi * p.core_radius)
        return float(p.inflow * (2.0 + 2.0 * row) + n * peak)


def channel_flow(params: dict | None = None) -> ChannelFlow:
    """Build from scenario-file parameters (keys of :class:`ChannelParameters`)."""
    params = dict(params or {})
    known = set(ChannelParameters.__dataclass_fields__)
    unknown = set(params) - known
    if unknown:
        raise ValueError(f"channel flow: unknown parameter {sorted(unknown)[0]!r} "
                         f"(known: {', '.join(sorted(known))})")
    if "island_center" in params:
        params["island_center"] = tuple(float(v) for v in params["island_center"])
    return ChannelFlow(ChannelParameters(**params))

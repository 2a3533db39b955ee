"""Numerical settings of the level-set solver, its presets and the one registry of them.

:class:`LevelSetSettings` is frozen and validated; a preset is a classmethod that takes
field overrides (``LevelSetSettings.fast(grid_shape=201)``). :data:`PRESETS` names the
presets for every edge that picks one by name (the ``reach`` solver's ``--preset``, the
reachability planner, the capture-game action); :func:`preset` builds one by name.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, replace
from types import MappingProxyType

from .boundary import BOUNDARY_CONDITIONS
from .hamiltonian import HAMILTONIANS
from .time_integration import ORDERS
from .upwind import SCHEMES

#: the CFL rates of :attr:`LevelSetSettings.cfl_rate` (index = the kernels' code)
CFL_RATES = ("axes", "directional")


@dataclass(frozen=True)
class LevelSetSettings:
    """Numerical settings of the level-set solver. Use a preset and ``replace`` fields.

    * ``grid_shape``: nodes per axis (int: the same on every axis).
    * ``scheme``: ``"weno5"`` | ``"eno2"`` | ``"first"`` spatial derivatives.
    * ``hamiltonian``: ``"upwind"`` (closed-form monotone flux) | ``"lax_friedrichs"``.
    * ``rk_order``: TVD Runge-Kutta order 1, 2 or 3; ``cfl``: Courant number.
    * ``cfl_rate``: the rate [1/s] the step is ``cfl`` over, the largest over the nodes
      of a bound of the scheme's ``sum_i |dH/dp_i| / h_i`` (Osher & Fedkiw's CFL
      condition), ``dH/dp = u_bar n + w`` for ``H = u_bar |p| + p . w`` (eq. 114, ``n``
      the front's unit normal). ``"axes"`` (default): ``sum_i (u_bar + |w_i|) / h_i``,
      ``u_bar`` counted on every axis. ``"directional"``: ``u_bar |1/h|_2 + sum_i |w_i| /
      h_i``, its least bound over all normals (Cauchy-Schwarz: ``sum_i |n_i| / h_i <=
      |1/h|_2``, attained at ``n`` along ``1/h``); a step up to ``sqrt(d)`` times longer
      where ``u_bar`` dominates. The compiled 3D kernels only (:func:`.kernels_3d.rate_3d`).
    * ``boundary``: ghost-cell rule (:mod:`.boundary`), default state-constrained walls.
    * ``band_cells``: narrow-band half width in cells; ``inf`` (default) is dense. A
      finite band (2D and 3D numba paths) updates only the nodes within that many cells
      of the zero level, clamps phi to ``+-band_cells h`` and takes the CFL step on the
      band (:mod:`.narrow_band`, :mod:`.narrow_band_3d`; section 5.4.1); the front
      agrees with the dense solver within a fraction of a cell (tests, benchmark). The
      numpy path (``use_numba=False``) has no band: it runs dense and
      :class:`.FrontPropagator` says so with a :class:`LevelSetFallbackWarning`.
    * ``reinit_every`` / ``reinit_iterations``: re-initialisation cadence (0: never).
    * ``initial_radius_cells``: the fastest agent's initial disk radius in cells; fixes the
      start time ``t_init`` of the exact small-time solution (see the game module).
    * ``history_interval``: seconds between stored snapshots for path backtracking
      (eqs. 99-102); ``None`` stores none (no paths, lowest memory).
    * ``flow_on_band``: with a band and a time-varying flow, evaluate w only at the band's
      nodes (the only ones the band kernels read) instead of the whole grid at every RK
      stage; False evaluates on the whole grid (the reference; same result, tests).
    * ``threads``: threads of the compiled 3D stages (each stage's nodes split into
      equal parts; the result is the same bit for bit); 1 runs them in the caller.
    * ``use_numba``: numba kernels (True) or the numpy reference path. The kernels exist
      for 2D and 3D (:mod:`.kernels_3d`); other dimensions always use the
      (dimension-generic) numpy path, which computes the same scheme
      (:attr:`.FrontPropagator.backend` names the path).
    """

    grid_shape: int | tuple[int, ...] = 151
    scheme: str = "weno5"
    hamiltonian: str = "upwind"
    rk_order: int = 3
    cfl: float = 0.5
    cfl_rate: str = "axes"
    boundary: str = "state_constraint"
    band_cells: float = float("inf")
    reinit_every: int = 10
    reinit_iterations: int = 3
    initial_radius_cells: float = 1.5
    history_interval: float | None = 0.05
    flow_on_band: bool = True
    threads: int = 1
    use_numba: bool = True

    def __post_init__(self) -> None:
        if self.scheme not in SCHEMES:
            raise ValueError(f"settings: scheme {self.scheme!r} not in {SCHEMES}")
        if self.hamiltonian not in HAMILTONIANS:
            raise ValueError(f"settings: hamiltonian {self.hamiltonian!r} not in {HAMILTONIANS}")
        if self.rk_order not in ORDERS:
            raise ValueError(f"settings: rk_order must be one of {ORDERS}")
        if self.boundary not in BOUNDARY_CONDITIONS:
            raise ValueError(f"settings: boundary {self.boundary!r} not in {BOUNDARY_CONDITIONS}")
        if not 0 < self.cfl <= 1.0:
            raise ValueError("settings: cfl must be in (0, 1]")
        if self.cfl_rate not in CFL_RATES:
            raise ValueError(f"settings: cfl_rate {self.cfl_rate!r} not in {CFL_RATES}")
        if not self.band_cells >= 5:
            raise ValueError("settings: band_cells must be >= 5 (WENO5 stencil + cutoff)")
        if self.initial_radius_cells <= 0:
            raise ValueError("settings: initial_radius_cells must be > 0")
        if not (isinstance(self.threads, int) and self.threads >= 1):
            raise ValueError("settings: threads must be an integer >= 1")

    @classmethod
    def fast(cls, **kw: object) -> LevelSetSettings:
        """101 nodes per axis, ENO2 + TVD-RK2 on a 6-cell narrow band: receding-horizon
        replanning. Its front error shrinks with the grid at first order (0.1-0.2 cell; the
        re-initialisation every 10 steps is what makes it converge from its 1.5-cell start
        disk: docs/reachability.md, benchmarks/bench_level_set.py)."""
        return replace(cls(grid_shape=101, scheme="eno2", rk_order=2, cfl=0.6,
                           band_cells=6.0, history_interval=0.1),
                       **kw)  # type: ignore[arg-type]

    @classmethod
    def default(cls, **kw: object) -> LevelSetSettings:
        return replace(cls(), **kw)  # type: ignore[arg-type]

    @classmethod
    def accurate(cls, **kw: object) -> LevelSetSettings:
        """201 nodes per axis, WENO5 + TVD-RK3."""
        return replace(cls(grid_shape=201, cfl=0.5, history_interval=0.025),
                       **kw)  # type: ignore[arg-type]


#: preset name -> the classmethod that builds it (it takes field overrides); read-only
PRESETS: Mapping[str, Callable[..., LevelSetSettings]] = MappingProxyType({
    "fast": LevelSetSettings.fast,
    "default": LevelSetSettings.default,
    "accurate": LevelSetSettings.accurate,
})


def preset(name: str, **overrides: object) -> LevelSetSettings:
    """The preset called ``name`` with ``overrides`` applied; ValueError for an unknown name."""
    if name not in PRESETS:
        raise ValueError(f"unknown preset {name!r} (known: {', '.join(PRESETS)})")
    return PRESETS[name](**overrides)


class LevelSetFallbackWarning(UserWarning):
    """A requested option is not available on this grid: the solve runs without it."""

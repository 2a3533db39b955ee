"""Level-set propagation of reachability fronts (chapter 4, section 4.4.1).

One numerical stage per module, in the order of the pipeline (after hj_reachability):

* :mod:`.grid` - the Cartesian grid, multilinear interpolation.
* :mod:`.boundary` - ghost cells (state-constrained walls that never invent inflow).
* :mod:`.upwind` - one-sided ENO2 / WENO5 derivatives.
* :mod:`.hamiltonian` - the numerical Hamiltonian of eq. (94): upwind (monotone, closed
  form) or local Lax-Friedrichs, plus the fused 2D kernel.
* :mod:`.kernels_3d` - eqs. (114)-(117) in 3D: the same flux and TVD-RK stage fused into
  one compiled kernel (dense or on a band), and the CFL rate.
* :mod:`.time_integration` - TVD Runge-Kutta (RK1/RK2/RK3) and the CFL time step.
* :mod:`.reinitialization` - restoring the signed-distance property (eq. 93);
  :mod:`.reinitialization_3d` its compiled 3D version.
* :mod:`.obstacles` - projecting obstacle interiors out of the reachable set.
* :mod:`.narrow_band` - the band of nodes near the zero level and its fused RK stage;
  :mod:`.narrow_band_3d` the 3D band (section 5.4.1), rebuilt before every step.
* :mod:`.settings` - :class:`LevelSetSettings`, its presets and their registry
  :data:`PRESETS`.
* :mod:`.initial_front` - the small-time solution the fronts start from (a drifted disk).
* :mod:`.front_propagator` - :class:`FrontPropagator`, all fronts one common step at a time.
* :mod:`.solver` - :func:`propagate`, the front door: one reachable set at a given time.

Read-outs of a solve: :mod:`.contour` (the zero level as segments) and :mod:`.accuracy`
(front errors against the exact constant-flow solution).

Array code is dimension-generic wherever that is cheap (the numpy reference path, tested
on 3D balls); the fast numba kernels exist for 2D and 3D, dense and narrow band, and the
propagator picks them by the grid's dimension (:attr:`FrontPropagator.backend`:
``numba-2d(-band)``, ``numba-3d(-band)``, ``numpy``). With ``use_numba=False`` a requested
narrow band falls back to dense with a :class:`LevelSetFallbackWarning`.
"""

from typing import TYPE_CHECKING

from ..lazy_exports import lazy_getattr

if TYPE_CHECKING:
    from .front_propagator import FrontPropagator
    from .grid import Grid
    from .settings import PRESETS, LevelSetFallbackWarning, LevelSetSettings, preset
    from .solver import propagate

__all__ = ["PRESETS", "FrontPropagator", "Grid", "LevelSetFallbackWarning", "LevelSetSettings",
           "preset", "propagate"]

# The names above are imported on first use (PEP 562), not with the package: a module that
# needs one stage (a bag conversion, a node) does not pay for every other one's imports.
__getattr__ = lazy_getattr(__name__, {
    ".front_propagator": ("FrontPropagator",),
    ".grid": ("Grid",),
    ".settings": ("PRESETS", "LevelSetFallbackWarning", "LevelSetSettings", "preset"),
    ".solver": ("propagate",),
}, globals())

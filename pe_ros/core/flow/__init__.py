"""Flow fields: the known flow w(X, t) that pushes every vehicle, dX/dt = u + w (eq. 1).

* :mod:`.flow_field` - the :class:`FlowField` contract (velocity, Jacobian, bound, flags).
* :mod:`.flow_models` - the dissertation's analytic models (uniform, w(t) of section 2.7,
  affine eqs. 37-38/98, Rankine vortices eqs. 104-105, hurricane eqs. 123-124) and
  :func:`build_flow` with :data:`FLOW_MODELS`, the one list of model names.
* :mod:`.expression` - safe expressions (a whitelist compiled to closures, never eval'd).
* :mod:`.expression_flow` - w(X, t) given by expressions (section 7.4.3's field).
* :mod:`.channel_flow` - section 4.5's channel with an island (potential flow + vortices).
* :mod:`.gridded_flow` - wind sampled on a grid, in space and time (section 5.5); files are
  read at the edge (:mod:`pe_ros.wind_files`).
* :mod:`.flow_grid` - sampling a field on a grid (what the flow server publishes).
* :mod:`.stochastic_flow` - drift + diffusion, W = F dt + G dw (eq. 126, chapter 6).
* :mod:`.flow_integrator` - one step of dX/dt = u + w with u held (exact or DOP853).
"""

from typing import TYPE_CHECKING

from ..lazy_exports import lazy_getattr

if TYPE_CHECKING:
    from .flow_field import FlowField
    from .flow_models import FLOW_MODELS, build_flow

__all__ = ["FLOW_MODELS", "FlowField", "build_flow"]

# The names above are imported on first use (PEP 562), not with the package: a module that
# needs one stage (a bag conversion, a node) does not pay for every other one's imports.
__getattr__ = lazy_getattr(__name__, {
    ".flow_field": ("FlowField",),
    ".flow_models": ("FLOW_MODELS", "build_flow"),
}, globals())

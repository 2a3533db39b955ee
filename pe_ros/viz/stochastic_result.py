"""An offline chapter 6 solve into Rerun: Prop. 6.1's game at T and its sampled games.

``pe-ros solve stochastic`` results (a :class:`~pe_ros.core.stochastic.stochastic_game.
StochasticGameResult` and, with ``--monte-carlo``, a :class:`~pe_ros.core.stochastic.
sampled_games.SampledGames`) on the live entity paths of :class:`.rerun_logger.RerunLogger`,
at ``sim_time`` T (the last time on escape): ``/world/fronts/<id>`` (mean fronts),
``/world/augmented/<id>`` (the augmented sets the game tested: the pursuers' with the
capture radius), ``/world/ellipses/<id>`` (each player's ellipse at X_f),
``/world/capture_point``, ``/world/monte_carlo/<id>`` (every sampled game's positions at T)
and ``/metrics/capture_probability/<evader>`` (beta^2, and ``.../sampled`` the share of
sampled games captured by T).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import rerun as rr

from ..core.level_set.contour import zero_contour
from .rerun_logger import (
    AUGMENTED_EVADER_COLOR,
    AUGMENTED_PURSUER_COLOR,
    EVADER_COLOR,
    PURSUER_COLOR,
    TIMELINE,
    RerunLogger,
    default_blueprint,
)


def log_stochastic_result(rec: rr.RecordingStream, result: Any, samples: Any = None, *,
                          evader_id: str, max_samples: int = 20000) -> None:
    """Log ``result`` (and ``samples``, up to ``max_samples`` positions per player) to
    ``rec`` as the module docstring says. ``evader_id``: the game's evader; every other id
    of ``result.mean_fields`` is a pursuer (the samples' ``"P"`` is the first pursuer)."""
    logger = RerunLogger(rec)
    T = result.capture_time if result.capture_time is not None else result.t_end
    rec.set_time(TIMELINE, duration=float(T))
    x, y = result.grid.axes
    pids = [k for k in result.mean_fields if k != evader_id]
    for aid, phi in result.mean_fields.items():
        color = EVADER_COLOR if aid == evader_id else PURSUER_COLOR
        rec.log(f"/world/fronts/{aid}", rr.LineStrips2D(list(zero_contour(x, y, phi)),
                                                        colors=[color], radii=0.025))
    for aid, psi in result.augmented_fields.items():
        color = AUGMENTED_EVADER_COLOR if aid == evader_id else AUGMENTED_PURSUER_COLOR
        rec.log(f"/world/augmented/{aid}", rr.LineStrips2D(list(zero_contour(x, y, psi)),
                                                           colors=[color], radii=0.025))
    xf = result.capture_point
    if xf is not None:
        logger.log_ellipses({k: (np.asarray(xf, float), S)
                             for k, S in result.covariances.items() if np.any(S)},
                            result.confidence)
        rec.log("/world/capture_point", rr.Points2D([np.asarray(xf, float)[:2]],
                                                    colors=[(0, 0, 0)], radii=0.12,
                                                    labels=["X_f"]))
    rec.log(f"/metrics/capture_probability/{evader_id}", rr.Scalars([result.probability]))
    if samples is None:
        return
    names = {"E": evader_id, "P": pids[0] if pids else "P"}
    for key, pts in samples.final_positions.items():
        pts = np.asarray(pts, float)[:max_samples]
        color = EVADER_COLOR if key == "E" else PURSUER_COLOR
        rec.log(f"/world/monte_carlo/{names.get(key, key)}",
                rr.Points2D(pts, colors=[color], radii=0.015))
    rec.log(f"/metrics/capture_probability/{evader_id}/sampled",
            rr.Scalars([samples.probability]))


def write_stochastic_rrd(path: str | Path, result: Any, samples: Any = None, *,
                         evader_id: str) -> Path:
    """:func:`log_stochastic_result` into a new .rrd file ``path`` (``pe-ros solve
    stochastic --rrd``); returns the path."""
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    rec = rr.RecordingStream("pe_ros", recording_id="solve_stochastic")
    rec.save(str(out), default_blueprint=default_blueprint(2))
    log_stochastic_result(rec, result, samples, evader_id=evader_id)
    rec.flush()
    rec.disconnect()
    return out

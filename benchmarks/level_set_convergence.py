"""Grid-refinement study of the level-set front (issue #4, accuracy; eq. 94).

Exact solution: with a constant flow w the reachable set at t is the disk of radius
u_bar t centred at X0 + w t. Every run starts from the same exact disk at t_init = 0.5 s
(radius 0.75 m) so only the propagation error is measured, and propagates to t = 3 s on
[0, 25]^2 (front radius 4.5 m). Printed per scheme: the largest front-radius error over 72
rays, in metres and in cells, and the observed order log2(e(h) / e(h / 2)).

Usage: ``python benchmarks/level_set_convergence.py [--quick]``
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

from pe_ros.core.domain import Box
from pe_ros.core.flow.flow_models import UniformFlow
from pe_ros.core.level_set import LevelSetSettings, propagate
from pe_ros.core.level_set.accuracy import front_error
from pe_ros.core.level_set.grid import Grid

BOX = Box((0.0, 0.0), (25.0, 25.0))
C = np.array([12.5, 12.5])
W = np.array([0.3, -0.2])
U, T_INIT, T_END = 1.5, 0.5, 3.0
SCHEMES = (("first", 1), ("eno2", 2), ("weno5", 3))


def study(scheme: str, rk: int, sizes: tuple[int, ...]) -> list[tuple[int, float, float]]:
    """(nodes, error [m], error [cells]) for each grid."""
    out = []
    for n in sizes:
        g = Grid.from_box(BOX, n)
        s = LevelSetSettings(grid_shape=n, scheme=scheme, rk_order=rk, reinit_every=0)
        phi, _ = propagate(UniformFlow(W), g, C, U, T_END, s, t_init=T_INIT)
        e = front_error(g, phi, C + W * T_END, U * T_END)
        out.append((n, e, e / g.min_spacing))
    return out


def orders(rows: list[tuple[int, float, float]]) -> list[float]:
    return [math.log2(a[1] / b[1]) for a, b in zip(rows, rows[1:])]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="51 / 101 / 201 nodes only")
    args = ap.parse_args()
    sizes = (51, 101, 201) if args.quick else (51, 101, 201, 401)
    print(f"front radius error at t = {T_END} s, w = {W.tolist()}, u_bar = {U}")
    print(f"{'scheme':>12} " + " ".join(f"{n:>18}" for n in sizes) + "   observed orders")
    for scheme, rk in SCHEMES:
        tic = time.perf_counter()
        rows = study(scheme, rk, sizes)
        cells = " ".join(f"{e:9.2e} ({c:5.3f} c)" for _, e, c in rows)
        print(f"{scheme + '+RK' + str(rk):>12} {cells}   "
              + ", ".join(f"{o:.2f}" for o in orders(rows))
              + f"   [{time.perf_counter() - tic:.1f} s]")


if __name__ == "__main__":
    main()

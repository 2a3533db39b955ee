"""Make config/flows/synthetic_wind.nc: a small, realistic 3D wind field in time.

Section 5.5's second example plays 4 pursuers against 2 evaders in MATLAB's sample ``wind``
data, which we do not have. This field stands in for it, on the section's domain
D = [0, 128]^3 m (the domain of its first, hurricane example, eqs. 123-124, and it holds all
six players). x points east, y north, z up; z = 0 is the ground. It is the sum of three
textbook pieces, each divergence-free (incompressible, as a low-level wind field nearly is):

1. **Mean wind, the neutral surface-layer log law** (Prandtl; Stull, *An Introduction to
   Boundary Layer Meteorology*, 1988, sec. 9.7): speed ``U(z) = (u_*/kappa) ln(1 + z/z_0)``,
   ``kappa = 0.41``, roughness ``z_0 = 0.1 m`` (open farmland), ``u_*`` such that
   ``U(128 m) = 22 m/s`` (u_* = 1.26 m/s, a strong-wind day). Its direction veers with height
   (Ekman-like turning), from 20 deg at the ground to 35 deg at z = 128 m (anticlockwise from
   east). Horizontal and a function of z alone: divergence-free. Gusts: a factor
   ``1 + 0.06 sin(2 pi t / T)``.
2. **A vertical-axis eddy** (a convective vortex): ``w = curl(psi e_z)`` with
   ``psi = A s(z) exp(-r^2 / 2 r_c^2)``, anticlockwise swirl peaking at 9 m/s at
   ``r_c = 18 m`` (``A = 9 r_c e^{1/2}``); ``s(z) = 1 - exp(-z / 40 m)`` brings it to rest at
   the ground. Its axis circles (60, 62) at radius 6 m once per period T.
3. **A horizontal roll vortex** (a boundary-layer roll, axis along 25 deg through (64, 64)
   at height 55 m): ``w = curl(phi a)`` for the axis direction ``a``, with
   ``phi = B s(z) (G(n, z - 55) - G(n, z + 55))`` (Gaussian core 22 m, an image vortex below
   the ground so that the vertical wind vanishes there), peak 5 m/s, its strength breathing
   by +-25 % over the period.

Any stream or vector potential gives ``div w = 0`` exactly (tested on the analytic field).
The record is periodic, T = 8 s, sampled every 1 s at t = 0..8 s (the last snapshot is the
first one, so ``time_outside: periodic`` is continuous). |w| reaches 32.1 m/s aloft (31.8
over D) and is 14-24 m/s at the six players' starting points: comparable to the players'
speeds (15-40), as the wind of the text's examples is.

Grid: x, y from -8 to 136 m every 8 m (19 nodes: one cell of margin beyond D, so a planner's
integration stage just outside the domain still reads the field, not an error), z at
0, 1, 2, 4, 6, 8, 12, 16, 20, 24 m and then every 8 m to 136 m (24 levels: finer where the
log law bends). Components stored as float32, CF-1.8 NetCDF-4 with zlib (0.84 MB).
Trilinear interpolation of these samples is the field the game sees (its error against the
analytic formulas below: ``O(h^2 |w''|)``, docs/gridded_wind.md).

Usage: python tools/make_wind_field.py [--output PATH] [--npz]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from pe_ros.core.flow.gridded_flow import WindSamples  # noqa: E402
from pe_ros.wind_files import write_netcdf, write_npz  # noqa: E402

OUTPUT = ROOT / "config" / "flows" / "synthetic_wind.nc"
PERIOD = 8.0                       # T [s]
KAPPA, Z0, U_TOP, Z_TOP = 0.41, 0.1, 22.0, 128.0
U_STAR = U_TOP * KAPPA / np.log1p(Z_TOP / Z0)
VEER = (np.radians(20.0), np.radians(35.0))     # mean direction at z = 0 and z = Z_TOP
GUST = 0.06
DAMPING_HEIGHT = 40.0              # s(z) = 1 - exp(-z / 40)
EDDY_CENTER, EDDY_ORBIT, EDDY_CORE, EDDY_PEAK = (60.0, 62.0), 6.0, 18.0, 9.0
ROLL_POINT, ROLL_AXIS, ROLL_HEIGHT, ROLL_CORE, ROLL_PEAK, ROLL_BREATH = (
    (64.0, 64.0), np.radians(25.0), 55.0, 22.0, 5.0, 0.25)

X_NODES = np.arange(-8.0, 136.0 + 1e-9, 8.0)
Y_NODES = X_NODES.copy()
Z_NODES = np.concatenate([[0.0, 1.0, 2.0, 4.0, 6.0, 8.0, 12.0, 16.0, 20.0, 24.0],
                          np.arange(32.0, 136.0 + 1e-9, 8.0)])
TIMES = np.arange(0.0, PERIOD + 1e-9, 1.0)


def synthetic_wind(x: NDArray[np.float64], y: NDArray[np.float64], z: NDArray[np.float64],
                   t: float) -> NDArray[np.float64]:
    """The analytic field [m/s] at arrays ``x, y, z`` [m] (z >= 0) and time ``t`` [s]:
    shape ``x.shape + (3,)`` (module docstring)."""
    phase = 2.0 * np.pi * t / PERIOD
    # 1. log-law mean wind, veering with height, gusting
    speed = U_STAR / KAPPA * np.log1p(z / Z0) * (1.0 + GUST * np.sin(phase))
    alpha = VEER[0] + (VEER[1] - VEER[0]) * z / Z_TOP
    u, v, w = speed * np.cos(alpha), speed * np.sin(alpha), np.zeros_like(z)
    s = 1.0 - np.exp(-z / DAMPING_HEIGHT)
    ds = np.exp(-z / DAMPING_HEIGHT) / DAMPING_HEIGHT
    # 2. vertical-axis eddy: (u, v) = (d psi/dy, -d psi/dx)
    cx = EDDY_CENTER[0] + EDDY_ORBIT * np.cos(phase)
    cy = EDDY_CENTER[1] + EDDY_ORBIT * np.sin(phase)
    rc2 = EDDY_CORE**2
    amp = EDDY_PEAK * EDDY_CORE * np.exp(0.5)
    g = amp * s * np.exp(-((x - cx) ** 2 + (y - cy) ** 2) / (2.0 * rc2))
    u = u - g * (y - cy) / rc2          # d psi / dy
    v = v + g * (x - cx) / rc2          # -d psi / dx
    # 3. roll vortex about the axis a through ROLL_POINT: w = grad(phi) x a
    #    = phi_z n_hat - phi_n e_z, with n the distance across the axis
    a = np.array([np.cos(ROLL_AXIS), np.sin(ROLL_AXIS)])
    n_hat = np.array([-a[1], a[0]])
    n = (x - ROLL_POINT[0]) * n_hat[0] + (y - ROLL_POINT[1]) * n_hat[1]
    r2 = ROLL_CORE**2
    b = ROLL_PEAK * ROLL_CORE * np.exp(0.5) * (1.0 + ROLL_BREATH * np.sin(phase + np.pi / 3))
    g1 = np.exp(-(n**2 + (z - ROLL_HEIGHT) ** 2) / (2.0 * r2))
    g2 = np.exp(-(n**2 + (z + ROLL_HEIGHT) ** 2) / (2.0 * r2))
    phi_n = b * s * (-n * g1 + n * g2) / r2
    phi_z = b * ds * (g1 - g2) + b * s * (-(z - ROLL_HEIGHT) * g1 + (z + ROLL_HEIGHT) * g2) / r2
    u = u + phi_z * n_hat[0]
    v = v + phi_z * n_hat[1]
    w = w - phi_n
    return np.stack([u, v, w], axis=-1)


def make_samples() -> WindSamples:
    """The shipped samples: the analytic field at the nodes and times above, rounded to
    float32 as stored, the last snapshot a copy of the first."""
    X, Y, Z = np.meshgrid(X_NODES, Y_NODES, Z_NODES, indexing="ij")
    snaps = np.stack([synthetic_wind(X, Y, Z, float(t)) for t in TIMES])
    snaps[-1] = snaps[0]                      # periodic record
    return WindSamples((X_NODES, Y_NODES, Z_NODES),
                       snaps.astype(np.float32).astype(float), TIMES)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--output", type=Path, default=OUTPUT, help=f"default: {OUTPUT}")
    p.add_argument("--npz", action="store_true", help="also write the .npz layout beside it")
    args = p.parse_args(argv)
    samples = make_samples()
    args.output.parent.mkdir(parents=True, exist_ok=True)
    write_netcdf(args.output, samples, attrs={
        "title": "Synthetic 3D wind over D = [0, 128]^3 m (pe_ros, section 5.5 stand-in)",
        "source": "tools/make_wind_field.py: log-law mean wind + vertical eddy + roll vortex",
        "references": "Stull (1988) sec. 9.7 (log law); docs/gridded_wind.md",
        "comment": f"periodic record, period {PERIOD:g} s; simulation time 0 = reference date",
    })
    if args.npz:
        write_npz(args.output.with_suffix(".npz"), samples)
    speeds = np.linalg.norm(samples.values, axis=-1)
    print(f"wrote {args.output} ({args.output.stat().st_size / 1e6:.2f} MB): "
          f"{'x'.join(map(str, samples.shape))} nodes x {TIMES.size} times, "
          f"max |w| = {speeds.max():.1f} m/s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""Method I vs Method II (section 2.6) over random chapter 2 scenarios.

The dissertation compares the two methods on one configuration (3.90 s vs 3.05 s). This
module draws many: pursuers uniform in a square, targets uniform in an inner square,
all targets moving with the same fixed velocity and unaffected by the flow (eq. 31), and
returns the last-capture times of both methods so the distribution of the difference can
be reported (``benchmarks/compare_methods.py``).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from ..sim.scenario import EVADER, PURSUER, Behaviour, Scenario, VehicleSpec
from .multi_target_assignment import run_sequential_pursuit


@dataclass(frozen=True)
class RandomScenarioSettings:
    """How :func:`random_scenario` draws a chapter 2 configuration of section 2.6.

    Pursuers uniform in the square ``pursuer_box^2``, targets uniform in ``target_box^2``
    [m]; every target moves with ``target_velocity`` [m/s], unaffected by the flow (eq. 31).
    """

    n_pursuers: int = 12
    n_targets: int = 3
    pursuer_box: tuple[float, float] = (-2.0, 12.0)     # square [lo, hi]^2 [m]
    target_box: tuple[float, float] = (2.0, 8.0)
    pursuer_speed: float = 1.2                          # [m/s]
    target_velocity: tuple[float, float] = (0.4, 0.5)   # [m/s]


def random_scenario(base: Scenario, rng: np.random.Generator,
                    settings: RandomScenarioSettings = RandomScenarioSettings()) -> Scenario:
    """``base`` (flow, domain, simulation) with random pursuers and targets."""
    s = settings
    P = rng.uniform(*s.pursuer_box, (s.n_pursuers, 2))
    E = rng.uniform(*s.target_box, (s.n_targets, 2))
    q = float(np.hypot(*s.target_velocity))
    vehicles = [VehicleSpec(f"p{k + 1}", PURSUER, tuple(P[k].tolist()), s.pursuer_speed)
                for k in range(s.n_pursuers)]
    vehicles += [VehicleSpec(f"e{j + 1}", EVADER, tuple(E[j].tolist()), q,
                             Behaviour("fixed_velocity", velocity=s.target_velocity), False)
                 for j in range(s.n_targets)]
    return replace(base, vehicles=tuple(vehicles), name=f"{base.name}_random")


@dataclass(frozen=True)
class MethodComparison:
    """Last-capture times of Method I and Method II (section 2.6) on the same ``k`` scenarios.

    Both arrays have shape ``(k,)`` [s]; ``inf`` where a target was never captured.
    """

    time_I: NDArray[np.float64]       # (k,) last capture, Method I [s] (inf: not captured)
    time_II: NDArray[np.float64]      # (k,) Method II [s]

    @property
    def difference(self) -> NDArray[np.float64]:
        """time_I - time_II per scenario [s]; > 0 means Method II finished first."""
        return self.time_I - self.time_II

    def summary(self) -> str:
        d = self.difference[np.isfinite(self.difference)]
        q = np.percentile(d, [0, 5, 25, 50, 75, 95, 100])
        return (f"{len(self.time_I)} scenarios; T_I - T_II [s]: mean {d.mean():.3f}, "
                f"quantiles 0/5/25/50/75/95/100% = {' / '.join(f'{v:.2f}' for v in q)}; "
                f"II faster in {np.mean(d > 1e-9):.0%}, equal in "
                f"{np.mean(np.abs(d) <= 1e-9):.0%}, slower in {np.mean(d < -1e-9):.0%}")


def compare_methods(base: Scenario, count: int, *, seed: int = 0,
                    law: str = "zermelo",
                    settings: RandomScenarioSettings = RandomScenarioSettings(),
                    ) -> MethodComparison:
    """Run Methods I and II (section 2.6) on ``count`` random variants of ``base``.

    Scenario ``k`` is drawn by :func:`random_scenario` from one generator seeded with
    ``seed``; both methods steer with ``law`` (``"zermelo"``, eqs. 8-9, or ``"rols"``,
    eqs. 13-14). Returns the two ``(count,)`` arrays of last-capture times [s].
    """
    rng = np.random.default_rng(seed)
    tI, tII = [], []
    for _ in range(count):
        sc = random_scenario(base, rng, settings)
        tI.append(run_sequential_pursuit(sc, method="I", law=law).capture_time)
        tII.append(run_sequential_pursuit(sc, method="II", law=law).capture_time)
    return MethodComparison(np.array(tI), np.array(tII))

"""Per-iteration time of GT-DDP and DDP on the pendulum (section 7.4.1) against crocoddyl.

Solvers, all on ``I theta'' + b theta' - m g l sin(theta) = u (+ s v)`` from ``[pi, 0]`` to
``[0, 0]`` over 0.5 s, 500 steps, ``L = 0.1 u^2``, ``phi = x' diag(100, 5) x``:

* ``GT-DDP``: our game solver on the game of section 7.4.1 (damping 0.1, ``R_v = 0.2``);
* ``DDP``: the same solver with the maximiser removed (``v = 0``), damping 0.1;
* ``DDP b=0``: the same without damping -- the problem crocoddyl solves below;
* ``croc Euler`` / ``croc RK4``: crocoddyl's C++ ``SolverDDP`` on that undamped pendulum
  (a pinocchio revolute joint: pinocchio's forward dynamics has no joint damping), with
  its C++ costs and ``IntegratedActionModelEuler`` / ``IntegratedActionModelRK`` (RK4),
  one thread, ``th_stop = 1e-4`` (at 1e-9 it spends its last iterations in failed line
  searches at rounding level, which inflates its per-iteration time unfairly).

Repetitions are interleaved (one solve of each solver per round) so that load on the machine
hits all of them alike; the table gives the median [min-max] over rounds of wall time per
iteration, the iteration count and the final cost of each, and the ratios to crocoddyl in the
same run. Compilation is excluded by a warm-up. Our iterations are continuous-time (RK4 on
both sweeps), crocoddyl's discrete-time, so costs agree to the discretisation error only.

Usage: ``python benchmarks/bench_gtddp.py [--repeats 7] [--n-steps 500]``
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable

import numpy as np

from pe_ros.core.gtddp.game_problems import InvertedPendulumGame, pendulum_scenario
from pe_ros.core.gtddp.gtddp import solve_gtddp


def _crocoddyl_problem(n_steps: int, t_f: float, integrator: str):  # noqa: ANN202
    """The undamped pendulum of the module docstring as a crocoddyl shooting problem, and the
    objects it refers to (keep them alive as long as the problem)."""
    import crocoddyl
    import pinocchio as pin

    game = InvertedPendulumGame(with_disturbance=False, damping=0.0)
    model = pin.Model()
    joint = model.addJoint(0, pin.JointModelRY(), pin.SE3.Identity(), "theta")
    # point mass at distance l on +z: gravity along -z gives I theta'' = m g l sin(theta)
    model.appendBodyToJoint(
        joint, pin.Inertia(game.mass, np.array([0.0, 0.0, game.length]), np.zeros((3, 3))),
        pin.SE3.Identity(),
    )
    model.gravity.linear = np.array([0.0, 0.0, -game.gravity])
    state = crocoddyl.StateMultibody(model)
    actuation = crocoddyl.ActuationModelFull(state)
    running = crocoddyl.CostModelSum(state, actuation.nu)
    # crocoddyl's costs are 0.5 w |r|^2: w = 2 R_u and 2 Q_f give u' R_u u and x' Q_f x
    running.addCost("u", crocoddyl.CostModelResidual(
        state, crocoddyl.ResidualModelControl(state, actuation.nu)), 2.0 * float(game.R_u[0, 0]))
    terminal = crocoddyl.CostModelSum(state, actuation.nu)
    terminal.addCost("x", crocoddyl.CostModelResidual(
        state, crocoddyl.ActivationModelWeightedQuad(2.0 * np.diag(game.Q_f)),
        crocoddyl.ResidualModelState(state, np.zeros(2), actuation.nu)), 1.0)

    def integrated(costs, dt: float):  # noqa: ANN001, ANN202
        dam = crocoddyl.DifferentialActionModelFreeFwdDynamics(state, actuation, costs)
        # with the default armature, calc() of crocoddyl 3.2.1 on the pinocchio 4.1.0 wheel
        # returns u / I without gravity (calcDiff has it); setting it, even to zero, takes
        # the other branch, which agrees with pinocchio.aba and with our dynamics
        dam.armature = np.zeros(1)
        data, x, u = dam.createData(), np.array([2.8, 0.5]), np.array([2.0])
        dam.calc(data, x, u)
        ours = game.dynamics(x, u, np.zeros(0), 0.0)[1]
        if not np.isclose(data.xout[0], ours, rtol=1e-12):
            raise RuntimeError(f"crocoddyl's pendulum is not ours: theta'' {data.xout[0]} "
                               f"against {ours}")
        if integrator == "euler":
            return crocoddyl.IntegratedActionModelEuler(dam, dt)
        return crocoddyl.IntegratedActionModelRK(dam, crocoddyl.RKType.four, dt)

    problem = crocoddyl.ShootingProblem(
        np.array([np.pi, 0.0]), [integrated(running, t_f / n_steps)] * n_steps,
        integrated(terminal, 0.0),
    )
    problem.nthreads = 1
    # crocoddyl keeps a reference to the pinocchio model, not a copy: the Python objects must
    # outlive the problem (without this the dynamics read freed memory: no gravity, garbage)
    return problem, (model, state, actuation, running, terminal)


def _crocoddyl_solver(n_steps: int, t_f: float, integrator: str) -> Callable[[], tuple]:
    import crocoddyl

    problem, keep = _crocoddyl_problem(n_steps, t_f, integrator)
    solver = crocoddyl.SolverDDP(problem)
    solver.th_stop = 1e-4
    xs = [problem.x0] * (problem.T + 1)
    us = [np.zeros(1)] * problem.T

    def solve() -> tuple[int, float, str]:
        assert keep
        done = solver.solve(xs, us, 100, False)
        return solver.iter, float(solver.cost), "converged" if done else "max_iterations"

    return solve


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--n-steps", type=int, default=500)
    args = parser.parse_args()
    sc = pendulum_scenario(n_steps=args.n_steps)
    ddp_game = InvertedPendulumGame(with_disturbance=False)
    undamped = InvertedPendulumGame(with_disturbance=False, damping=0.0)

    def ours(game: InvertedPendulumGame | None) -> Callable[[], tuple]:
        def solve() -> tuple[int, float, str]:
            if game is None:
                r = sc.solve()
            else:
                r = solve_gtddp(game, sc.x0, 0.0, sc.t_f, u_init=[0.0], settings=sc.settings)
            solve.last = r  # type: ignore[attr-defined]
            return r.iterations, r.cost, r.status

        return solve

    solvers: dict[str, Callable[[], tuple]] = {
        "GT-DDP": ours(None), "DDP": ours(ddp_game), "DDP b=0": ours(undamped),
    }
    try:
        solvers["croc Euler"] = _crocoddyl_solver(args.n_steps, sc.t_f, "euler")
        solvers["croc RK4"] = _crocoddyl_solver(args.n_steps, sc.t_f, "rk4")
    except ImportError:
        print("crocoddyl is not installed (pip install -r requirements/bench.txt): "
              "our solvers only")
    samples: dict[str, list[float]] = {k: [] for k in solvers}
    info: dict[str, tuple] = {}
    for solve in solvers.values():
        solve()  # warm-up: numba compilation / cache load, crocoddyl data
    for _ in range(args.repeats):
        for name, solve in solvers.items():
            tic = time.perf_counter()
            iterations, cost, status = solve()
            samples[name].append((time.perf_counter() - tic) / max(iterations, 1))
            info[name] = (iterations, cost, status)
    med = {k: 1e3 * float(np.median(v)) for k, v in samples.items()}
    print(f"pendulum, n_steps = {args.n_steps}, t_f = {sc.t_f}, {args.repeats} interleaved "
          "rounds; ms per iteration median [min-max]")
    for name, v in samples.items():
        it, cost, status = info[name]
        ms = 1e3 * np.asarray(v)
        print(f"{name:10s} {med[name]:7.3f} [{ms.min():.3f}-{ms.max():.3f}]  "
              f"{it:3d} iterations  cost {cost:.6f}  {status}")
    print(f"ratio GT-DDP / DDP: {med['GT-DDP'] / med['DDP']:.2f}")
    for ref in ("croc Euler", "croc RK4"):
        if ref in med:
            print(f"ratio to {ref}: GT-DDP {med['GT-DDP'] / med[ref]:.2f}, "
                  f"DDP {med['DDP'] / med[ref]:.2f}, DDP b=0 {med['DDP b=0'] / med[ref]:.2f}")
    r = solvers["GT-DDP"].last  # type: ignore[attr-defined]
    t, it = r.timings_s, max(r.iterations, 1)
    print("GT-DDP split per iteration (ms, last round): "
          f"linearize {1e3 * t['linearize_s'] / it:.3f}, "
          f"backward {1e3 * t['backward_s'] / it:.3f}, "
          f"forward {1e3 * t['forward_s'] / it:.3f}")  # fmt: skip
    if "croc Euler" in med:
        ok = med["GT-DDP"] <= med["croc Euler"]
        print(f"goal GT-DDP per iteration <= crocoddyl (Euler): {'met' if ok else 'NOT met'}")


if __name__ == "__main__":
    main()

"""Force evaluations per second: coilbot's coil table against magpylib direct, and robot-steps per second.

Peer: magpylib 6 ``getFT`` on a meshed ``Cylinder`` magnet (40 x 10 x 6
cells, the reference the table is tested against) with the coil as a
``Collection`` of ``Polyline`` turns, vectorised over a path of magnet
positions.  Also timed: coilbot's own magpylib path (side-wall quadrature on
``getB``, the kernel that builds the table).  coilbot: the cubic-spline table
through the compiled superposition kernel, one coil per evaluation.

Accuracy is measured, not assumed: each method's force at the same random
positions is compared with a finer ``getFT`` (64 x 16 x 8 cells); the
printed relative errors show the table is at least as accurate as the peer.

The second figure: simulated robot-steps per second (one step = one Heun
step of one robot, two force evaluations of a four-coil pattern) with 1000
robots.

Run: ``.venv/bin/python benchmarks/physics.py [--quick]``.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from coilbot.actuation import pattern_for_move
from coilbot.layout import CoilArray
from coilbot.physics import fields
from coilbot.physics.robot import Robot
from coilbot.physics.simulator import NOMINAL_NOISE, Simulator
from coilbot.physics.table import coil_table, superpose


def _best(fn, repeat: int) -> float:
    best = np.inf
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t)
    return best


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer positions for the slow peer")
    args = ap.parse_args()

    coil, robot = CoilArray(11), Robot()
    table = coil_table(coil, robot)
    rng = np.random.default_rng(0)
    n_peer = 4 if args.quick else 12
    xy_peer = rng.uniform(-7.5e-3, 7.5e-3, (n_peer, 2))

    # accuracy against a finer getFT
    F_ref, _ = fields.getft_force_torque(coil, robot, xy_peer, meshing=(64, 16, 8))
    F_peer, _ = fields.getft_force_torque(coil, robot, xy_peer, meshing=(40, 10, 6))
    F_quad, _ = fields.direct_force_torque(coil, robot, xy_peer, n_phi=24, n_z=3)
    F_tab = superpose(table, xy_peer, [[0.0, 0.0]], [1.0])[:, :3]

    def rel(F):
        return float(np.max(np.linalg.norm(F - F_ref, axis=1) / np.linalg.norm(F_ref, axis=1)))

    t_peer = _best(lambda: fields.getft_force_torque(coil, robot, xy_peer, meshing=(40, 10, 6)), 2)
    xy_quad = rng.uniform(-7.5e-3, 7.5e-3, (2000, 2))
    t_quad = _best(lambda: fields.direct_force_torque(coil, robot, xy_quad, n_phi=24, n_z=3), 2)
    xy_tab = rng.uniform(-7.5e-3, 7.5e-3, (200_000, 2))
    superpose(table, xy_tab[:10], [[0.0, 0.0]], [1.0])  # compile
    t_tab = _best(lambda: superpose(table, xy_tab, [[0.0, 0.0]], [1.0]), 5)

    peer_rate = n_peer / t_peer
    quad_rate = len(xy_quad) / t_quad
    tab_rate = len(xy_tab) / t_tab
    print("force + torque evaluations per second (one coil, per magnet position)")
    print(f"  magpylib getFT, meshed cylinder 40x10x6   {peer_rate:12.4g} /s   max rel. error {rel(F_peer):.2e}")
    print(f"  coilbot magpylib side-wall quadrature     {quad_rate:12.4g} /s   max rel. error {rel(F_quad):.2e}")
    print(f"  coilbot table (cubic spline, compiled)    {tab_rate:12.4g} /s   max rel. error {rel(F_tab):.2e}")
    print(f"  ratio table / getFT: {tab_rate / peer_rate:.4g}x   table / side-wall quadrature: "
          f"{tab_rate / quad_rate:.4g}x")

    sim = Simulator(coil, robot)
    pat = pattern_for_move(coil, (11, 11), "NE")
    R = 1000
    steps = int(round(pat.duration / sim.dt))
    start = coil.lattice.position(11, 11)
    sim.run(start, pat.coil_xy(coil), pat.currents, pat.durations * 0.01, rollouts=R, noise=NOMINAL_NOISE, seed=0)
    t_sim = _best(
        lambda: sim.run(start, pat.coil_xy(coil), pat.currents, pat.durations, rollouts=R, noise=NOMINAL_NOISE, seed=0),
        3,
    )
    print(f"simulated robot-steps per second, {R} robots, 4-coil centre->corner pattern ({steps} steps): "
          f"{R * steps / t_sim:.4g} /s ({t_sim:.3f} s per move)")


if __name__ == "__main__":
    main()

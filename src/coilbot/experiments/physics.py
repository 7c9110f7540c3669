"""The coil-array physics: equilibria, verified actuation patterns, the simulated 138 → 85 path.

Writes under ``out``:

* ``physics_equilibria.png`` — the potential landscape of one attracting
  coil and of four repelling coils around a corner (11×11 board, default
  magnet), with simulated trajectories from points around each minimum;
* ``physics_actuation.md`` / ``.json`` — every kind of waypoint move
  (interior, board edges and corners, STAY) verified over noisy rollouts
  (nominal noise: 0.2 mm start offset per axis, 5 % per-coil current, 5 %
  moment): success within 0.5 mm, reaching the nearest waypoint, final
  error, worst net vertical force, tipping ratios, and the current below
  which gravity alone would hold the magnet flat;
* ``physics_path.png`` / ``physics_path.md`` / ``.json`` — the paper's
  138 → 85 path on the 11×11 board (planned by
  :func:`coilbot.planning.shortest_path.shortest_path` with the paper's
  distance cost) followed open-loop through the actuation patterns:
  trajectories against the planned waypoints and the arrival error per
  waypoint (paper Fig. 2);
* ``physics_mdp.md`` / ``.json`` — the physics-estimated waypoint MDP
  (:func:`coilbot.mdp.physics.physics_mdp`): how many neighbourhoods
  were rolled out, the estimated success of interior and edge moves with
  Wilson intervals, and value iteration on it for 138 → 85.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from coilbot.actuation import (
    DEFAULT_PARAMS,
    GRAVITY_SAFE_PARAMS,
    representative_moves,
    simulate_path,
    verify_move,
)
from coilbot.experiments import md_table
from coilbot.files import write_json, write_text
from coilbot.layout import WAYPOINT_ACTIONS, CoilArray, Lattice
from coilbot.mdp.policy import greedy_path
from coilbot.physics.simulator import NOMINAL_NOISE, Simulator, potential_map

BOARD, START, GOAL = 11, 138, 85
MM = 1e3


def plot_equilibria(sim: Simulator, path: Path) -> Path:
    """Potential landscapes and trajectories of the two holding patterns, in board coordinates (mm)."""
    from coilbot import plots

    arr = sim.coils
    lat = arr.lattice
    p = arr.pitch
    mid = (arr.n + 1) // 2
    centre = arr.coil_xy(mid, mid)
    corner = lat.position(2 * mid, 2 * mid)
    cases = [
        ("one coil attracting (+1 A)", centre, [centre], [1.0]),
        (
            "four coils repelling (-1 A) around a corner",
            corner,
            arr.coil_xy([mid, mid, mid + 1, mid + 1], [mid, mid + 1, mid, mid + 1]),
            [-1.0] * 4,
        ),
    ]
    fig, axes = plots.plt.subplots(1, 2, figsize=(11, 5))
    for ax, (title, c0, coils, cur) in zip(axes, cases):
        xs = c0[0] + np.linspace(-1.2 * p, 1.2 * p, 121)
        ys = c0[1] + np.linspace(-1.2 * p, 1.2 * p, 121)
        U = potential_map(sim, xs, ys, coils, cur)
        U = U - U.min()
        im = ax.contourf(xs * MM, ys * MM, U * 1e6, levels=30, cmap="viridis")
        fig.colorbar(im, ax=ax, label="magnetic potential energy (µJ)")
        plots.board_axes(ax, lat, window=(xs[0] * MM, xs[-1] * MM, ys[0] * MM, ys[-1] * MM), waypoints=False,
                         grid={"color": "w", "alpha": 0.6, "zorder": 2})
        ang = np.linspace(0, 2 * np.pi, 16, endpoint=False)
        radius = 2.2e-3 if cur[0] > 0 else 1.4e-3
        starts = c0 + radius * np.column_stack([np.cos(ang), np.sin(ang)])
        roll = sim.run(starts, coils, [cur], [1.0], record_every=5)
        for k in range(len(starts)):
            ax.plot(roll.path[:, k, 0] * MM, roll.path[:, k, 1] * MM, "w-", lw=0.8)
        ax.plot(c0[0] * MM, c0[1] * MM, "r+", ms=12, mew=2)
        ax.set_title(title, fontsize=10)
    fig.suptitle("Equilibria: trajectories (white) end at the minimum (red +); coil outlines in white", fontsize=10)
    fig.tight_layout()
    return plots.save(fig, path, dpi=110, tight=False)


def actuation_rows(sim: Simulator, *, rollouts: int, seed: int = 0) -> list[dict]:
    """Verify one move of every kind; one row per move."""
    lat = sim.coils.lattice
    rows = []
    for k, (kind, start, action) in enumerate(representative_moves(sim.coils)):
        rep = verify_move(sim.coils, start, action, rollouts=rollouts, seed=seed + k, sim=sim)
        d = rep.as_dict()
        d["kind"] = kind
        d["start_state"] = lat.waypoint_number(*start)
        d["target_state"] = lat.waypoint_number(*rep.target)
        # Scaling every current by k and every duration by 1/k retraces the same path (overdamped,
        # frictionless), while |tau| / (weight radius) scales by k: the largest scale at which
        # gravity alone holds the magnet flat.
        d["gravity_flat_scale"] = float(min(1.0, 1.0 / rep.worst_gravity_torque_ratio))
        d["pressed_scale"] = _pressed_scale(sim, start, action)
        rows.append(d)
    return rows


def _pressed_scale(sim: Simulator, start, action) -> float:
    # Largest current scale (<= 1) at which the noise-free path never lifts: F_z scales with the
    # current, the weight does not, so scale = weight / max positive F_z along the path.
    from coilbot.actuation import pattern_for_move, rest_positions, simulate_pattern
    from coilbot.physics.simulator import NO_NOISE

    pat = pattern_for_move(sim.coils, start, action)
    roll = simulate_pattern(sim, pat, rest_positions(sim, [start])[0], noise=NO_NOISE, record_every=1)
    xy = pat.coil_xy(sim.coils)
    edges = np.cumsum(np.concatenate([[0.0], pat.durations]))
    worst = 0.0
    for t, pos in zip(roll.times, roll.path[:, 0]):
        ph = min(int(np.searchsorted(edges, t, side="right")) - 1, len(pat.durations) - 1)
        F, _ = sim.force_torque(pos[None], xy, pat.currents[ph])
        worst = max(worst, float(F[0, 2]))
    if worst <= 0:
        return 1.0
    return float(min(1.0, sim.robot.weight / worst))


def gravity_safe_rows(sim: Simulator, *, rollouts: int, seed: int = 0) -> list[dict]:
    """Interior moves with :data:`~coilbot.actuation.GRAVITY_SAFE_PARAMS` (0.28 A)."""
    rows = []
    for k, (kind, start, action) in enumerate(representative_moves(sim.coils)):
        if not kind.startswith("interior"):
            continue
        rep = verify_move(sim.coils, start, action, rollouts=rollouts, seed=seed + k, sim=sim,
                          params=GRAVITY_SAFE_PARAMS)
        d = rep.as_dict()
        d["kind"] = kind
        rows.append(d)
    return rows


def _gravity_markdown(rows: list[dict], rollouts: int) -> str:
    lines = [
        "",
        f"## Interior moves at {GRAVITY_SAFE_PARAMS.current:g} A (durations x {1 / GRAVITY_SAFE_PARAMS.current:.2f}), "
        f"{rollouts} rollouts",
        "",
        "Gravity alone keeps the magnet flat here (tip (gravity) < 1), the issue's literal criterion.",
        "",
        md_table(
            ["kind", "move", "success", "lift (mN)", "tip", "tip (gravity)", "duration (s)"],
            [[r["kind"], r["action"], f"{r['success_rate']:.3f}", f"{r['worst_lift'] * MM:.3f}",
              f"{r['worst_torque_ratio']:.2f}", f"{r['worst_gravity_torque_ratio']:.2f}", f"{r['duration']:.2f}"]
             for r in rows],
        ),
    ]
    return "\n".join(lines) + "\n"


def _actuation_markdown(rows: list[dict], rollouts: int) -> str:
    lines = [
        f"# Actuation patterns verified on the {BOARD}x{BOARD} board ({rollouts} noisy rollouts per move)",
        "",
        "Nominal noise, independent per rollout: start offset 0.2 mm per axis, each coil's current 5 %, magnet moment "
        "5 %.",
        "Success: ends within 0.5 mm of the target. Reached: ends nearer the target than any other waypoint (the MDP's",
        "outcome). Lift: largest net vertical force F_z - weight over all rollouts (negative = pressed to the glass).",
        "Tip: largest |tau_xy| / ((weight - F_z) radius), the disc tips about its rim above 1. Tip (gravity): the same "
        "with",
        "gravity alone as the restoring torque; 'gravity-flat scale' is the factor on every current (durations divided",
        "by it) at which that ratio stays below 1 along the same path; 'pressed scale' the factor below which the",
        "noise-free path never lifts. Every rollout starts where the start waypoint's hold leaves the robot (on the",
        "waypoint in the interior, ~1 mm beyond the edge at edge corners). Full current 1 A (interior moves) and",
        "0.3 A (edge moves); default drag 0.1 N s/m.",
        "",
    ]
    table_rows = []
    for r in rows:
        tq = r["worst_torque_ratio"]
        tq = f"{tq:.2f}" if isinstance(tq, float) else "lifted"
        table_rows.append([
            r["kind"], f"{r['start_state']} {tuple(r['start'])}", r["action"], r["target_state"],
            f"{r['success_rate']:.3f}", f"{r['reached_rate']:.3f}", f"{r['lost_rate']:.3f}",
            f"{r['median_error'] * MM:.3f}",
            f"{r['p99_error'] * MM:.3f}", f"{r['worst_lift'] * MM:.3f}", f"{r['lifted_rate']:.3f}", tq,
            f"{r['worst_gravity_torque_ratio']:.2f}", f"{r['gravity_flat_scale']:.2f}", f"{r['pressed_scale']:.2f}",
            f"{r['duration']:.2f}", "yes" if r["meets_bar"] else "no",
        ])
    lines.append(md_table(
        ["kind", "start", "move", "target", "success", "reached", "lost", "median err (mm)", "p99 err (mm)",
         "lift (mN)",
         "lifted", "tip", "tip (gravity)", "gravity-flat scale", "pressed scale", "duration (s)", "meets bar"],
        table_rows,
    ))
    interior = [r for r in rows if r["kind"].startswith("interior")]
    ok = all(r["meets_bar"] for r in interior)
    lines += [
        "",
        f"Interior moves: {'all' if ok else 'NOT all'} meet the bar (>= 99 % within 0.5 mm, pressed down, tip < 1).",
        "Board-edge corners cannot be held: with only the two coils on the board side, the return-flux maximum lies",
        "about 1 mm beyond the edge, so the robot settles there (nearest waypoint still the corner, but > 0.5 mm off).",
        "Every coil is then on one side of the robot and presses it down weakly, so edge moves run at 0.3 A.",
        "Centre -> edge corner: off-board corner coils are replaced by their mirrors through the robot's coil, which",
        "attract and push the robot onto the edge corner (without them about half slide to the corner below).",
        "Edge corner -> centre starts from that rest beyond the edge: the target and the mirrored side coils repel",
        "to slide it along the edge, then the target attracts at 0.15 A (a full pull from outside a coil lifts and",
        "tips the magnet), then at 1 A once inside.",
    ]
    return "\n".join(lines) + "\n"


def planned_path(n: int = BOARD, start: int = START, goal: int = GOAL) -> list[tuple[int, int]]:
    """Lattice points of the 138 → 85 path: the planner's (distance cost), else a route built from ``Lattice.step``."""
    lat = Lattice(n)
    try:
        from coilbot.planning.shortest_path import shortest_path

        return [tuple(map(int, p)) for p in shortest_path(n, start, goal, cost="distance").points]
    except ImportError:  # planner not installed: diagonal steps toward the goal
        r, c = lat.waypoint_point(start)
        gr, gc = lat.waypoint_point(goal)
        pts = [(r, c)]
        while (r, c) != (gr, gc):
            dr = -1 if gr < r else 1
            dc = -1 if gc < c else 1
            if r == gr:
                dr = 1 if r + 1 < lat.size else -1
            if c == gc:
                dc = 1 if c + 1 < lat.size else -1
            name = {(-1, 1): "NE", (1, 1): "SE", (1, -1): "SW", (-1, -1): "NW"}[(dr, dc)]
            r, c = lat.step(r, c, name)
            pts.append((r, c))
        return pts


def plot_path(run, n: int, path: Path, *, shown: int = 8) -> Path:
    """Simulated trajectories against the planned waypoints, and arrival errors (paper Fig. 2)."""
    from coilbot import plots

    lat = Lattice(n)
    fig, (ax, ax2) = plots.plt.subplots(1, 2, figsize=(12, 5.2), gridspec_kw={"width_ratios": [1.3, 1]})
    ideal = run.ideal * MM
    lo = ideal.min(axis=0) - 4
    hi = ideal.max(axis=0) + 4
    plots.board_axes(ax, lat, window=(lo[0], hi[0], lo[1], hi[1]), waypoints=False)
    for k in range(min(shown, run.path.shape[1])):
        ax.plot(run.path[:, k, 0] * MM, run.path[:, k, 1] * MM, "-", lw=0.8, color="tab:blue", alpha=0.6,
                label="simulated (nominal noise)" if k == 0 else None)
    ax.plot(ideal[:, 0], ideal[:, 1], "r--o", lw=1.2, ms=3, label="planned waypoints")
    plots.mark_start_goal(ax, lat, lat.waypoint_number(*run.points[0]), lat.waypoint_number(*run.points[-1]))
    ax.legend(fontsize=8, loc="best")
    ax.set_title(f"{START} -> {GOAL} followed open loop through the actuation patterns", fontsize=10)
    err = run.arrival_error * MM
    k = np.arange(err.shape[0])
    ax2.plot(k, np.median(err, axis=1), "b-o", ms=3, label="median")
    ax2.plot(k, np.percentile(err, 99, axis=1), "r-s", ms=3, label="99th percentile")
    ax2.axhline(0.5, color="0.5", ls=":", label="0.5 mm")
    ax2.set_xlabel("waypoint along the path")
    ax2.set_ylabel("distance from planned waypoint (mm)")
    ax2.legend(fontsize=8)
    ax2.set_title(f"arrival error over {err.shape[1]} rollouts", fontsize=10)
    fig.tight_layout()
    return plots.save(fig, path, dpi=110, tight=False)


def _path_summary(run, n: int) -> dict:
    lat = Lattice(n)
    err = run.arrival_error
    return {
        "board": n,
        "path": [lat.waypoint_number(*p) for p in run.points],
        "actions": list(run.actions),
        "rollouts": int(err.shape[1]),
        "duration_s": float(run.times[-1]),
        "all_arrivals_within_0.5mm_rate": float(np.mean(run.success)),
        "arrival_error_median_mm": [float(x) for x in np.median(err, axis=1) * MM],
        "arrival_error_p99_mm": [float(x) for x in np.percentile(err, 99, axis=1) * MM],
        "max_cross_track_median_mm": float(np.median(run.cross_track) * MM),
        "max_cross_track_max_mm": float(np.max(run.cross_track) * MM),
        "always_pressed_rate": float(np.mean(run.max_lift < 0)),
        "never_tipped_rate": float(np.mean(run.max_torque_ratio < 1)),
    }


def _path_markdown(s: dict) -> str:
    return "\n".join([
        f"# Simulated path {START} -> {GOAL} on the {BOARD}x{BOARD} board ({s['rollouts']} rollouts, nominal noise)",
        "",
        f"Path ({len(s['actions'])} moves): {' '.join(map(str, s['path']))}",
        f"Moves: {' '.join(s['actions'])}; open loop, {s['duration_s']:.2f} s.",
        "",
        md_table(["measure", "value"], [
            ["every arrival within 0.5 mm", f"{s['all_arrivals_within_0.5mm_rate']:.3f}"],
            ["final arrival error, median / p99 (mm)",
             f"{s['arrival_error_median_mm'][-1]:.3f} / {s['arrival_error_p99_mm'][-1]:.3f}"],
            ["worst arrival error p99 along the path (mm)", f"{max(s['arrival_error_p99_mm'][1:]):.3f}"],
            ["largest distance from the planned polyline, median / max (mm)",
             f"{s['max_cross_track_median_mm']:.3f} / {s['max_cross_track_max_mm']:.3f}"],
            ["pressed to the glass throughout", f"{s['always_pressed_rate']:.3f}"],
            ["never tipped", f"{s['never_tipped_rate']:.3f}"],
        ]),
        "",
        "The robot is pulled off each straight diagonal toward the three repelling coils first (the pull phase),",
        "so it crosses the planned line rather than following it; every arrival re-centres it on a waypoint,",
        "so errors do not accumulate along the path.",
    ]) + "\n"


def mdp_summary(n: int, *, rollouts: int, seed: int = 0) -> dict:
    """Physics-estimated MDP: move success by neighbourhood and value iteration 138 → 85."""
    from coilbot.mdp.physics import physics_mdp
    from coilbot.planning import value_iteration

    lat = Lattice(n)
    est = physics_mdp(n, rollouts=rollouts, seed=seed, goal=GOAL)
    stats = est.outcomes
    P = stats.probabilities
    rows = []
    for kind, start, action in representative_moves(n):
        s = lat.waypoint_number(*start) - 1
        a = WAYPOINT_ACTIONS.index(action)
        t = lat.waypoint_number(*lat.step(*start, action)) - 1
        rows.append({
            "kind": kind, "start": s + 1, "action": action, "target": t + 1, "p_target": float(P[s, a, t]),
            "ci_low": float(stats.ci_low[s, a, t]), "ci_high": float(stats.ci_high[s, a, t]),
            "p_off": float(P[s, a, -1]), "trials": int(stats.trials[s, a]),
        })
    vi = value_iteration(est.mdp)
    mdp = est.mdp
    path, _ = greedy_path(mdp, vi.policy, mdp.state_index(START), cap=4 * n * n)
    return {
        "board": n, "rollouts_per_group": rollouts, "groups": stats.groups, "moves": rows,
        "value_iteration": {"sweeps": int(vi.iterations), "V_start": float(vi.V[mdp.state_index(START)]),
                            "most_likely_path": [mdp.states[k] for k in path]},
    }


def _mdp_markdown(s: dict) -> str:
    lines = [
        f"# Physics-estimated waypoint MDP ({s['board']}x{s['board']}, {s['rollouts_per_group']} rollouts per "
        f"neighbourhood)",
        "",
        f"{s['groups']} distinct neighbourhoods rolled out (translation symmetry; interior moves share one per "
        f"action).",
        "p(target) is the fraction of rollouts ending nearest the intended waypoint; 95 % Wilson interval.",
        "",
        md_table(
            ["kind", "start", "move", "target", "p(target)", "95 % CI", "p(off)", "rollouts"],
            [[r["kind"], r["start"], r["action"], r["target"], f"{r['p_target']:.3f}",
              f"[{r['ci_low']:.3f}, {r['ci_high']:.3f}]", f"{r['p_off']:.3f}", r["trials"]] for r in s["moves"]],
        ),
    ]
    v = s["value_iteration"]
    lines += [
        "",
        f"Value iteration (goal {GOAL}, -5 per step, +500 goal, -500 off, gamma 0.9): {v['sweeps']} sweeps, "
        f"V({START}) = {v['V_start']:.4g}.",
        f"Most likely path under the optimal policy: {' '.join(map(str, v['most_likely_path']))}",
    ]
    return "\n".join(lines) + "\n"


def reproduce(out: Path, *, quick: bool, full: bool) -> list[Path]:
    """Write the physics figures and tables under ``out``; return their paths.

    ``quick`` uses 200 rollouts per move (1000 otherwise) and fewer for the
    path and the estimated MDP; ``full`` changes nothing more (the coil table
    ships with the package).
    """
    out = Path(out)
    sim = Simulator(CoilArray(BOARD))
    written = [plot_equilibria(sim, out / "physics_equilibria.png")]

    rollouts = 200 if quick else 1000
    rows = actuation_rows(sim, rollouts=rollouts)
    safe_rollouts = 200 if quick else 500
    safe = gravity_safe_rows(sim, rollouts=safe_rollouts)
    written += [
        write_json(out / "physics_actuation.json", {
            "board": BOARD, "rollouts": rollouts, "noise": NOMINAL_NOISE.__dict__,
            "params": dict(DEFAULT_PARAMS.__dict__), "drag_N_s_per_m": sim.drag, "rows": rows,
            "gravity_safe": {"params": dict(GRAVITY_SAFE_PARAMS.__dict__), "rollouts": safe_rollouts, "rows": safe},
        }),
        write_text(out / "physics_actuation.md",
                   _actuation_markdown(rows, rollouts) + _gravity_markdown(safe, safe_rollouts)),
    ]

    run = simulate_path(sim, planned_path(), rollouts=50 if quick else 200, seed=0)
    summary = _path_summary(run, BOARD)
    written += [
        plot_path(run, BOARD, out / "physics_path.png"),
        write_json(out / "physics_path.json", summary),
        write_text(out / "physics_path.md", _path_markdown(summary)),
    ]

    ms = mdp_summary(BOARD, rollouts=50 if quick else 200)
    written += [write_json(out / "physics_mdp.json", ms), write_text(out / "physics_mdp.md", _mdp_markdown(ms))]
    return written

"""Several robots on the paper's 11x11 board (issue 11, item 5).

Writes under ``out``:

* ``multi_robot.md`` / ``.json`` — the separation rule derived from the
  physics (per move type and direction, against the paper's "approximately
  15 mm apart"), how far each move's coils act, a re-check of the table's
  closest calls and of pairs of *moving* robots at the tightest spacing
  the rule allows; joint planning of 2, 4 and 8 robots over random
  instances (success, makespan, sum of costs, planning time); the closed
  loop on the virtual rig over the same instances (success, closest
  approach, final errors, contacts);
* ``multi_robot_rule.png`` — which held neighbours each move type tolerates;
* ``multi_robot_run.png`` / ``.avi`` — one joint closed-loop run.

The table itself is shipped (:func:`coilbot.actuation.separation.separation_table`,
1000 rollouts per configuration); ``full`` derives it again.
"""

from __future__ import annotations

import csv
import io
import json
import os
import time
from pathlib import Path

import numpy as np

from coilbot.experiments import md_table
from coilbot.files import write_json, write_text

BOARD = 11
ROBOTS = (2, 4, 8)
PAPER_SEPARATION_MM = 15.0

#: The move kinds shown in the tables: the representative moves of each type (first of each kind).
KINDS = (
    ("interior centre->corner", (11, 11), "NE"), ("interior corner->centre", (12, 10), "NE"),
    ("interior stay at centre", (11, 11), "STAY"), ("interior stay at corner", (12, 12), "STAY"),
    ("centre->corner on top edge", (1, 11), "NE"), ("corner on top edge->centre", (0, 12), "SW"),
    ("stay at top-edge corner", (0, 12), "STAY"), ("centre->board corner", (1, 1), "NW"),
    ("board corner->centre", (0, 0), "SE"), ("stay at board corner", (0, 0), "STAY"),
)


def _sizes(quick: bool) -> dict:
    return {"verify": 6 if quick else 100, "verify_rollouts": 200 if quick else 1000, "pairs": 4 if quick else 16,
            "instances": 10 if quick else 100, "loops": 1 if quick else 100, "time_limit": 1.0 if quick else 10.0}


def joint_recorder():
    """A :class:`~coilbot.experiments.closed_loop.Recorder` captioned with the phase and every robot's state."""
    from coilbot.experiments.closed_loop import Recorder

    return Recorder(caption=lambda e: f"phase {e.step}  states {' '.join(map(str, e.states)) or 'lost'}")


def joint_log_csv(log) -> str:
    """The joint loop's log as CSV text: one row per robot and observation."""
    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow(["step", "time_s", "robot", "state", "x_mm", "y_mm", "move", "true_x_mm", "true_y_mm", "replanned"])
    for e in log:
        for i, state in enumerate(e.states):
            true = e.true_xy_mm[i] if e.true_xy_mm else (None, None)
            w.writerow([e.step, f"{e.time_s:.3f}", i, state, *e.xy_mm[i], e.moves[i] if e.moves else "", *true,
                        int(e.replanned)])
    return buf.getvalue()


# -- the rule -----------------------------------------------------------------------------


def _kind_rows(sep) -> list[dict]:
    from coilbot.actuation.separation import ray_summary

    types, _ = sep.moves.frames
    tab = sep.table
    rate = {str(t): float(r) for t, r in zip(tab.move_types, tab.mover_alone)}
    out = []
    for kind, start, action in KINDS:
        m = int(sep.moves.move_id(sep.moves.board.lattice.waypoint_number(*start) - 1, action))
        rays = ray_summary(sep, start, action) if sep.usable[m] else []
        mins = [r["min_mm"] for r in rays if r["min_mm"] is not None]
        out.append({"kind": kind, "start": list(start), "move": action, "alone": rate.get(types[m], 0.0),
                    "usable": bool(sep.usable[m]), "rays": rays, "worst_mm": max(mins) if mins else None,
                    "coils": len(sep.moves.patterns[m].coils), "duration_s": sep.moves.patterns[m].duration})
    return out


def _stiffness(sim, point) -> float:
    """Restoring force per metre of a waypoint's hold (finite difference over +-0.1 mm), N/m."""
    from coilbot.actuation import pattern_for_move

    pat = pattern_for_move(sim.coils, point, "STAY")
    xy = sim.coils.lattice.position(*point)
    h = 0.1e-3
    F, _ = sim.force_torque(np.array([xy + [h, 0.0], xy - [h, 0.0]]), pat.coil_xy(sim.coils), pat.currents[0])
    return float((F[1, 0] - F[0, 0]) / (2 * h))


def field_reach(sep) -> dict:
    """How far each usable move type's coils act: the distance beyond which they cannot move a held robot 0.5 mm.

    The bar is the force that displaces the weakest hold (a corner's) by
    0.5 mm, ``k_corner * 0.5 mm``; the coils' largest in-plane force on a
    magnet over the move's phases is found along rays from the start, and
    compared with the magnet-magnet force at the same distance.
    """
    from coilbot.actuation import pattern_for_move
    from coilbot.actuation.patterns import SUCCESS_RADIUS
    from coilbot.physics.pairs import pair_table
    from coilbot.physics.simulator import Simulator

    sim = Simulator(sep.moves.board)
    k = {"centre": _stiffness(sim, (11, 11)), "corner": _stiffness(sim, (12, 12))}
    bar = k["corner"] * SUCCESS_RADIUS
    dist = np.linspace(2.5e-3, 30e-3, 111)
    angles = np.linspace(0, 2 * np.pi, 16, endpoint=False)
    out = {"stiffness_N_per_m": k, "bar_N": bar, "moves": []}
    for kind, start, action in KINDS[:4]:
        pat = pattern_for_move(sim.coils, start, action)
        xy0 = sim.coils.lattice.position(*start)
        pts = xy0 + (dist[:, None, None] * np.stack([np.cos(angles), np.sin(angles)], axis=-1)).reshape(-1, 2)
        peak = np.zeros(len(pts))
        for row in pat.currents:
            F, _ = sim.force_torque(pts, pat.coil_xy(sim.coils), row)
            peak = np.maximum(peak, np.linalg.norm(F[:, :2], axis=1))
        peak = peak.reshape(len(dist), len(angles)).max(axis=1)
        reach = float(dist[np.flatnonzero(peak >= bar).max()]) if np.any(peak >= bar) else 0.0
        out["moves"].append({"kind": kind, "coils": [list(c) for c in pat.coils], "reach_mm": reach * 1e3})
    pair = pair_table(sim.robot.magnet).force(dist, sim.robot.moment, sim.robot.moment)
    out["pair_reach_mm"] = float(dist[np.flatnonzero(pair >= bar).max()] * 1e3)
    for mm in (10, 15):
        out[f"pair_force_{mm}mm_mN"] = float(pair_table(sim.robot.magnet).force(mm * 1e-3, sim.robot.moment,
                                                                                sim.robot.moment) * 1e3)
    return out


def deciding_rows(kinds) -> list[int]:
    """Table rows that set the rays' distances: on each ray the farthest refused (not a clash) and the next one."""
    rows = set()
    for k in kinds:
        for ray in k["rays"]:
            refused = [j for j, v in enumerate(ray["verdict"]) if v and v != "clash"]
            if refused:
                j = refused[-1]
                rows.update(r for r in ray["row"][j:j + 2] if r >= 0)
    return sorted(rows)


def reverify(sep, rows, rollouts: int, seed: int = 1) -> list[dict]:
    """Simulate these table rows again with fresh noise: the verdicts and rates against the table's."""
    from coilbot.actuation.separation import BoardMoves, simulate_configuration
    from coilbot.layout import CoilArray
    from coilbot.physics.simulator import Simulator

    tab = sep.table
    boards = {sep.n: (sep.moves, Simulator(sep.moves.board))}
    rng = np.random.default_rng(seed)
    out = []
    for r in rows:
        n, m, w = int(tab.example_n[r]), int(tab.example_move[r]), int(tab.example_neighbour[r])
        if n not in boards:
            moves = BoardMoves(CoilArray(n))
            boards[n] = (moves, Simulator(moves.board))
        moves, sim = boards[n]
        again = simulate_configuration(sim, moves.patterns[m], moves.hold(w), rollouts=rollouts, rng=rng)
        out.append({"row": int(r), "distance_mm": float(np.hypot(tab.dr[r], tab.dc[r]) * 2.52),
                    "table": [float(tab.mover_rate[r]), float(tab.neighbour_rate[r]), bool(tab.allowed[r])],
                    "again": [again["mover_rate"], again["neighbour_rate"], again["allowed"]]})
    return out


def moving_pairs(sep, count: int, rollouts: int, seed: int = 2) -> list[dict]:
    """Two robots both moving, at the closest spacings the rule allows; both must meet the bar."""
    from coilbot.actuation.separation import SUCCESS_RATE, simulate_configuration
    from coilbot.physics.simulator import Simulator

    moves, lat = sep.moves, sep.moves.board.lattice
    sim = Simulator(moves.board)
    centre = [int(moves.move_id(lat.waypoint_number(*p) - 1, a)) for _, p, a in KINDS[:2]]
    cand = np.flatnonzero(sep.usable & ~moves.is_hold(np.arange(len(sep.usable))))
    picks = []
    for m in centre:
        ok = cand[sep.compatible(np.full(len(cand), m), cand)]
        d = np.linalg.norm(moves.points[moves.waypoint(ok)] - moves.points[moves.waypoint(m)], axis=1)
        picks += [(m, int(b)) for b in ok[np.argsort(d, kind="stable")][: (count + 1) // 2]]
    rng = np.random.default_rng(seed)
    out = []
    for a, b in picks[:count]:
        res = simulate_configuration(sim, moves.patterns[a], moves.patterns[b], rollouts=rollouts, rng=rng)
        pa, pb = moves.patterns[a], moves.patterns[b]
        out.append({"a": [list(pa.start), pa.action], "b": [list(pb.start), pb.action],
                    "start_distance_mm": float(np.hypot(*np.subtract(pa.start, pb.start)) * 2.52),
                    "rates": [res["mover_rate"], res["neighbour_rate"]], "contacts": res["contacts"],
                    "ok": bool(res["contacts"] == 0 and min(res["mover_rate"], res["neighbour_rate"]) >= SUCCESS_RATE)})
    return out


# -- planning and the closed loop ---------------------------------------------------------------


def instances(rule, robots: int, count: int, seed: int) -> list:
    """Random problems (starts and goals the rule allows), fixed seed."""
    from coilbot.planning.mapf import random_problem

    rng = np.random.default_rng(seed)
    return [random_problem(rule, robots, rng) for _ in range(count)]


def planning_stats(rule, problems, *, time_limit: float = 10.0) -> dict:
    """Plan every problem with ``mapf.plan`` (auto); success, makespan, sum of costs, time, validity."""
    from coilbot.planning.mapf import InfeasiblePlan, plan
    from coilbot.planning.mapf.validate import min_separation, validate_plan

    rows = []
    for p in problems:
        t = time.perf_counter()
        try:
            jp = plan(p, time_limit=time_limit)
        except InfeasiblePlan as exc:
            rows.append({"solved": False, "seconds": time.perf_counter() - t, "reason": exc.reason,
                         "message": str(exc)})
            continue
        seconds = time.perf_counter() - t
        check = validate_plan(rule, p.starts, p.goals, jp.paths)
        rows.append({"solved": True, "seconds": seconds, "makespan": jp.makespan, "sum_of_costs": jp.sum_of_costs,
                     "planner": jp.planner, "optimal": bool(jp.optimal), "valid": check.ok,
                     "min_separation_mm": min_separation(rule.graph, jp.paths) * rule.graph.unit_m * 1e3,
                     "labels": jp.labels.tolist()})
    return _summary(rows)


def _summary(rows) -> dict:
    ok = [r for r in rows if r["solved"]]
    def med(key):
        return float(np.median([r[key] for r in ok])) if ok else None

    return {"instances": len(rows), "solved": len(ok), "valid": sum(r["valid"] for r in ok),
            "optimal": sum(r["optimal"] for r in ok), "median_makespan": med("makespan"),
            "median_sum_of_costs": med("sum_of_costs"),
            "median_ms": float(np.median([r["seconds"] for r in rows]) * 1e3),
            "max_ms": float(max(r["seconds"] for r in rows) * 1e3), "rows": rows}


def _first_plan_cached(plan_from, starts, row):
    # the loop's first plan is the planning study's (same planner, same problem): reuse it, plan afresh after
    from coilbot.errors import BadInput

    def cached(states):
        if list(states) == list(starts) and row is not None:
            if not row["solved"]:
                raise BadInput(row["message"])
            return np.asarray(row["labels"])
        return plan_from(states)

    return cached


def closed_loops(rule, problems, camera, *, plans=None, recorder=None, max_steps: int = 80,
                 time_limit: float = 10.0) -> dict:
    """Run every problem on the virtual rig; success, closest approach, final errors, contacts.

    ``plans``: the planning study's rows (:func:`planning_stats`), whose plans the loops start from.
    """
    from coilbot.control.joint import joint_planner
    from coilbot.control.loop import VirtualRig

    rows = []
    for k, p in enumerate(problems):
        starts, goals = [p.label(s) for s in p.starts], [p.label(g) for g in p.goals]
        plan_from = _first_plan_cached(joint_planner(BOARD, goals, rule=rule, time_limit=time_limit), starts,
                                       None if plans is None else plans[k])
        t = time.perf_counter()
        with VirtualRig(BOARD, starts, seed=k, camera=camera) as rig:
            res = rig.run_joint(goals, plan_from, max_steps=max_steps, on_frame=recorder if k == 0 else None)
        rows.append({"seconds": time.perf_counter() - t, "result": res.as_json(), "log": res.log if k == 0 else None})
    ok = [r["result"] for r in rows]
    errs = [e for r in ok if all(r["reached"]) for e in r["final_error_mm"]]  # of the runs that arrived
    seps = [r["min_separation_mm"] for r in ok if r["min_separation_mm"] is not None]
    return {"runs": len(ok), "success": sum(all(r["reached"]) for r in ok),
            "contacts": sum(r["contacts"] or 0 for r in ok), "min_separation_mm": min(seps) if seps else None,
            "median_final_error_mm": float(np.median(errs)) if errs else None,
            "max_final_error_mm": float(max(errs)) if errs else None,
            "replans": sum(r["replans"] for r in ok), "median_phases": float(np.median([r["steps"] for r in ok])),
            "max_total_current_a": max(r["max_total_current_a"] for r in ok),
            "median_s": float(np.median([r["seconds"] for r in rows])),
            "stops": sorted({r["stop_reason"] for r in ok if not all(r["reached"])}), "rows": rows}


# -- figures ----------------------------------------------------------------------------------

_COLOURS = {"": "tab:green", "clash": "tab:orange", "mover": "tab:red", "neighbour": "tab:purple",
            "contact": "k"}


def _rule_figure(sep, path: Path) -> Path:
    from coilbot import plots
    from coilbot.actuation.separation import refusal

    lat = sep.moves.board.lattice
    R = sep.table.radius
    fig, axes = plots.plt.subplots(2, 2, figsize=(10, 10))
    for ax, (kind, start, action) in zip(axes.ravel(), KINDS[:4]):
        m = int(sep.moves.move_id(lat.waypoint_number(*start) - 1, action))
        rel = sep.moves.points - np.array(start)
        near = np.flatnonzero((np.sum(rel * rel, axis=1) <= R * R) & np.any(rel != 0, axis=1))
        rows = sep.rows(np.full(len(near), m), near)
        x0, y0 = plots.board_xy(lat, [start])[0]
        half = (R + 1.5) * lat.pitch / 2 * 1e3
        plots.board_axes(ax, lat, window=(x0 - half, x0 + half, y0 - half, y0 + half), waypoints=False)
        seen = set()
        for w, r in zip(near, rows):
            why = refusal(sep.table, int(r)) if r >= 0 else ("" if r == -1 else "unholdable")
            x, y = plots.board_xy(lat, [sep.moves.points[w]])[0]
            label = {"": "tolerated"}.get(why, why) if why not in seen else None
            seen.add(why)
            ax.plot(x, y, "o", ms=7, color=_COLOURS.get(why, "0.6"), label=label)
        target = sep.moves.patterns[m].target
        (tx, ty), = plots.board_xy(lat, [target])
        ax.annotate("", (tx, ty), (x0, y0), arrowprops={"arrowstyle": "->", "lw": 2.5, "color": "k"})
        ax.plot(x0, y0, "s", ms=9, color="k")
        ax.add_patch(plots.plt.Circle((x0, y0), PAPER_SEPARATION_MM, fill=False, ls="--", color="0.3"))
        ax.set_title(f"{kind} ({action})", fontsize=10)
        ax.legend(loc="lower left", fontsize=7)
    fig.suptitle("Held neighbours each move tolerates (derived from rollouts); dashed: the paper's 15 mm")
    return plots.save(fig, path)


def _run_figure(loop_row, problem, lat, path: Path) -> Path:
    from coilbot import plots

    fig, ax = plots.plt.subplots(figsize=(6, 6))
    plots.board_axes(ax, lat, waypoints=False)
    log = loop_row["log"]
    for i in range(problem.n_robots):
        true = np.array([e.true_xy_mm[i] for e in log if e.true_xy_mm])
        line, = ax.plot(*true.T, "-", lw=2, label=f"robot {i}")
        s, g = plots.board_xy(lat, [lat.waypoint_point(problem.label(problem.starts[i])),
                                    lat.waypoint_point(problem.label(problem.goals[i]))])
        ax.plot(*s, "o", ms=9, color=line.get_color())
        ax.plot(*g, "*", ms=14, color=line.get_color())
    res = loop_row["result"]
    ax.set_title(f"{problem.n_robots} robots, closed loop: {sum(res['reached'])} reached in {res['steps']} phases, "
                 f"closest {res['min_separation_mm']:.1f} mm", fontsize=9)
    ax.legend(loc="lower left", fontsize=8)
    return plots.save(fig, path)


# -- the report ---------------------------------------------------------------------------------


def _rule_md(kinds, reach, checks, pairs) -> list[str]:
    from coilbot.actuation.separation import RAY_DIRECTIONS

    def mm(v):
        return "—" if v is None else f"{v:.1f}"

    rows = [[k["kind"], f"{tuple(k['start'])} {k['move']}", f"{k['alone']:.3f}", "yes" if k["usable"] else "no",
             *([mm(r["min_mm"]) for r in k["rays"]] if k["rays"] else ["refused at any distance"] + [""] * 7),
             mm(k["worst_mm"])] for k in kinds]
    out = ["## The separation rule, derived", "",
           "Smallest centre distance (mm) from the mover's start at which a robot held at a waypoint in each "
           "direction is tolerated (and every farther one on that ray): the mover still ends within 0.5 mm of "
           "its target and the held robot within 0.5 mm of its waypoint in >= 99 % of rollouts, no contact, no "
           "coil driven at two currents.  `alone`: the move's own success rate without a neighbour.", "",
           md_table(["move", "example", "alone", "usable", *RAY_DIRECTIONS, "worst"], rows, "llrl" + "r" * 9), ""]
    out += ["How far each move's coils act: beyond this distance its coils' largest force on a magnet is below "
            f"{reach['bar_N'] * 1e3:.3f} mN, what displaces the weakest hold (a corner's, "
            f"{reach['stiffness_N_per_m']['corner']:.2f} N/m; a centre's {reach['stiffness_N_per_m']['centre']:.2f} "
            f"N/m) by 0.5 mm.  The magnet-magnet force stays above that bar out to {reach['pair_reach_mm']:.1f} mm "
            f"({reach['pair_force_15mm_mN']:.3f} mN at 15 mm).", "",
            md_table(["move", "coils driven", "field reach (mm)"],
                     [[m["kind"], len(m["coils"]), f"{m['reach_mm']:.1f}"] for m in reach["moves"]], "lrr"), ""]
    agree = sum(c["table"][2] == c["again"][2] for c in checks)
    worst = max((abs(a - b) for c in checks for a, b in zip(c["table"][:2], c["again"][:2])), default=0.0)
    flips = [f"{c['distance_mm']:.1f} mm ({min(c['table'][:2]):.3f} -> {min(c['again'][:2]):.3f})"
             for c in checks if c["table"][2] != c["again"][2]]
    out += [f"Re-check with fresh noise ({len(checks)} configurations that set the distances above: on each "
            f"ray the farthest refused one and the next): {agree}/{len(checks)} verdicts agree; the success rates "
            f"differ by at most {worst:.3f}."
            + (f"  The flips sit on the bar (lower of the two rates, table -> again): {', '.join(flips)}." if flips
               else ""), "",
            f"Pairs of moving robots at the closest spacing the rule allows: {sum(p['ok'] for p in pairs)}/"
            f"{len(pairs)} meet the bar for both robots.", ""]
    out += [md_table(["robot a", "robot b", "start distance (mm)", "success a", "success b", "contacts", "ok"],
                     [[f"{tuple(p['a'][0])} {p['a'][1]}", f"{tuple(p['b'][0])} {p['b'][1]}",
                       f"{p['start_distance_mm']:.1f}", f"{p['rates'][0]:.3f}", f"{p['rates'][1]:.3f}",
                       p["contacts"], "yes" if p["ok"] else "NO"] for p in pairs], "llrrrrl"), ""]
    return out


def _rate(sep, start, action, neighbour) -> tuple[float, float]:
    lat = sep.moves.board.lattice
    m = int(sep.moves.move_id(lat.waypoint_number(*start) - 1, action))
    r = int(sep.rows([m], [lat.waypoint_number(*neighbour) - 1])[0])
    return float(sep.table.mover_rate[r]), float(sep.table.neighbour_rate[r])


def _comparison(sep, kinds, reach) -> list[str]:
    rays = {k["kind"]: {r["direction"]: r["min_mm"] for r in k["rays"]} for k in kinds if k["usable"]}
    usable = [k for k in kinds if k["usable"]]
    worst = max(k["worst_mm"] for k in usable)
    best = min(min(v for v in r.values() if v is not None) for r in rays.values())
    hold, move = rays["interior stay at centre"], rays["interior centre->corner"]
    ahead15, ahead20 = _rate(sep, (11, 11), "NE", (11, 17)), _rate(sep, (11, 11), "NE", (11, 19))
    side10 = _rate(sep, (11, 11), "STAY", (11, 15))
    k = reach["stiffness_N_per_m"]
    return ["## Against the paper's 15 mm", "",
            "The paper: \"Multiple robots can move independently in this workspace provided they are approximately "
            f"15 mm apart at all times.\"  Derived here: {best:.1f} to {worst:.1f} mm, depending on the move and "
            "on where the other robot is; no distance at all at the board-edge corners.", "",
            f"* Two robots at rest need {hold['E']:.1f} mm along a row or column and {hold['NE']:.1f} mm diagonally "
            "(centres and corners alike): the paper's figure.  The reason is the magnets, not the coils: like "
            f"poles repel ({reach['pair_force_10mm_mN']:.1f} mN at 10 mm, {reach['pair_force_15mm_mN']:.2f} mN at "
            f"15 mm) and a held robot is a spring (a centre {k['centre']:.2f} N/m, a corner {k['corner']:.2f} N/m "
            f"near its waypoint).  Two coils apart (10.1 mm) the pair ends within 0.5 mm in {side10[0]:.1%} and "
            f"{side10[1]:.1%} of rollouts, just under the bar; the next spacings the lattice offers are 14.3 mm "
            "(diagonal) and 15.1 mm (three coils), where both stay.",
            f"* A centre -> corner move needs more ahead of it: {move['N']:.1f} mm for a robot beside its target "
            f"(N or E of a NE move), {move['NE']:.1f} mm straight ahead, but only {move['SW']:.1f} mm directly "
            "behind.  The move starts by switching its own coil off; in that pull the robot sits in a shallow "
            "well, and a neighbour's repulsion against the direction of travel tips it back onto the hilltop.  "
            f"With a robot held 15.1 mm beside its target the move succeeds in {ahead15[0]:.1%} of rollouts, at "
            f"20.2 mm in {ahead20[0]:.1%}.  Corner -> centre is alike ahead and tolerant behind.",
            "* The coils act over a short range (3.5 to 10.5 mm, the table of field reach above): they decide only "
            "which adjacent moves clash.  A fixed 15 mm rule (6 lattice units) would therefore be too cautious "
            "behind a move and too bold ahead of it; the derived rule is per move type and direction.",
            "* A board-edge corner cannot be held within 0.5 mm even alone (the robot settles 1.1 mm beyond the "
            "edge), so no separation meets the bar there: with several robots on the board the rule leaves the "
            "edge corners out.  The paper does not discuss edges.", ""]


def _planning_md(planning, loops) -> list[str]:
    rows = [[R, f"{p['solved']}/{p['instances']}", f"{p['valid']}/{p['solved']}", p["optimal"],
             p["median_makespan"], p["median_sum_of_costs"], f"{p['median_ms']:.1f}", f"{p['max_ms']:.0f}"]
            for R, p in planning.items()]
    out = ["## Joint planning on 11x11 under the derived rule", "",
           "Random instances (starts and goals the rule allows; edge corners left out), `mapf.plan` (CBS for up to "
           "8 robots, prioritized planning where CBS hits its limit), sum of costs.", "",
           md_table(["robots", "solved", "valid", "optimal", "median makespan", "median sum of costs",
                     "median time (ms)", "max time (ms)"], rows, "rrrrrrrr"), ""]
    rows = [[R, f"{c['success']}/{c['runs']}", c["contacts"],
             "—" if c["min_separation_mm"] is None else f"{c['min_separation_mm']:.2f}",
             "—" if c["median_final_error_mm"] is None else f"{c['median_final_error_mm']:.3f}",
             "—" if c["max_final_error_mm"] is None else f"{c['max_final_error_mm']:.3f}", c["replans"],
             c["median_phases"], f"{c['max_total_current_a']:.1f}", f"{c['median_s']:.1f}"]
            for R, c in loops.items()]
    out += ["## Closed loop on the virtual rig", "",
            "Each instance runs through the whole simulated chain: rendered frames -> colour tracker with optimal "
            "identity assignment -> joint plan -> every robot's pattern (idle robots held) composed into one board "
            "schedule -> CoilBoard over a pty -> firmware twin -> coil currents -> the multi-magnet simulator "
            "(robots feel each other; hard-disc contacts counted).", "",
            md_table(["robots", "all reached", "contacts", "closest (mm)", "median final error (mm)*",
                      "max final error (mm)*", "re-plans", "median phases", "peak total current (A)",
                      "median run (s)"], rows, "rrrrrrrrrr"), "",
            "*: of the runs in which every robot arrived.", ""]
    stops = sorted({s for c in loops.values() for s in c["stops"]})
    if stops:
        out += ["Runs that stopped early: " + "; ".join(stops), ""]
    return out


def reproduce(out: Path, *, quick: bool, full: bool) -> list[Path]:
    """The rule (shipped table; ``full`` derives it again), planning and closed-loop statistics, figures, video."""
    from coilbot.actuation.separation import (
        board_separation,
        derive_separation,
        separation_table,
    )
    from coilbot.hardware.camera import SimulatedCamera
    from coilbot.layout import Lattice
    from coilbot.planning.mapf import PhysicsRule

    out, t0, c0, size = Path(out), time.perf_counter(), time.process_time(), _sizes(quick)
    table = derive_separation() if full else separation_table()
    sep = board_separation(BOARD, table)
    kinds, reach = _kind_rows(sep), field_reach(sep)
    checks = reverify(sep, deciding_rows(kinds)[:size["verify"]], size["verify_rollouts"])
    pairs = moving_pairs(sep, size["pairs"], size["verify_rollouts"])
    rule = PhysicsRule.for_board(BOARD, table=table, unholdable=False)
    problems = {R: instances(rule, R, size["instances"], seed=R) for R in ROBOTS}
    planning = {R: planning_stats(rule, problems[R], time_limit=size["time_limit"]) for R in ROBOTS}
    camera, recorder = SimulatedCamera(Lattice(BOARD), seed=0), joint_recorder()
    loops = {R: closed_loops(rule, problems[R][:size["loops"]], camera, plans=planning[R]["rows"],
                             recorder=recorder if R == 4 else None, time_limit=size["time_limit"]) for R in ROBOTS}
    lat = Lattice(BOARD)
    rest = {r["direction"]: r["min_mm"] for r in kinds[2]["rays"]}  # interior stay at centre
    usable = [k for k in kinds if k["usable"]]
    doc = {"board": BOARD, "separation_mm": {
        "rest": rest["E"], "rest_diagonal": rest["NE"], "largest": max(k["worst_mm"] for k in usable),
        "smallest": min(r["min_mm"] for k in usable for r in k["rays"] if r["min_mm"] is not None)},
           "table_rollouts": table.rollouts, "table_radius_mm": table.radius * lat.pitch / 2 * 1e3,
           "configurations": int(len(table.allowed)), "moves": kinds, "field_reach": reach, "reverified": checks,
           "moving_pairs": pairs,
           "planning": {R: {k: v for k, v in p.items() if k != "rows"} for R, p in planning.items()},
           "closed_loop": {R: {k: v for k, v in c.items() if k != "rows"} for R, c in loops.items()},
           "closed_loop_runs": {R: [r["result"] for r in c["rows"]] for R, c in loops.items()},
           "seconds": time.perf_counter() - t0, "cpu_seconds": time.process_time() - c0,
           "load_average": os.getloadavg()[0]}
    md = ["# Several robots on the 11x11 board", "",
          f"Separation table: {len(table.allowed)} configurations, {table.rollouts} rollouts each (shipped; "
          f"`--full` derives it again).  Planning time limit {size['time_limit']:g} s per plan.  "
          f"Step time {doc['seconds']:.0f} s ({doc['cpu_seconds']:.0f} s of CPU; load average "
          f"{doc['load_average']:.1f}: planning limits are wall-clock).", ""]
    md += _rule_md(kinds, reach, checks, pairs) + _comparison(sep, kinds, reach) + _planning_md(planning, loops)
    written = [write_json(out / "multi_robot.json", json.loads(json.dumps(doc, default=_plain))),
               write_text(out / "multi_robot.md", "\n".join(md) + "\n"),
               _rule_figure(sep, out / "multi_robot_rule.png"),
               _run_figure(loops[4]["rows"][0], problems[4][0], lat, out / "multi_robot_run.png")]
    video = recorder.write_video(out / "multi_robot_run.avi")
    return written + ([video] if video is not None else [])


def _plain(value):
    # JSON for numpy scalars and the loop's dataclass logs (dropped from the JSON)
    if isinstance(value, np.generic):
        return value.item()
    return None

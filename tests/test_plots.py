"""The plotting module: board coordinates, policy arrows, atomic saves, and the one backend setup."""

from pathlib import Path

import numpy as np
import pytest

from coilbot import plots
from coilbot.layout import Lattice


def test_board_xy_is_lattice_position_in_mm():
    lat = Lattice(11)
    # Coil (1, 1) (lattice (1, 1)) is 5 pitches left of and above the board centre: x = (1 - 11) * 2.52 mm.
    assert plots.board_xy(lat, [(1, 1), (11, 11), (22, 0)]) == pytest.approx(
        np.array([[-25.2, 25.2], [0.0, 0.0], [-27.72, -27.72]]))


def test_board_policy_points_along_the_move_and_marks_stay():
    lat = Lattice(1)  # 5 waypoints in paper order: (0, 0), (0, 2), (1, 1), (2, 0), (2, 2)
    fig, ax = plots.plt.subplots()
    try:
        stay = plots.board_policy(ax, lat, ["SE", "SW", "NE", "NW", "STAY"], live=[True, True, True, True, True],
                                  length=1.0)
        q = ax.collections[0]
        # Half a pitch (2.52 mm) per lattice step; r grows downwards, so SE is (+x, -y) and NE (+x, +y).
        assert np.column_stack([q.U, q.V]) == pytest.approx(2.52 * np.array([[1, -1], [-1, -1], [1, 1], [-1, 1]]))
        assert np.column_stack([q.X, q.Y]) == pytest.approx(plots.board_xy(lat, lat.waypoints[:4]))
        assert stay.tolist() == [False, False, False, False, True]
        dead = plots.board_policy(ax, lat, ["STAY"] * 5, live=[False, True, False, False, False])
        assert dead.tolist() == [False, True, False, False, False]
    finally:
        plots.plt.close(fig)


def test_save_is_atomic_and_closes_the_figure(tmp_path):
    fig, ax = plots.plt.subplots()
    plots.board_axes(ax, Lattice(2), obstacles=[3])
    out = plots.save(fig, tmp_path / "board.png", dpi=50)
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not plots.plt.fignum_exists(fig.number)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["board.png"]
    # A failing save leaves the earlier file as it was and no temporary file behind.
    before = out.read_bytes()
    fig, _ = plots.plt.subplots()
    with pytest.raises(ValueError, match="dpi must be positive"):
        plots.save(fig, tmp_path / "board.png", dpi=-1)
    plots.plt.close(fig)
    assert out.read_bytes() == before and sorted(p.name for p in tmp_path.iterdir()) == ["board.png"]


def test_only_plots_sets_up_matplotlib():
    here = Path(plots.__file__).resolve()
    others = [p for p in here.parent.rglob("*.py") if p != here]
    offenders = [p.name for p in others
                 if any(s in p.read_text(encoding="utf-8") for s in ("matplotlib.use(", "import matplotlib.pyplot"))]
    assert others and offenders == []


def test_path_animation_shows_the_energised_coils_and_enough_frames(tmp_path):
    from PIL import Image

    from coilbot.actuation import pattern_for_move, simulate_path
    from coilbot.cli.simulate import render_gif
    from coilbot.layout import CoilArray
    from coilbot.physics.simulator import NO_NOISE, Simulator

    sim = Simulator(CoilArray(3))
    lat = sim.coils.lattice
    points = [lat.coil_centre(3, 3), (4, 4), lat.coil_centre(2, 2)]  # two NW moves
    run = simulate_path(sim, points, noise=NO_NOISE, seed=0)
    pats = [pattern_for_move(sim.coils, p, a) for p, a in zip(points[:-1], run.actions)]
    # frame times: speed / fps apart, but never fewer than 12 a move; the end last
    t = plots.path_frame_times([0.0, 0.5, 3.5], fps=10, speed=2.0)
    assert len(t) == 12 + 15 + 1 and t[0] == 0 and t[12] == 0.5 and t[-1] == 3.5 and np.all(np.diff(t) > 0)
    fig, draw, times = plots.path_animation(lat, run, pats, max_current=sim.coils.max_current, fps=10, speed=2.0)
    try:
        assert len(times) >= 2 * 12 + 1 and times[-1] == pytest.approx(run.times[-1])
        ax = fig.axes[0]
        coils = ax.images[0]
        assert coils.get_clim() == (-sim.coils.max_current, sim.coils.max_current)
        assert fig.axes[1].get_ylabel() == "coil current (A)"  # the colour bar
        first = pats[0].as_grid(3, 3)
        k = int(np.searchsorted(times, 0.5 * pats[0].durations[0]))  # inside the first phase of the first move
        draw(k)
        np.testing.assert_array_equal(coils.get_array(), first[0])
        assert np.count_nonzero(first[0]) > 0
        second = pats[1].as_grid(3, 3)
        k = int(np.searchsorted(times, sum(pats[0].durations) + 0.5 * pats[1].durations[0]))
        draw(k)
        np.testing.assert_array_equal(coils.get_array(), second[0])
        assert not np.array_equal(first[0], second[0])
        draw(len(times) - 1)  # after the last phase every coil is off
        assert not np.any(coils.get_array())
        texts = [t.get_text() for t in ax.texts]
        assert any(s.startswith("start ") for s in texts) and any(s.startswith("goal ") for s in texts)
    finally:
        plots.plt.close(fig)
    gif = render_gif(sim, run, tmp_path / "move.gif")
    with Image.open(gif) as im:
        assert im.n_frames == len(times)


def _capture_figures(monkeypatch) -> list:
    """Keep the figures an experiment saves (open, for inspection) instead of writing them."""
    figs = []
    monkeypatch.setattr(plots, "save", lambda fig, path, **kw: figs.append(fig) or Path(path))
    return figs


def _title_tick_overlaps(fig) -> list:
    """Titles drawn over tick labels or over each other: pairs of their texts."""
    fig.canvas.draw()
    r = fig.canvas.get_renderer()
    titles = [ax.title for ax in fig.axes if ax.get_title()] + ([fig._suptitle] if fig._suptitle else [])
    ticks = []
    for ax in fig.axes:  # the labels drawn: those of ticks inside the view limits
        (x0, x1), (y0, y1) = sorted(ax.get_xlim()), sorted(ax.get_ylim())
        ticks += [t for t in ax.get_xticklabels() if t.get_text() and x0 <= t.get_position()[0] <= x1]
        ticks += [t for t in ax.get_yticklabels() if t.get_text() and y0 <= t.get_position()[1] <= y1]
    over_ticks = [(a.get_text(), b.get_text()) for a in titles for b in ticks
                  if a.get_window_extent(r).overlaps(b.get_window_extent(r))]
    return over_ticks + [(a.get_text(), b.get_text()) for i, a in enumerate(titles) for b in titles[i + 1:]
                         if a.get_window_extent(r).overlaps(b.get_window_extent(r))]


def test_lecture_figures_one_value_scale_ties_units_start_goal(monkeypatch, tmp_path):
    from matplotlib.text import Annotation

    from coilbot.experiments import lecture

    figs = _capture_figures(monkeypatch)
    g44, g43, cliff = lecture.grid_4x4_results(), lecture.grid_4x3_results(), lecture.cliff_results()
    lecture._figures(tmp_path, g44, g43, cliff)
    try:
        grid, g43_fig, cliff_fig = figs
        panels = [ax for ax in grid.axes if ax.images]
        assert len(panels) == len(g44)
        # every V_k panel on one colour scale, the range of all of them, with one labelled colour bar
        lo = min(min(st["V"]) for st in g44.values())
        hi = max(max(st["V"]) for st in g44.values())
        assert {ax.images[0].get_clim() for ax in panels} == {(lo, hi)}
        bars = [ax for ax in grid.axes if ax.get_ylabel() == "V (expected return)"]
        assert len(bars) == 1
        # k = 0: V = 0 everywhere, so all 4 actions tie in each of the 14 non-terminal cells: 56 arrows
        policy0 = grid.axes[len(g44)]
        arrows = [t for t in policy0.texts if isinstance(t, Annotation)]
        assert sorted(g44[next(iter(g44))]["greedy"]) == [""] * 2 + ["urdl"] * 14
        assert len(arrows) == 56
        # V_inf's greedy policy: one arrow a cell, two where two moves tie (as in Sutton & Barto's figure)
        last = np.array(g44["inf"]["greedy"])
        n_inf = sum(isinstance(t, Annotation) for t in grid.axes[2 * len(g44) - 1].texts)
        assert n_inf == sum(len(g) for g in last) and 14 < n_inf < 56
        for fig in figs:
            assert _title_tick_overlaps(fig) == []
        # start and goal of the cliff, on the values and on the policy
        for ax in cliff_fig.axes[:2]:  # (the third is the colour bar)
            assert {"S", "G"} <= {t.get_text() for t in ax.texts}
        assert any(ax.get_ylabel() == "V* (expected return)" for ax in cliff_fig.axes)
        assert "S" in {t.get_text() for t in g43_fig.axes[1].texts}  # (axes[2] is the colour bar)
    finally:
        for fig in figs:
            plots.plt.close(fig)


def test_paper_learning_curves_are_a_grid_at_page_width_on_one_scale(monkeypatch, tmp_path):
    from coilbot.experiments import paper

    figs = _capture_figures(monkeypatch)
    x = np.linspace(-1000, 0, paper.EPISODES)
    curve = {"curve_median": x, "curve_p10": x - 50, "curve_p90": x + 50}
    rows = {f"case{k}": {"title": f"case {k}: a long title of the kind the study prints, {k} x {k}",
                         "learners": {name: curve for name in paper.LEARNERS}, "optimal_return_start": -40.0}
            for k in range(6)}
    paper.plot_curves(rows, tmp_path / "curves.png")
    (fig,) = figs
    try:
        panels = fig.axes
        assert len(panels) == 6
        w, h = fig.get_size_inches()
        assert w <= plots.PAGE_WIDTH and h < w  # fits a page's text width; 2 rows of 3
        centres = sorted({round(ax.get_position().x0, 3) for ax in panels}), {round(ax.get_position().y0, 3)
                                                                                 for ax in panels}
        assert len(centres[0]) == 3 and len(centres[1]) == 2
        assert {ax.get_ylim() for ax in panels} == {(-1200.0, 600.0)}
        assert _title_tick_overlaps(fig) == []
        assert min(t.get_fontsize() for ax in panels for t in ax.get_xticklabels()) >= 7
    finally:
        plots.plt.close(fig)


def test_shared_clim_and_panel_grid():
    assert plots.shared_clim([0, 1, np.nan], np.array([[-2.0, 3.0]])) == (-2.0, 3.0)
    assert plots.shared_clim([5.0, 5.0]) == (4.5, 5.5)  # one value: still a scale around it
    fig, axes = plots.panel_grid(5, ncols=3)
    try:
        assert len(axes) == 5 and len(fig.axes) == 5 and fig.get_size_inches()[0] == plots.PAGE_WIDTH
    finally:
        plots.plt.close(fig)


def test_planning_policy_panels_share_one_value_scale(monkeypatch, tmp_path):
    from coilbot.experiments import planning
    from coilbot.mdp.builders import waypoint_mdp
    from coilbot.planning import value_iteration

    figs = _capture_figures(monkeypatch)
    solved = {}
    for name, goal, step in (("goal 7, step -5", 7, -5.0), ("goal 41, step -15", 41, -15.0)):
        mdp = waypoint_mdp(4, "stochastic", goal=goal, step_reward=step)
        solved[name] = (mdp, value_iteration(mdp), 21, goal, ())
    planning.plot_policy(solved, tmp_path / "p.png", n=4)
    (fig,) = figs
    try:
        W = 41
        values = np.concatenate([res.V[:W][~mdp.terminal[:W]] for mdp, res, *_ in solved.values()])
        clims = {c.get_clim() for ax in fig.axes[:2] for c in ax.collections if c.get_array() is not None}
        assert clims == {(values.min(), values.max())}  # one scale: the range of both panels
        bars = [ax for ax in fig.axes if ax.get_ylabel() == "V, value iteration (expected return)"]
        assert len(fig.axes) == 3 and len(bars) == 1
        assert _title_tick_overlaps(fig) == []
    finally:
        plots.plt.close(fig)


def test_board_policy_draws_every_tied_action():
    lat = Lattice(1)  # 5 waypoints: 4 corners and the centre (1, 1)
    fig, ax = plots.plt.subplots()
    try:
        stay = plots.board_policy(ax, lat, ["SE", "SW", "NE|NW|SE|SW", "NE", "STAY|NW"], length=1.0)
        q = ax.collections[0]
        # the centre's four tied moves each get an arrow from the centre; the last corner's tie with STAY
        # gets its arrow and the STAY cross
        assert len(q.U) == 2 + 4 + 1 + 1
        centre = plots.board_xy(lat, [(1, 1)])[0]
        at_centre = np.all(np.isclose(np.column_stack([q.X, q.Y]), centre), axis=1)
        assert sorted(zip(q.U[at_centre], q.V[at_centre])) == sorted(
            (2.52 * u, 2.52 * v) for u, v in ((1, 1), (-1, 1), (1, -1), (-1, -1)))
        assert stay.tolist() == [False, False, False, False, True]
    finally:
        plots.plt.close(fig)

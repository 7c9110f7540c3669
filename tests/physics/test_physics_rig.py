"""The rig: its file, friction with a static threshold, per-robot gaps, current and moment scales."""

import tomllib

import numpy as np
import pytest

from coilbot.errors import BadInput
from coilbot.layout import CoilArray
from coilbot.physics.rig import DEFAULT_PRIOR, Rig, RigFile, RigPrior, as_rig, read_rig_file, to_toml
from coilbot.physics.simulator import Noise, Simulator
from coilbot.physics.table import TableSpec, coil_table

SPEC = TableSpec(step=0.4e-3, extent=10.4e-3)  # shared with test_physics_calibrate (same cached tables)
BOARD = CoilArray(4)
COIL = BOARD.coil_xy(2, 2)[None]


def test_rig_file_round_trips_through_toml(tmp_path):
    doc = RigFile(rig=Rig(gap=0.55e-3, drag=0.13, kinetic_friction=0.1, static_friction=0.2, current_scale=0.9,
                          latency=0.2, tracking_sigma=0.05e-3),
                  prior=RigPrior(gap_spread=0.1e-3), uncertainty={"gap": 0.01e-3, "drag": 0.002})
    path = tmp_path / "rig.toml"
    path.write_text(to_toml(doc.as_dict()))
    back = read_rig_file(path)
    assert back.rig.gap == pytest.approx(0.55e-3) and back.rig.tracking_sigma == pytest.approx(0.05e-3)
    assert back.prior.gap_spread == pytest.approx(0.1e-3) and back.prior.kinetic_friction == (0.03, 0.15)
    assert back.uncertainty == pytest.approx({"gap": 0.01e-3, "drag": 0.002})
    assert tomllib.loads(path.read_text())["rig"]["gap_mm"] == pytest.approx(0.55)
    assert as_rig(str(path)) == back.rig


@pytest.mark.parametrize(("doc", "match"), [
    ({"rig": {"gap": 0.4}}, "unknown key"),
    ({"rig": {"gap_mm": "thin"}}, "must be a number"),
    ({"rig": {}, "extra": {}}, "unknown table"),
    ({"prior": {}}, "needs a \\[rig\\]"),
    ({"rig": {"kinetic_friction": 0.3, "static_friction": 0.1}}, "below kinetic"),
    ({"rig": {}, "prior": {"kinetic_friction": [0.3, 0.1]}}, "low <= high"),
])
def test_bad_rig_documents_are_bad_input(doc, match):
    with pytest.raises(BadInput, match=match):
        RigFile.from_dict(doc)


def _one_coil(sim, start, duration=0.2, **kw):
    return sim.run(start, COIL, [[1.0]], [duration], **kw)


def test_static_friction_holds_a_robot_until_the_force_beats_it():
    # The robot 1 mm from an attracting coil's centre: |F_xy| and the normal force N give the threshold.
    sim = Simulator(BOARD, spec=SPEC)
    start = COIL[0] + [1e-3, 0.0]
    F, _ = sim.force_torque(start[None], COIL, [1.0])
    ratio = np.linalg.norm(F[0, :2]) / (sim.robot.weight - F[0, 2])
    stuck = Simulator(BOARD, spec=SPEC, friction=0.5 * ratio, static_friction=1.01 * ratio)
    np.testing.assert_array_equal(_one_coil(stuck, start).final[0], start)
    slides = Simulator(BOARD, spec=SPEC, friction=0.5 * ratio, static_friction=0.99 * ratio)
    moved = _one_coil(slides, start).final[0]
    assert np.linalg.norm(moved - COIL[0]) < 0.9e-3  # pulled toward the centre
    # kinetic friction alone: the robot stalls where |F_xy| = mu_k N, short of the centre; frictionless reaches it
    free = _one_coil(Simulator(BOARD, spec=SPEC), start, 1.0).final[0]
    stall = _one_coil(Simulator(BOARD, spec=SPEC, friction=0.5 * ratio), start, 1.0).final[0]
    assert np.linalg.norm(free - COIL[0]) < np.linalg.norm(stall - COIL[0])


def test_gap_offset_interpolates_the_gap_tables_exactly_at_the_nodes():
    sim = Simulator(BOARD, spec=SPEC, gap_span=0.3e-3)
    pos = COIL + np.array([[0.7e-3, -0.4e-3], [2.0e-3, 1.0e-3]])
    for offset in (-0.3e-3, 0.3e-3):
        table = coil_table(BOARD, sim.robot.__class__(gap=sim.robot.gap + offset), SPEC)
        from coilbot.physics.table import superpose

        want = superpose(table, pos, COIL, [1.0])
        np.testing.assert_allclose(sim.channels(pos, COIL, [1.0], np.full(2, offset)), want, rtol=1e-12)
    # and in between, a higher magnet feels less force than a lower one
    lo, hi = (np.abs(sim.channels(pos[:1], COIL, [1.0], [d])[0, 0]) for d in (-0.1e-3, 0.1e-3))
    assert hi < lo
    with pytest.raises(BadInput, match="gap_span"):
        sim.run(pos[0], COIL, [[1.0]], [0.01], noise=Noise(gap_spread=0.4e-3))


def test_current_scale_and_moment_scale_scale_the_force():
    sim = Simulator(BOARD, spec=SPEC)
    pos = COIL + [[0.8e-3, 0.3e-3]]
    F1, _ = sim.force_torque(pos, COIL, [1.0])
    halved = Rig(current_scale=0.5).simulator(BOARD, spec=SPEC)
    strong = Rig(moment_scale=1.2).simulator(BOARD, spec=SPEC)
    assert strong.robot.moment == pytest.approx(1.2 * sim.robot.moment)
    assert strong.robot.weight == pytest.approx(sim.robot.weight)  # the moment, not the mass
    Fs, _ = strong.force_torque(pos, COIL, [1.0])
    np.testing.assert_allclose(Fs, 1.2 * F1, rtol=1e-12)
    # the current scale acts in run(): half the current, half the speed (frictionless), so the same short
    # displacement takes twice the time
    a = _one_coil(sim, pos[0], 0.01).final[0] - pos[0]
    b = _one_coil(halved, pos[0], 0.02).final[0] - pos[0]
    np.testing.assert_allclose(b, a, rtol=2e-2)


def test_prior_draws_per_robot_friction_and_gaps_reproducibly():
    sim = Simulator(BOARD, spec=SPEC, gap_span=0.3e-3)
    noise = RigPrior(gap_spread=0.2e-3).noise()
    start = COIL[0] + [1.2e-3, 0.5e-3]
    a = _one_coil(sim, start, 0.3, rollouts=16, noise=noise, seed=5)
    b = _one_coil(sim, start, 0.3, rollouts=16, noise=noise, seed=5)
    np.testing.assert_array_equal(a.final, b.final)
    assert np.ptp(a.final[:, 0]) > 0  # the robots differ
    assert DEFAULT_PRIOR.noise().kinetic_friction == DEFAULT_PRIOR.kinetic_friction


def test_the_camera_of_a_plant_with_latency_sees_the_robot_where_it_was():
    from coilbot.control.loop import PhysicsPlant

    sim = Simulator(BOARD)
    start = COIL[0] + [2.5e-3, 0.0]
    grid = np.zeros((4, 4))
    grid[1, 1] = 1.0  # coil (2, 2) attracts
    late = PhysicsPlant(sim, start, latency=0.03)
    late.set_currents(grid)
    late.advance(0.05)
    then = PhysicsPlant(sim, start)
    then.set_currents(grid)
    past = []
    for _ in range(3):  # where the robot was at 0.01, 0.02 and 0.03 s (the camera keeps 10 ms samples)
        then.advance(0.01)
        past.append(then.position())
    seen = late.seen_position()
    assert min(np.linalg.norm(seen - p) for p in past[:2]) < 1e-9
    assert np.linalg.norm(seen - late.position()) > 0.1e-3  # it moved on since
    noisy = PhysicsPlant(sim, start, tracking_sigma=0.05e-3, seed=1)
    draws = np.array([noisy.seen_position() - start for _ in range(400)])
    assert draws.std() == pytest.approx(0.05e-3, rel=0.15)


def test_physics_env_takes_a_rig_file(tmp_path):
    import gymnasium as gym

    import coilbot  # noqa: F401  (registers the envs)

    weak = tmp_path / "weak.toml"
    weak.write_text(to_toml(RigFile(rig=Rig(current_scale=1e-4)).as_dict()))
    moved = {}
    for name, rig in (("nominal", None), ("weak", str(weak))):
        env = gym.make("coilbot/Physics-v0", n=3, start=(3, 3), noise=False, rig=rig).unwrapped
        obs, _ = env.reset(seed=0)
        obs2, *_ = env.step(0)  # NE: centre (3, 3) -> corner (2, 4)
        moved[name] = np.linalg.norm(obs2[:2] - obs[:2])
        assert env.core.sim.current_scale == (1.0 if rig is None else 1e-4)
    assert moved["nominal"] > 2e-3 and moved["weak"] < 1e-5  # 3.56 mm diagonal; a micrometre's creep

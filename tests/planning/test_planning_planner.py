"""The planner on hand-made worlds with known answers, and on random worlds against the
certified oracle, with every executed path checked for collisions exactly."""

import numpy as np
import pytest

from sensorimotor.planning.arm import Arm, wrap_angle
from sensorimotor.planning.oracle import (
    bug2_bound,
    check_path,
    clearance_grid,
    oracle_verdict,
    shortest_path,
)
from sensorimotor.planning.planner import Bug2Planner, PlannerOptions, mline_targets
from sensorimotor.planning.simulate import parse_angles, simulate
from sensorimotor.planning.skin import SimulatedSkin, SkinOptions
from sensorimotor.planning.world import Obstacle, World
from sensorimotor.sim.worlds import STRATA, random_world

ARM = Arm()
LEVELS = (0.02, 0.06)


def _box(x0, y0, x1, y1):
    return Obstacle(np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]]))


def _radial_box(angle, r0, r1, half):
    u = np.array([np.cos(angle), np.sin(angle)])
    v = np.array([-u[1], u[0]])
    return Obstacle(np.array([r0 * u - half * v, r1 * u - half * v, r1 * u + half * v,
                              r0 * u + half * v]))


def _both_skins():
    return [SkinOptions(ideal=True), SkinOptions()]


def _oracle(world, arm, start, goal):
    grid = clearance_grid(world, arm, levels=LEVELS)
    return oracle_verdict(grid, np.asarray(start), np.asarray(goal), levels=LEVELS)


def test_free_straight_line():
    start, goal = np.array([2.5, -0.4]), np.array([-2.9, 1.0])
    for skin in _both_skins():
        run = simulate(World(()), ARM, start, goal, skin_options=skin)
        assert run.result.status == "reached"
        assert not run.result.events
        # the direct M-line wraps around t1: 2.5 -> -2.9 is 0.88 rad the short way
        direct = np.linalg.norm(wrap_angle(goal - start))
        assert run.result.length == pytest.approx(direct, rel=1e-9)
        np.testing.assert_allclose(wrap_angle(run.result.path[-1] - goal), 0, atol=1e-12)


def test_one_obstacle_to_go_around():
    world = World((_box(0.5, 0.1, 0.7, 0.3),))
    start, goal = np.array([-0.5, 0.3]), np.array([1.2, 0.3])
    assert _oracle(world, ARM, start, goal).verdict == "reachable"
    for skin in _both_skins():
        run = simulate(world, ARM, start, goal, skin_options=skin)
        kinds = [e.kind for e in run.result.events]
        assert run.result.status == "reached"
        assert kinds[0] == "hit" and "leave" in kinds
        assert not run.check.collision and run.check.uncertain == 0
        assert run.check.min_bound > 0.01
        assert run.result.length > np.linalg.norm(goal - start) + 0.5


def test_band_wrapping_the_torus_is_not_unreachable():
    """An obstacle within link 1's reach blocks a range of t1 for every t2: its image is a
    band around the torus. Plain Bug2 would circle it and give up; the planner must go
    round the other way."""
    world = World((_radial_box(0.0, 0.2, 0.3, 0.05),))
    start, goal = np.array([-0.5, 0.3]), np.array([0.5, 0.3])
    assert _oracle(world, ARM, start, goal).verdict in ("reachable", "uncertified")
    for skin in _both_skins():
        run = simulate(world, ARM, start, goal, skin_options=skin)
        kinds = [e.kind for e in run.result.events]
        assert run.result.status == "reached", run.result.reason
        assert "switch" in kinds
        assert not run.check.collision
        # it went the long way round t1
        assert abs(run.result.path[-1, 0] - run.result.path[0, 0]) > np.pi


def test_target_trapped_between_two_bands():
    world = World((_radial_box(0.0, 0.2, 0.3, 0.05), _radial_box(2.0, 0.15, 0.3, 0.05)))
    start, goal = np.array([-2.0, 0.3]), np.array([1.0, -0.5])
    assert _oracle(world, ARM, start, goal).verdict == "unreachable"
    for skin in _both_skins():
        run = simulate(world, ARM, start, goal, skin_options=skin)
        assert run.result.status == "unreachable"
        assert "M-lines" in run.result.reason
        assert not run.check.collision


def test_target_enclosed_on_the_square():
    """With joint limits the configuration space is a square; a band across it closes a
    contractible loop with the limit walls (winding 0)."""
    arm = Arm(limits=((-2.3, 2.3), (-2.3, 2.3)))
    world = World((_radial_box(0.0, 0.2, 0.3, 0.05),), arm)
    start, goal = np.array([-1.0, 0.5]), np.array([1.0, -0.5])
    assert _oracle(world, arm, start, goal).verdict == "unreachable"
    run = simulate(world, arm, start, goal, skin_options=SkinOptions())
    assert run.result.status == "unreachable"
    assert "winding (0, 0)" in run.result.reason
    assert not run.check.collision
    path = run.result.path
    assert np.all(path >= -2.3) and np.all(path <= 2.3)


def test_target_enclosed_by_a_workspace_cage_on_the_torus():
    """A contractible obstacle image around T: the goal's forearm lies in a cage whose
    opening is narrower than twice the nominal distance."""
    goal = np.array([0.0, 0.0])
    # a C-shaped cage around the forearm, open towards the elbow by 2.4 cm
    world = World((Obstacle(np.array([[0.47, 0.012], [0.9, 0.012], [0.9, -0.012],
                                      [0.47, -0.012], [0.47, -0.06], [0.95, -0.06],
                                      [0.95, 0.06], [0.47, 0.06]])),))
    start = np.array([2.0, 0.5])
    verdict = _oracle(world, ARM, start, goal)
    assert verdict.verdict == "unreachable"
    run = simulate(world, ARM, start, goal, skin_options=SkinOptions(ideal=True))
    assert run.result.status == "unreachable"
    assert not run.check.collision


def test_mline_targets_by_topology():
    s, t = np.array([0.5, 0.0]), np.array([-0.5, 3.0])
    torus = mline_targets(ARM, s, t)
    assert len(torus) == 4
    np.testing.assert_allclose(torus[0], [-0.5, 3.0])
    expected = np.array([(-1.0, 3.0), (-1.0, 3.0 - 2 * np.pi), (2 * np.pi - 1.0, 3.0),
                         (2 * np.pi - 1.0, 3.0 - 2 * np.pi)])
    got = torus - s
    np.testing.assert_allclose(got[np.lexsort(got.T)], expected[np.lexsort(expected.T)])
    cyl = mline_targets(Arm(limits=((-3.0, 3.0), None)), s, t)
    assert len(cyl) == 2 and np.allclose(cyl[:, 0], -0.5)
    assert len(mline_targets(Arm(limits=((-3.0, 3.0), (-3.1, 3.1))), s, t)) == 1


def test_planner_reads_only_the_skin():
    """A fake skin that always reports a contact right ahead makes the planner follow it,
    whatever the (empty) world: the planner has no other source of obstacle information."""
    from sensorimotor.planning.skin import SkinReading

    class WallAhead:
        def __init__(self):
            self.reads = 0

        def read(self, theta):
            self.reads += 1
            # one sensor at the tip sees a wall 3 cm away, in the direction of motion in t1
            c = np.cos(theta.sum()), np.sin(theta.sum())
            return SkinReading(np.array([1]), np.array([ARM.l2]), np.array([0.03]),
                               np.array([[-c[1], c[0]]]), 0.127)

    skin = WallAhead()
    planner = Bug2Planner(ARM, skin, np.array([0.0, 0.5]), np.array([1.0, 0.5]),
                          PlannerOptions(max_steps=50))
    result = planner.run()
    assert skin.reads == result.steps
    assert result.events and result.events[0].kind == "hit"


def test_step_cap_is_a_missing_verdict():
    world = World((_box(0.5, 0.1, 0.7, 0.3),))
    skin = SimulatedSkin(ARM, world, SkinOptions(ideal=True))
    result = Bug2Planner(ARM, skin, np.array([-0.5, 0.3]), np.array([1.2, 0.3]),
                         PlannerOptions(max_steps=20)).run()
    assert result.status == "step_cap" and not result


@pytest.mark.parametrize("stratum", STRATA)
def test_random_worlds_no_collision_and_oracle_agreement(stratum):
    for seed in (101, 202):
        gen = random_world(stratum, np.random.default_rng(seed), seed=seed)
        verdict = _oracle(gen.world, gen.arm, gen.start, gen.goal)
        run = simulate(gen.world, gen.arm, gen.start, gen.goal, skin_options=SkinOptions(),
                       rng=np.random.default_rng(seed))
        assert run.result.status in ("reached", "unreachable"), run.result.reason
        assert not run.check.collision
        assert run.check.uncertain == 0
        if verdict.certified:
            expected = {"reachable": "reached", "unreachable": "unreachable"}[verdict.verdict]
            assert run.result.status == expected, (stratum, seed, run.result.reason)


def test_oracle_shortest_path_and_bound():
    world = World((_box(0.5, 0.1, 0.7, 0.3),))
    start, goal = np.array([-0.5, 0.3]), np.array([1.2, 0.3])
    grid = clearance_grid(world, ARM, levels=LEVELS)
    length, path = shortest_path(grid, start, goal, level=0.04)
    assert np.linalg.norm(goal - start) < length < 8
    np.testing.assert_allclose(path[0], start)
    assert check_path(world, ARM, path).min_clearance > 0.02
    bound = bug2_bound(grid, start, goal)
    assert bound["crossings"] == 1 and bound["bound"] > bound["D"]
    free_len, _ = shortest_path(clearance_grid(World(()), ARM), start, goal)
    assert free_len == pytest.approx(np.linalg.norm(goal - start), rel=0.05)


def test_check_path_finds_collisions_between_steps():
    world = World((_box(0.5, -0.02, 0.6, 0.02),))
    # both ends free, the straight joint-space step sweeps the forearm through the box
    path = np.array([[-0.3, 0.0], [0.3, 0.0]])
    check = check_path(world, ARM, path)
    assert check.min_clearance > 0 and check.collision
    safe = check_path(world, ARM, np.array([[2.0, 0.0], [2.5, 0.0]]))
    assert not safe.collision and safe.min_bound > 0


def test_start_or_goal_in_collision_and_bad_angles():
    world = World((_box(0.5, -0.1, 0.7, 0.1),))
    with pytest.raises(ValueError, match="start"):
        simulate(world, ARM, np.array([0.0, 0.0]), np.array([2.0, 0.0]))
    with pytest.raises(ValueError, match="goal"):
        simulate(world, ARM, np.array([2.0, 0.0]), np.array([0.0, 0.0]))
    with pytest.raises(ValueError, match="start"):
        simulate(world, ARM, np.array([np.inf, 0.0]), np.array([2.0, 0.0]))
    with pytest.raises(ValueError, match="--start"):
        parse_angles("1,nan", "--start")
    with pytest.raises(ValueError, match="--goal"):
        parse_angles("1,2,3", "--goal")
    np.testing.assert_allclose(parse_angles("90,180deg", "x"), [np.pi / 2, np.pi])

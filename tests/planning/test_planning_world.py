"""World geometry, the JSON format, the skin model and bad input."""

import json

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st

from sensorimotor.errors import InputError
from sensorimotor.planning.arm import Arm, link_segments
from sensorimotor.planning.skin import ProximitySkin, SimulatedSkin, SkinOptions
from sensorimotor.planning.world import Obstacle, World, arm_clearance, validate_polygon
from sensorimotor.sim.worlds import STRATA, random_world

ARM = Arm()


def _world():
    return World((Obstacle(np.array([[0.5, 0.1], [0.7, 0.1], [0.7, 0.3], [0.5, 0.3]])),
                  Obstacle(np.array([[-0.3, -0.4], [-0.1, -0.5], [-0.2, -0.2]]), 0.6)))


def test_clearance_matches_shapely():
    world = _world()
    polys = [shapely.Polygon(o.vertices) for o in world.obstacles]
    rng = np.random.default_rng(0)
    thetas = rng.uniform(-np.pi, np.pi, (300, 2))
    ours = arm_clearance(world, ARM, thetas)
    base, elbow, tip = link_segments(ARM, thetas)
    for k in range(len(thetas)):
        arm_line = shapely.LineString([base[k], elbow[k], tip[k]])
        ref = min(arm_line.distance(p) for p in polys)
        assert ours[k] == pytest.approx(ref, abs=1e-9)
    assert np.any(ours == 0) and np.any(ours > 0.1)


def test_json_round_trip(tmp_path):
    world = World(_world().obstacles, Arm((0.4, 0.3), ((-2.0, 2.0), None)))
    path = tmp_path / "w.json"
    world.save(path)
    back = World.load(path)
    assert back.arm == world.arm
    for a, b in zip(back.obstacles, world.obstacles, strict=True):
        np.testing.assert_allclose(a.vertices, b.vertices)
        assert a.reflectivity == b.reflectivity


def test_polygons_are_made_counter_clockwise():
    v = validate_polygon([[0, 0], [0, 1], [1, 1], [1, 0]])
    area = 0.5 * np.sum(v[:, 0] * np.roll(v[:, 1], -1) - np.roll(v[:, 0], -1) * v[:, 1])
    assert area > 0


@pytest.mark.parametrize("vertices, message", [
    ([[0, 0], [1, 1], [1, 0], [0, 1]], "self-intersecting"),
    ([[0, 0], [1, 0], [2, 0]], "polygon"),
    ([[0, 0], [1, 0], [1, 0], [0, 1]], "degenerate"),
    ([[0, 0], [1, 0]], "at least three"),
    ([[0, 0], [1, np.nan], [0, 1]], "finite"),
    ([[0, 0], [2, 0], [2, 2], [1, -1], [0, 2]], "self-intersecting"),
])
def test_bad_polygons(vertices, message):
    with pytest.raises(ValueError, match=message):
        validate_polygon(vertices)


@pytest.mark.parametrize("text, message", [
    ("{", "not valid JSON"),
    ('{"obstacles": 3}', "obstacles"),
    ('{"obstacles": [{"vertices": [[0, 0], [1, 1], [1, 0], [0, 1]]}]}', "self-intersecting"),
    ('{"obstacles": [{"points": []}]}', "vertices"),
    ('{"obstacles": [{"vertices": [[0.5, 0], [0.6, 0], [0.6, 0.1]], "reflectivity": 0}]}',
     "reflectivity"),
    ('{"obstacles": [], "arm": {"link_lengths": [0.4, -0.1]}}', "link_lengths"),
    ('{"obstacles": [{"vertices": [[-1, -1], [1, -1], [1, 1], [-1, 1]]}]}', "shoulder"),
])
def test_malformed_world_files(tmp_path, text, message):
    path = tmp_path / "bad.json"
    path.write_text(text)
    with pytest.raises(InputError, match=message) as info:
        World.load(path)
    assert str(path) in str(info.value)


json_values = st.recursive(
    st.none() | st.booleans() | st.floats(allow_nan=True) | st.integers() | st.text(max_size=3),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(
        st.sampled_from(["obstacles", "vertices", "arm", "reflectivity", "link_lengths",
                         "limits", "x"]), inner, max_size=3),
    max_leaves=12)


@settings(max_examples=150, deadline=None)
@given(json_values)
def test_fuzzed_world_files_give_a_world_or_a_clear_error(data):
    try:
        World.from_dict(data, "fuzz.json")
    except InputError as exc:
        assert str(exc).startswith("fuzz.json")


@pytest.mark.parametrize("lengths", [(0.0, 0.4), (0.4, -0.1), (np.inf, 0.3), (0.3,)])
def test_bad_link_lengths(lengths):
    with pytest.raises(ValueError, match="link_lengths"):
        Arm(lengths)


def test_bad_limits_and_angles():
    with pytest.raises(ValueError, match="limits"):
        Arm(limits=((1.0, -1.0), None))
    arm = Arm(limits=((-1.0, 1.0), None))
    assert arm.topology == "cylinder"
    with pytest.raises(ValueError, match="start"):
        arm.check_configuration(np.array([np.nan, 0.0]), "start")
    with pytest.raises(ValueError, match="outside its limits"):
        arm.check_configuration(np.array([2.0, 0.0]), "goal")


def _near_config(world):
    """A free configuration 2 to 6 cm from an obstacle."""
    thetas = np.random.default_rng(5).uniform(-np.pi, np.pi, (2000, 2))
    c = arm_clearance(world, ARM, thetas)
    return thetas[np.flatnonzero((c > 0.02) & (c < 0.06))[0]]


def test_ideal_skin_reads_exact_distances():
    world = _world()
    skin = SimulatedSkin(ARM, world, SkinOptions(ideal=True))
    assert isinstance(skin, ProximitySkin)
    polys = shapely.MultiPolygon([shapely.Polygon(o.vertices) for o in world.obstacles])
    theta = _near_config(world)
    r = skin.read(theta)
    from sensorimotor.planning.arm import body_points

    pts = body_points(ARM, theta, r.link, r.offset)
    for k in range(len(pts)):
        ref = polys.distance(shapely.Point(pts[k]))
        if ref <= skin.options.range:
            assert r.distance[k] == pytest.approx(ref, abs=1e-9)
            target = pts[k] + ref * r.toward[k]
            assert polys.distance(shapely.Point(target)) < 1e-9
        else:
            assert np.isinf(r.distance[k])
    assert np.isfinite(r.distance).sum() > 3


def test_cone_skin_never_reads_closer_than_truth_and_sees_reflectivity():
    world = _world()
    theta = _near_config(world)
    ideal = SimulatedSkin(ARM, world, SkinOptions(ideal=True)).read(theta)
    opts = SkinOptions(noise_std=0.0, quantization=0.0)
    cone = SimulatedSkin(ARM, world, opts).read(theta)
    seen = np.isfinite(cone.distance)
    assert seen.any()
    assert np.all(cone.distance[seen] >= ideal.distance[seen] - 1e-12)
    # a darker copy of the same world reads farther by 1 / sqrt(rho)
    dark = World(tuple(Obstacle(o.vertices, 0.25 * o.reflectivity) for o in world.obstacles))
    far = SimulatedSkin(ARM, dark, opts).read(theta)
    both = seen & np.isfinite(far.distance)
    np.testing.assert_allclose(far.distance[both], 2 * cone.distance[both])
    quant = SimulatedSkin(ARM, world, SkinOptions(quantization=0.005),
                          np.random.default_rng(1)).read(theta)
    q = quant.distance[np.isfinite(quant.distance)]
    np.testing.assert_allclose(q / 0.005, np.round(q / 0.005), atol=1e-9)


def test_dead_sensors():
    skin = SimulatedSkin(ARM, _world(), SkinOptions(dead_fraction=0.05), np.random.default_rng(0))
    total = len(skin.layout.link)
    assert skin.n_sensors == total - round(0.05 * total)
    assert len(skin.read(np.zeros(2)).link) == skin.n_sensors
    with pytest.raises(ValueError, match="all sensors dead"):
        SkinOptions(dead_fraction=1.0)


def test_skin_yaml(tmp_path):
    path = tmp_path / "skin.yaml"
    path.write_text("spacing: 0.03\ncone_half_angle_deg: 45\ndead_fraction: 0.1\n")
    opts = SkinOptions.load(path)
    assert opts.spacing == 0.03 and opts.cone_half_angle == pytest.approx(np.pi / 4)
    path.write_text("dead_fraction: 1.0\n")
    with pytest.raises(InputError, match="all sensors dead"):
        SkinOptions.load(path)
    path.write_text("colour: red\n")
    with pytest.raises(InputError, match="unknown skin option"):
        SkinOptions.load(path)


@pytest.mark.parametrize("stratum", STRATA)
def test_random_worlds_have_free_start_and_goal(stratum):
    gen = random_world(stratum, np.random.default_rng(11), seed=11)
    c = arm_clearance(gen.world, gen.arm, np.stack([gen.start, gen.goal]))
    assert np.all(c >= 0.08)
    data = json.loads(json.dumps(gen.to_dict()))
    assert World.from_dict(data).arm == gen.arm
    if stratum == "limits":
        assert gen.arm.topology == "square"

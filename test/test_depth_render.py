"""Tests of the simulated Kinect v1 depth renderer (where_pkg.sim.kinect)."""
import math
import os

import numpy as np
import pytest

from where_pkg.depth.camera import Intrinsics
from where_pkg.sim.kinect import Box, DepthRenderer, KinectModel, StaticScene
from where_pkg.geometry import SensorGeometry
from where_pkg.config import ConfigError
from where_pkg.sim.body import body_pose
from where_pkg.sim.people import Furniture, Walls
from where_pkg.sim.scenario import load_scenario, scenario_from_dict
from where_pkg.sim.single import (World, bodies_from_detections, depth_rng, true_geometry,
                                  world_detections)

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
#: A big room: the far wall 7 m in front of a sensor at the origin looking along +x.
ROOM = Walls((-1.0, 7.0), (-5.0, 5.0), 3.0)
#: Ideal depth: no noise, no quantisation, no dropouts, no shadows.
EXACT = KinectModel(noise=0.0, disparity_step=0.0, edge_dropout=0.0, dropout=0.0,
                    shadows=False)


def sensor(position=(0.0, 0.0, 1.0), pitch=0.0, yaw=0.0, size=(320, 240)):
    """A Kinect-like geometry (57 x 43 degrees) and its intrinsics at ``size``."""
    geo = SensorGeometry(position, (0.0, pitch, yaw), (57.0, 43.0), (0.5, 4.5), (640, 480))
    return geo, Intrinsics.from_geometry(geo, size)


def renderer(model=EXACT, walls=ROOM, boxes=(), seed=0, **where):
    geo, intr = sensor(**where)
    return DepthRenderer(geo, intr, StaticScene(walls, tuple(boxes)), model,
                         np.random.default_rng(seed))


def facing(x, y=0.0, height=1.75, radius=0.22, **pose):
    """A person standing at (x, y) facing the sensor at the origin (heading -x)."""
    return body_pose((x, y), math.pi, height, radius, 0.575 * height, **pose)


def wall_at(distance):
    """A room whose far wall is ``distance`` in front of the origin."""
    return Walls((-1.0, distance), (-5.0, 5.0), 3.0)


# -- the static scene -----------------------------------------------------------------------
@pytest.mark.parametrize("pitch", [0.0, 15.0])
def test_floor_depth_is_the_analytic_value(pitch):
    r = renderer(pitch=pitch, size=(640, 480))
    p = math.radians(pitch)
    # A ray (x, y, 1) of a sensor h above the floor pitched down by p meets the floor at
    # optical depth z = h / (y cos p + sin p), whatever x.
    slope = r.intrinsics.ray_y.astype(float) * math.cos(p) + math.sin(p)
    rows = np.flatnonzero(slope > 1.0 / 7.0)        # floor nearer than 7 m: not the far wall
    expected = 1.0 / slope[rows]
    assert len(rows) > 50
    for col in (0, 320, 639):
        assert r.background[rows, col] == pytest.approx(expected, rel=1e-5)
    z, label = r.ideal([])
    assert z.dtype == np.float32 and label.dtype == np.int16 and np.all(label == -1)
    depth = r.render([])
    assert depth.dtype == np.uint16 and depth.shape == (480, 640)
    assert np.abs(depth[rows, 320] - 1000.0 * expected).max() <= 0.5 + 1e-3


def test_far_wall_and_out_of_range_read_zero():
    r = renderer(walls=wall_at(6.0))
    assert r.background[120, 160] == pytest.approx(6.0, rel=1e-5)   # the image centre
    assert r.render([])[120, 160] == 6000
    far = renderer(walls=wall_at(8.5))                 # beyond max_range (8 m)
    assert far.background[120, 160] == pytest.approx(8.5, rel=1e-5)
    assert far.render([])[120, 160] == 0
    near = renderer(model=KinectModel(noise=0.0, disparity_step=0.0, dropout=0.0,
                                      min_range=0.5), walls=wall_at(6.0))
    close = near.render([facing(0.45)])               # a torso 0.3 m away: too near
    z, label = near.ideal([facing(0.45)])
    assert np.all(close[label == 0] == 0) and (label == 0).sum() > 1000


def test_a_chair_stands_in_the_background():
    chair = Furniture("chair", (3.0, 0.0), 180.0, (0.45, 0.45, 0.9))   # facing the sensor
    boxes = [Box(c, s, chair.yaw) for c, s in chair.boxes()]
    empty, furnished = renderer(), renderer(boxes=boxes)
    changed = furnished.background < empty.background - 0.05
    geo, intr = sensor()

    def pixel(x, z):
        u, v = intr.project(geo.to_optical(np.array([x, 0.0, z])))
        return int(v), int(u)

    # The seat's front, just below 0.45 m, 2.775 m away; the backrest up to 0.9 m.
    assert changed[pixel(2.8, 0.43)]
    assert furnished.background[pixel(2.8, 0.43)] == pytest.approx(2.775, abs=0.01)
    assert furnished.background[pixel(3.2, 0.8)] == pytest.approx(3.175, abs=0.01)
    assert not changed[pixel(3.2, 0.95)]            # above the backrest: the far wall
    assert not changed[pixel(2.8, 0.2)]             # under the seat, between the legs
    assert changed.sum() > 1000
    assert np.all(furnished.ideal([])[1] == -1)


def test_a_box_turned_by_its_yaw():
    # A flat box 2 m wide, 0.1 m deep: turned by 90 degrees it is narrow from the sensor.
    wide = renderer(boxes=[Box((3.0, 0.0, 1.0), (0.1, 2.0, 0.5))])
    turned = renderer(boxes=[Box((3.0, 0.0, 1.0), (0.1, 2.0, 0.5), 90.0)])
    base = renderer().background
    cover = [(r.background < base - 0.05).sum() for r in (wide, turned)]
    assert cover[1] < 0.2 * cover[0]
    assert wide.background[120, 160] == pytest.approx(2.95, abs=1e-4)
    assert turned.background[120, 160] == pytest.approx(2.0, abs=1e-4)


def test_scene_from_a_scenario_and_sensor_outside_the_walls():
    sc = scenario_from_dict({"layout": "paper.yaml", "people": 0, "furniture": [
        {"kind": "chair", "at": [2.0, 1.0]}, {"kind": "table", "at": [3.0, -1.0]},
        {"kind": "box", "at": [1.0, 2.0]}]}, source="<test>")
    scene = StaticScene.from_scenario(sc)
    assert len(scene.boxes) == 6 + 5 + 1 and scene.walls == sc.walls
    assert StaticScene.from_scenario(scenario_from_dict(
        {"layout": "paper.yaml", "people": 0}, source="<test>")).boxes == ()
    geo, intr = sensor(position=(9.5, 0.0, 1.0))
    with pytest.raises(ValueError, match=r"sensor at \[9.5, 0.0, 1.0\] is outside the walls"):
        DepthRenderer(geo, intr, StaticScene(ROOM))


# -- people ---------------------------------------------------------------------------------
@pytest.mark.parametrize("distance", [1.5, 2.5, 4.0])
def test_nearest_body_surface_is_the_torso_front(distance):
    body = facing(distance)
    r = renderer(size=(640, 480))
    z, label = r.ideal([body])
    assert z[label == 0].min() == pytest.approx(distance - body.torso_depth, abs=0.003)
    # The ground-truth torso centre is behind the surface the sensor sees there.
    u, v = r.intrinsics.project(r.geometry.to_optical(body.joint("torso")))
    assert label[int(v), int(u)] == 0
    assert 0.0 < distance - z[int(v), int(u)] <= body.torso_depth + 0.005
    depth = r.render([body])
    x, y, w, h = roi(label == 0)
    assert depth[y:y + h, x:x + w].min() == pytest.approx(
        1000.0 * (distance - body.torso_depth), abs=3.0)


def roi(mask):
    rows, cols = np.flatnonzero(mask.any(axis=1)), np.flatnonzero(mask.any(axis=0))
    return cols[0], rows[0], cols[-1] - cols[0] + 1, rows[-1] - rows[0] + 1


def test_body_silhouette_has_the_body_size():
    body = facing(3.0, height=1.8, radius=0.22)
    r = renderer(size=(640, 480))
    _, label = r.ideal([body])
    x, y, w, h = roi(label == 0)
    fx, fy = r.intrinsics.fx, r.intrinsics.fy
    # Head top 0.8 m above the sensor, feet 1 m below; shoulders and arms 2 x 0.22 m wide.
    assert y == pytest.approx(r.intrinsics.cy - fy * 0.8 / 3.0, abs=2)
    assert y + h == pytest.approx(r.intrinsics.cy + fy * 1.0 / 3.0, abs=3)
    assert w == pytest.approx(fx * 0.44 / 3.0, rel=0.12)


def test_nearer_person_hides_the_farther():
    r = renderer()
    near, far = facing(2.0), facing(3.5)
    alone = (r.ideal([far])[1] == 0).sum()
    z, label = r.ideal([far, near])
    # Only glimpses between the near one's legs and beside its arms remain.
    assert alone > 500 and (label == 0).sum() < 0.05 * alone
    assert (label == 1).sum() > alone
    assert label[120, 160] == 1 and z[120, 160] == r.ideal([near])[0][120, 160]
    aside = facing(3.5, y=0.5)
    _, label = r.ideal([aside, near])
    seen = (label == 0).sum() / (r.ideal([aside])[1] == 0).sum()
    assert 0.1 < seen < 0.9
    assert r.render([far, near])[120, 160] == r.render([near])[120, 160]


def test_raised_arm_and_walking_legs_show():
    r = renderer(size=(640, 480))
    still = r.ideal([facing(3.0)])[1] == 0
    up = r.ideal([facing(3.0, arm_raise=(1.0, 0.0))])[1] == 0
    top = roi(still)[1]
    # The raised hand reaches above the head; facing the sensor, the left arm is on the
    # image's right.
    above = up[:top]
    assert above.sum() > 50 and np.flatnonzero(above.any(axis=0)).min() > 320
    geo = r.geometry
    walk = body_pose((3.0, 0.0), math.pi / 2, 1.75, 0.22, 1.0, phase=math.pi / 2, speed=1.4)
    stand = body_pose((3.0, 0.0), math.pi / 2, 1.75, 0.22, 1.0)
    feet = [roi(r.ideal([b])[1] == 0) for b in (stand, walk)]
    u = geo.fx * 0.3 / 3.0                               # legs apart by > 0.3 m sideways
    assert feet[1][2] > feet[0][2] + u


# -- the Kinect's errors --------------------------------------------------------------------
def wall_noise(distance, step, size=(320, 240), frames=5):
    """Errors (m) of the readings of the image centre on a wall ``distance`` away."""
    model = KinectModel(disparity_step=step, dropout=0.0, edge_dropout=0.0, shadows=False)
    r = renderer(model=model, walls=wall_at(distance), size=size)
    half_w, half_h = size[0] // 2, size[1] // 2
    centre = (slice(half_h - 30, half_h + 30), slice(half_w - 40, half_w + 40))
    readings = np.array([r.render([])[centre] for _ in range(frames)], dtype=float) / 1000.0
    return readings - r.background[centre]


def test_noise_grows_with_the_square_of_depth():
    sigma = KinectModel().noise
    near, far = (wall_noise(z, step=0.0).std() for z in (2.0, 4.0))
    assert near == pytest.approx(sigma * 4.0, rel=0.1)
    assert far == pytest.approx(sigma * 16.0, rel=0.1)
    assert far / near == pytest.approx(4.0, rel=0.1)
    # Quantised, the error on a wall depends on where its disparity falls between steps;
    # over walls at a few distances it keeps growing as z^2 (the step grows as z^2 too).
    step = 1.0 / 8.0
    rms = [np.sqrt(np.mean([np.mean(wall_noise(z * (1.0 + 0.004 * k), step, frames=2) ** 2)
                            for k in range(8)])) for z in (2.0, 4.0)]
    assert rms[1] / rms[0] == pytest.approx(4.0, rel=0.2)
    quantum = 2.0 ** 2 * step / KinectModel().focal_baseline_at(320)
    assert rms[0] == pytest.approx(math.hypot(sigma * 4.0, quantum / math.sqrt(12.0)), rel=0.2)


def test_depth_comes_in_disparity_steps():
    model = KinectModel(noise=0.0, dropout=0.0, edge_dropout=0.0, shadows=False)
    r = renderer(model=model, pitch=20.0, size=(320, 240))
    depth = r.render([]).astype(float) / 1000.0
    fb = model.focal_baseline_at(320)
    assert fb == pytest.approx(580 * 0.075 / 2)
    levels = fb / depth[depth > 0] / model.disparity_step
    assert np.abs(levels - np.rint(levels)).max() < 0.1
    # On the floor the readings jump from level to level: 4.6 cm apart at 3 m (QVGA).
    column = np.unique(depth[:, 160])
    steps = np.diff(column[(column > 2.8) & (column < 3.2)])
    assert steps.min() == pytest.approx(3.0 ** 2 * model.disparity_step / fb, rel=0.15)


def test_projector_shadow_left_of_a_person():
    body = facing(2.0)
    model = KinectModel(noise=0.0, disparity_step=0.0, dropout=0.0, edge_dropout=0.0)
    wall = 5.0
    for right in (True, False):
        m = KinectModel(**{**model.__dict__, "projector_right": right})
        r = renderer(model=m, walls=wall_at(wall))
        _, label = r.ideal([body])
        depth = r.render([body])
        row = int(r.intrinsics.project(r.geometry.to_optical(body.joint("torso")))[1])
        cols = np.flatnonzero(label[row] == 0)
        width = m.focal_baseline_at(320) * (1.0 / 2.0 - 1.0 / wall)
        beside = depth[row, :cols[0]][::-1] if right else depth[row, cols[-1] + 1:]
        other = depth[row, cols[-1] + 1:] if right else depth[row, :cols[0]][::-1]
        band = np.argmax(beside > 0)
        assert band == pytest.approx(width, abs=1.5)
        assert other[0] > 0
        assert np.all(depth[row, cols] > 0)


def test_edge_and_random_dropouts():
    body = facing(2.0)
    base = dict(noise=0.0, disparity_step=0.0, shadows=False, dropout=0.0)
    r = renderer(model=KinectModel(**base, edge_dropout=1.0))
    _, label = r.ideal([body])
    row = 120
    cols = np.flatnonzero(label[row] == 0)
    depth = r.render([body])
    assert depth[row, cols[0] - 1] == 0 and depth[row, cols[-1] + 1] == 0    # the far side
    assert depth[row, cols[0]] > 0 and depth[row, cols[-1]] > 0
    kept = renderer(model=KinectModel(**base, edge_dropout=0.0)).render([body])
    assert np.all(kept > 0)
    rate = 0.05
    holes = renderer(model=KinectModel(**{**base, "dropout": rate}, edge_dropout=0.0),
                     walls=wall_at(4.0))
    zeros = np.mean([(holes.render([]) == 0).mean() for _ in range(4)])
    assert zeros == pytest.approx(rate, abs=0.01)


def test_seeded_renders_repeat_and_seeds_differ():
    bodies = [facing(2.5), facing(3.5, y=0.8)]
    streams = [renderer(model=KinectModel(), seed=s) for s in (4, 4, 5)]
    runs = [[r.render(bodies) for _ in range(3)] for r in streams]
    assert all(np.array_equal(a, b) for a, b in zip(runs[0], runs[1]))
    assert not np.array_equal(runs[0][0], runs[0][1])      # frames of one stream differ
    assert not np.array_equal(runs[0][0], runs[2][0])
    geo, intr = sensor()
    default = [DepthRenderer(geo, intr, StaticScene(ROOM)).render(bodies) for _ in range(2)]
    assert np.array_equal(default[0], default[1])


def test_qvga_and_vga_agree():
    bodies = [facing(2.5), facing(3.2, y=-0.7, arm_raise=(0.0, 0.6))]
    small, big = renderer(size=(320, 240)), renderer(size=(640, 480))
    z_small, label_small = small.ideal(bodies)
    z_big, label_big = big.ideal(bodies)
    for i in range(len(bodies)):
        assert (label_small == i).sum() == pytest.approx((label_big == i).sum() / 4, rel=0.04)
        assert z_small[label_small == i].min() == pytest.approx(z_big[label_big == i].min(),
                                                                abs=0.005)
    # A QVGA pixel's ray runs through the corner of four VGA pixels: the mean of the four.
    blocks = z_big.reshape(240, 2, 320, 2).mean(axis=(1, 3))
    agree = np.abs(blocks - z_small) < 0.01
    assert agree.mean() > 0.97
    # Same noise in metres, twice the quantisation step.
    noise = [wall_noise(3.0, step=0.0, size=s).std() for s in ((320, 240), (640, 480))]
    assert noise[0] == pytest.approx(noise[1], rel=0.1)
    model = KinectModel()
    assert model.focal_baseline_at(320) == pytest.approx(model.focal_baseline_at(640) / 2)


@pytest.mark.parametrize("changes, named", [
    ({"noise": -1.0}, "kinect.noise: must be >= 0, got -1.0"),
    ({"max_range": 0.2}, "kinect.max_range: must be > min_range, got 0.2"),
    ({"dropout": 1.5}, "kinect.dropout: must be a probability in [0, 1], got 1.5"),
    ({"edge_dropout": "half"}, "kinect.edge_dropout: must be a finite number, got 'half'"),
    ({"shadows": 1}, "kinect.shadows: must be true or false, got 1"),
    ({"focal_baseline": 0.0}, "kinect.focal_baseline: must be > 0, got 0.0"),
])
def test_bad_kinect_model_names_the_field(changes, named):
    with pytest.raises(ConfigError) as err:
        KinectModel(**changes)
    assert named in str(err.value)
    with pytest.raises(ConfigError, match=r"kinect: unknown key\(s\) \['gain'\]"):
        KinectModel.from_dict({"gain": 2})
    assert KinectModel.from_dict({"noise": 0.002}).noise == 0.002


# -- from the world's message to depth ------------------------------------------------------
def test_world_people_render_where_they_are():
    sc = load_scenario(os.path.join(ROOT, "config", "scenarios", "depth_room.yaml"))
    geo = true_geometry(sc, "id1")
    r = DepthRenderer(geo, Intrinsics.from_geometry(geo, (320, 240)),
                      StaticScene.from_scenario(sc), rng=depth_rng(sc, "id1"))
    world = World(sc)
    checked = 0
    for _ in range(30):
        frame = world.step()
        bodies = bodies_from_detections(world_detections(frame))
        z, label = r.ideal(bodies)
        for i, torso in enumerate(frame.torso):
            p = geo.to_optical(torso)
            u, v = r.intrinsics.project(p)
            if not (0.5 < p[2] and 5 < u < 315 and 5 < v < 235):
                continue
            seen = label[int(v), int(u)]
            if seen == i:       # the body's surface (torso or an arm) before the centre
                assert 0.0 < p[2] - z[int(v), int(u)] < bodies[i].radius + 0.02
                checked += 1
            else:               # someone or something in front
                assert z[int(v), int(u)] < p[2] - 0.05
        depth = r.render(bodies)
        assert depth.shape == (240, 320) and (depth > 0).mean() > 0.8
    assert checked >= 20

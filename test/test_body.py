"""Tests of the articulated simulated people (where_pkg.sim.body) and what the crowd, the
scenario files and the world do with them: heading, gait, gestures, furniture, walls."""
import math
import os
import typing

import numpy as np
import pytest

from where_pkg.config import ConfigError
from where_pkg.sim import Simulation, load_scenario, scenario_from_dict
from where_pkg.sim.body import (JOINT_NAMES, PART_NAMES, BodyPose, body_joints, body_pose,
                                stride_length)
from where_pkg.sim.people import FURNITURE_SIZES, Furniture, FurnitureKind, Gesture
from where_pkg.sim.single import (DEPTH_STREAM, World, bodies_from_detections, depth_rng,
                                  people_from_detections, world_detections)

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SCENARIOS = os.path.join(ROOT, "config", "scenarios")
ONE_SENSOR = {"sensors": {"s1": {"position": [0.0, 0.0, 1.0], "orientation": [0, 0, 0]}}}
J = {name: i for i, name in enumerate(JOINT_NAMES)}


def joints(heading=0.0, height=1.75, radius=0.22, torso=1.0, **gait):
    return body_joints((1.0, 2.0), heading, height, radius, torso, **gait)


def forward_of(j, heading):
    """Each joint's offset along the heading from the floor point (1, 2)."""
    return (j[:, :2] - (1.0, 2.0)) @ (math.cos(heading), math.sin(heading))


def scenario(**keys):
    data = {"layout": ONE_SENSOR, "room": {"x": [0.5, 4.5], "y": [-2.0, 2.0]}, "people": 0,
            "duration": 2.0, "seed": 3}
    data.update(keys)
    return scenario_from_dict(data, source="<test>")


# -- joints ---------------------------------------------------------------------------------
def test_joint_names_and_standing_proportions():
    assert len(JOINT_NAMES) == 16 and JOINT_NAMES[:4] == ("head", "neck", "torso", "pelvis")
    j = joints(height=1.8)
    z = {name: j[J[name], 2] for name in JOINT_NAMES}
    assert z["head"] == 1.8 and z["torso"] == 1.0
    assert z["left_foot"] == pytest.approx(0.0, abs=1e-12)
    assert z["right_foot"] == pytest.approx(0.0, abs=1e-12)
    # Drillis & Contini: shoulders 0.818, hips 0.53, knees 0.285, hands ~0.43 of the height.
    assert z["neck"] == z["left_shoulder"] == pytest.approx(0.818 * 1.8)
    assert z["pelvis"] == z["left_hip"] == pytest.approx(0.53 * 1.8)
    assert z["left_knee"] == pytest.approx(0.285 * 1.8)
    assert z["left_hand"] == pytest.approx(0.432 * 1.8, abs=0.01)
    assert z["left_foot"] < z["left_knee"] < z["left_hip"] < z["torso"] < z["neck"] < z["head"]
    # Standing: legs together below the hips, arms straight down below the shoulders.
    assert np.allclose(j[J["left_foot"], :2], j[J["left_hip"], :2])
    assert np.allclose(j[J["right_hand"], :2], j[J["right_shoulder"], :2])
    # Shoulders plus the arms' thickness span the body's diameter.
    spacing = np.linalg.norm(j[J["left_shoulder"]] - j[J["right_shoulder"]])
    assert spacing == pytest.approx(2 * (0.22 - 0.026 * 1.8))


@pytest.mark.parametrize("heading", [0.0, 1.0, math.pi / 2, -2.5])
def test_left_is_the_persons_own_left(heading):
    j = joints(heading=heading, phase=0.7, speed=1.0)
    left = np.array([-math.sin(heading), math.cos(heading)])
    for part in ("shoulder", "elbow", "hand", "hip", "knee", "foot"):
        assert (j[J[f"left_{part}"], :2] - j[J[f"right_{part}"], :2]) @ left > 0.1


@pytest.mark.parametrize("speed", [0.0, 0.6, 1.4, 2.0])
@pytest.mark.parametrize("phase", np.linspace(0.0, 2 * math.pi, 9))
def test_head_top_at_height_and_a_foot_on_the_floor(phase, speed):
    j = joints(height=1.7, phase=phase, speed=speed, arm_raise=(0.3, 0.0))
    assert j[J["head"], 2] == 1.7 and j[J["torso"], 2] == 1.0
    assert min(j[J["left_foot"], 2], j[J["right_foot"], 2]) == pytest.approx(0.0, abs=1e-12)
    assert j[J["pelvis"], 2] < 1.0


def test_walking_legs_alternate_and_arms_counter_swing():
    heading = 0.8
    front, back = (forward_of(joints(heading=heading, phase=p, speed=1.4), heading)
                   for p in (math.pi / 2, 3 * math.pi / 2))
    assert front[J["left_foot"]] > 0.25 and front[J["right_foot"]] < -0.25
    assert back[J["left_foot"]] < -0.25 and back[J["right_foot"]] > 0.25
    assert front[J["left_hand"]] < -0.05 and front[J["right_hand"]] > 0.05
    assert back[J["left_hand"]] > 0.05 and back[J["right_hand"]] < -0.05
    # The swing grows with the speed; standing, nothing swings.
    reach = [np.ptp(forward_of(joints(heading=heading, phase=math.pi / 2, speed=v),
                               heading)[[J["left_foot"], J["right_foot"]]])
             for v in (0.0, 0.5, 1.0, 1.4)]
    assert reach[0] == pytest.approx(0.0, abs=1e-12)
    assert reach[0] < reach[1] < reach[2] < reach[3]
    # The forward-swinging leg bends its knee (its foot is off the floor).
    swing = joints(heading=heading, phase=0.0, speed=1.4)      # left leg moving forward
    assert swing[J["left_foot"], 2] > 0.05 and swing[J["right_foot"], 2] == pytest.approx(0.0)


def test_raised_arm():
    j = joints(height=1.75, arm_raise=(1.0, 0.0))
    assert j[J["left_hand"], 2] > 1.75 + 0.3                      # above the head
    assert np.allclose(j[J["left_hand"], :2], j[J["left_shoulder"], :2])   # straight up
    assert j[J["right_hand"], 2] < j[J["right_shoulder"], 2]
    half = joints(height=1.75, arm_raise=(0.0, 0.5))               # sideways, horizontal
    assert half[J["right_hand"], 2] == pytest.approx(half[J["right_shoulder"], 2])
    assert half[J["right_hand"], 1] < half[J["right_shoulder"], 1] - 0.6
    # A raised arm does not swing while walking.
    a, b = (joints(arm_raise=(1.0, 0.0), phase=p, speed=1.4) for p in (0.5, 2.5))
    assert np.allclose(a[J["left_hand"]], b[J["left_hand"]])


def test_bad_pose_arguments():
    with pytest.raises(ValueError, match="torso_height must lie between the hips"):
        joints(height=1.75, torso=1.6)
    with pytest.raises(ValueError, match="height > 0 and radius > 0"):
        joints(radius=0.0)


# -- body parts -----------------------------------------------------------------------------
def inside(body, part, point):
    k = PART_NAMES.index(part)
    local = body.axes[k].T @ (np.asarray(point) - body.centres[k]) / body.radii[k]
    return float(np.linalg.norm(local))


@pytest.mark.parametrize("gait", [{}, {"phase": 1.2, "speed": 1.3, "arm_raise": (0.4, 1.0)}])
def test_body_rebuilt_from_its_joints_alone(gait):
    pose = body_pose((0.5, -1.0), 2.0, 1.82, 0.235, 1.05, **gait)
    again = BodyPose.from_joints(pose.joints.tolist())
    for name in ("joints", "centres", "axes", "radii"):
        assert np.allclose(getattr(again, name), getattr(pose, name), atol=1e-12)
    assert (again.height, again.radius) == pytest.approx((1.82, 0.235))
    assert len(PART_NAMES) == len(pose.centres) == 13
    for axes in pose.axes:
        assert np.allclose(axes.T @ axes, np.eye(3), atol=1e-12)
    assert np.all(pose.radii > 0.02)


@pytest.mark.parametrize("radius, depth", [(0.2, 0.11), (0.22, 0.121), (0.24, 0.132)])
def test_torso_holds_the_ground_truth_and_has_adult_size(radius, depth):
    pose = body_pose((0.0, 0.0), 0.3, 1.75, radius, 1.0, phase=2.0, speed=1.0)
    assert pose.torso_depth == pytest.approx(depth, abs=0.002)
    assert inside(pose, "torso", pose.joint("torso")) < 0.8
    assert inside(pose, "head", pose.joint("head") - (0, 0, 0.02)) < 1.0
    assert inside(pose, "left_forearm", pose.joint("left_hand")) < 1.0
    # Across the shoulders and arms the body is 2 x radius wide.
    standing = body_pose((0.0, 0.0), 0.0, 1.75, radius, 1.0)
    k = PART_NAMES.index("left_upper_arm")
    assert standing.centres[k][1] + standing.radii[k, 1] == pytest.approx(radius, abs=1e-9)


def test_many_bodies_at_once_are_the_bodies_one_by_one():
    batch = np.array([joints(heading=h, phase=h, speed=1.0, arm_raise=(h / 3, 0.2))
                      for h in (0.0, 1.0, 2.0, 3.0)])
    for many, one in zip(BodyPose.many(batch), map(BodyPose.from_joints, batch)):
        for name in ("joints", "centres", "axes", "radii"):
            assert np.allclose(getattr(many, name), getattr(one, name), atol=1e-12)
        assert (many.height, many.radius) == pytest.approx((one.height, one.radius))
    assert BodyPose.many(np.zeros((0, 16, 3))) == []
    batch[2, J["head"], 2] = np.nan
    with pytest.raises(ValueError, match="body 2: need .* finite joints"):
        BodyPose.many(batch)
    with pytest.raises(ValueError, match="person 'c': need .* finite joints"):
        BodyPose.many(batch, names="abcd")


def test_from_joints_refuses_what_is_not_a_body():
    j = joints()
    with pytest.raises(ValueError, match=r"need \(16, 3\) finite joints"):
        BodyPose.from_joints(j[:15])
    bad = j.copy()
    bad[3, 0] = np.nan
    with pytest.raises(ValueError, match="finite joints"):
        BodyPose.from_joints(bad)
    flat = j.copy()
    flat[J["left_shoulder"]] = flat[J["right_shoulder"]]
    with pytest.raises(ValueError, match="shoulder spacing"):
        BodyPose.from_joints(flat)


# -- crowd: heading, gait, gestures ---------------------------------------------------------
def test_heading_follows_the_motion_and_gait_follows_the_distance():
    sc = scenario(people=[{"path": [[0.0, 1.0, 0.0], [1.0, 1.0, 1.0], [3.0, 3.0, 3.0]],
                           "height": 1.75},
                          {"at": [4.0, 1.5]}, {"at": [2.0, 1.0], "heading": 90}],
                  duration=4.0, rate=10.0)
    world = World(sc)
    crowd = world.crowd
    assert crowd.heading[0] == pytest.approx(math.pi / 2)      # towards its first move
    assert crowd.heading[1] == pytest.approx(math.atan2(-1.5, -1.5))   # the room centre
    assert crowd.heading[2] == pytest.approx(math.pi / 2)      # as given
    phases = []
    for _ in range(40):                                     # frames 0 .. 39
        world.step()
        phases.append(crowd.phase[0])
    # Walked 1 m up +y, then on to (3, 3) at 1.41 m/s, where it stands from 3 s on.
    assert crowd.heading[0] == pytest.approx(math.atan2(2.0, 2.0))
    walked = (phases[20] - phases[10]) % (2 * math.pi)      # 1.41 m from 1 s to 2 s
    assert walked == pytest.approx(2 * math.pi * math.sqrt(2.0)
                                   / stride_length(1.75, math.sqrt(2.0)))
    assert phases[39] == phases[30]                          # standing: the gait stops
    assert crowd.gait_speed[0] < 0.1                         # and the legs come together
    assert crowd.heading[2] == pytest.approx(math.pi / 2) and crowd.gait_speed[2] == 0.0


def test_gestures_raise_and_lower_an_arm():
    g = Gesture("right", 2.0, 5.0)
    assert [g.raise_at(t) for t in (1.0, 2.0, 2.25, 2.5, 4.0, 4.75, 5.0, 6.0)] == \
        pytest.approx([0.0, 0.0, 0.5, 1.0, 1.0, 0.5, 0.0, 0.0])
    short = Gesture("left", 0.0, 0.4)                  # still comes up (half the time each)
    assert short.raise_at(0.2) == 1.0
    sc = scenario(people=[{"at": [2.0, 0.0], "gestures": [{"arm": "right", "t": [0.5, 1.5]},
                                                          {"arm": "left", "t": [1.0, 1.2]}]}],
                  rate=10.0)
    world = World(sc)
    raised = [tuple(world.step().joints[0][[J["left_hand"], J["right_hand"]], 2])
              for _ in range(20)]
    assert raised[5][1] < 1.0 and raised[10][1] > 1.8 and raised[19][1] < 1.0
    assert raised[11][0] > 1.8 and raised[5][0] < 1.0


# -- scenario keys --------------------------------------------------------------------------
@pytest.mark.parametrize("keys, named", [
    ({"furniture": {"kind": "chair"}}, "furniture: need a list of mappings, got {'kind': 'chair'}"),
    ({"furniture": [{"kind": "sofa", "at": [1, 1]}]},
     "furniture[0].kind: must be one of ['box', 'chair', 'table'], got 'sofa'"),
    ({"furniture": [{"kind": "box"}]}, "furniture[0]: missing key 'at'"),
    ({"furniture": [{"kind": "box", "at": [1, 1], "colour": "red"}]},
     "furniture[0]: unknown key(s) ['colour'] (known: ['at', 'kind', 'size', 'yaw'])"),
    ({"furniture": [{"kind": "table", "at": [1, 1, 0]}]},
     "furniture[0].at: need a list of 2 numbers, got [1, 1, 0]"),
    ({"furniture": [{"kind": "box", "at": [1, 1], "yaw": "left"}]},
     "furniture[0].yaw: must be a finite number, got 'left'"),
    ({"furniture": [{"kind": "box", "at": [1, 1], "size": [1, 0, 1]}]},
     "furniture[0].size: must be > 0, got 0.0"),
    ({"furniture": [{"kind": "chair", "at": [1, 1], "size": [1, 1, 1]}]},
     "furniture[0].size: a chair has a fixed size; leave it out"),
    ({"walls": [0, 5]}, "walls: must be a mapping, got [0, 5]"),
    ({"walls": {"z": 3}}, "walls: unknown key(s) ['z'] (known: ['height', 'x', 'y'])"),
    ({"walls": {"x": [5, 0]}}, "walls.x: need [min, max] with min < max, got [5, 0]"),
    ({"walls": {"height": 0}}, "walls.height: must be > 0, got 0"),
    ({"walls": {"x": [0.2, 6]}}, "walls: must enclose every sensor; s1 at [0.0, 0.0, 1.0]"),
    ({"walls": {"height": 0.8}}, "walls: must enclose every sensor; s1"),
    ({"walls": {"x": [-1, 4]}}, "walls: must enclose the room {'x': [0.5, 4.5]"),
    ({"people": [{"at": [1, 1], "heading": "north"}]},
     "people.scripted[0].heading: must be a finite number, got 'north'"),
    ({"people": [{"at": [1, 1], "gestures": {"arm": "left"}}]},
     "people.scripted[0].gestures: need a list of mappings, got {'arm': 'left'}"),
    ({"people": [{"at": [1, 1], "gestures": [{"arm": "up", "t": [0, 1]}]}]},
     "people.scripted[0].gestures[0].arm: must be one of ['left', 'right'], got 'up'"),
    ({"people": [{"at": [1, 1], "gestures": [{"arm": "left", "t": [2, 1]}]}]},
     "people.scripted[0].gestures[0].t: need [min, max] with min < max, got [2, 1]"),
    ({"people": [{"at": [1, 1], "gestures": [{"arm": "left"}]}]},
     "people.scripted[0].gestures[0]: missing key 't'"),
    ({"people": [{"at": [1, 1], "gestures": [{"arm": "left", "t": [0, 1], "kind": "clap"}]}]},
     "people.scripted[0].gestures[0].kind: must be one of ['raise', 'wave'], got 'clap'"),
])
def test_bad_furniture_walls_gestures_name_key_and_value(keys, named):
    with pytest.raises(ConfigError) as err:
        scenario(**keys)
    assert named in str(err.value)
    assert str(err.value).startswith("<test>")


def test_furniture_and_walls_defaults():
    sc = scenario(furniture=[{"kind": "chair", "at": [2, 1]}, {"kind": "table", "at": [3, -1]},
                             {"kind": "box", "at": [1, 1], "yaw": 30}])
    assert [f.size for f in sc.furniture] == [(0.45, 0.45, 0.9), (1.2, 0.8, 0.75),
                                              (0.4, 0.4, 0.4)]
    assert sc.furniture[2].yaw == 30.0 and sc.room.furniture == sc.furniture
    # Around the room (x 0.5..4.5, y -2..2) and the sensor at the origin, plus 0.5 m.
    assert (sc.walls.x, sc.walls.y, sc.walls.height) == ((-0.5, 5.0), (-2.5, 2.5), 2.8)
    sc = scenario(walls={"height": 3.5})
    assert (sc.walls.x, sc.walls.height) == ((-0.5, 5.0), 3.5)
    paper = load_scenario(os.path.join(SCENARIOS, "paper_crowd.yaml"))
    assert (paper.walls.x, paper.walls.y) == ((-0.5, 5.5), (-3.0, 3.0))


def test_every_furniture_kind_with_a_size_is_one_a_scenario_may_name():
    assert sorted(typing.get_args(FurnitureKind)) == sorted(FURNITURE_SIZES)


def test_chair_and_table_parts():
    chair = Furniture("chair", (2.0, 1.0), 90.0, (0.45, 0.45, 0.9))
    parts = chair.boxes()
    assert len(parts) == 6
    tops = sorted(round(c[2] + s[2] / 2, 6) for c, s in parts)
    assert tops == [0.4, 0.4, 0.4, 0.4, 0.45, 0.9]         # legs, seat, backrest
    back = max(parts, key=lambda p: p[0][2])[0]
    assert back[0] == pytest.approx(2.0) and back[1] < 1.0  # turned 90: the back is at -y
    table = Furniture("table", (0.0, 0.0), 0.0, (1.2, 0.8, 0.75)).boxes()
    assert len(table) == 5 and max(c[2] + s[2] / 2 for c, s in table) == pytest.approx(0.75)
    box = Furniture("box", (1.0, 1.0), 45.0, (1.0, 0.2, 0.5))
    assert box.clearance(np.array([[1.0, 1.0], [1.0 + 0.55 / math.sqrt(2), 1.0 + 0.55
                                                / math.sqrt(2)]])) == pytest.approx([0.0, 0.05])


@pytest.mark.parametrize("seed", [1, 2])
def test_walkers_never_walk_into_furniture(seed):
    furniture = [{"kind": "table", "at": [2.5, 0.0], "yaw": 20}, {"kind": "box", "at": [1.2, 1.2]},
                 {"kind": "chair", "at": [3.8, -1.2], "yaw": 45}]
    sc = scenario(people=8, furniture=furniture, duration=20.0, rate=10.0, seed=seed)
    world = World(sc)
    pieces, radius = sc.furniture, world.crowd.radius
    moved, previous = 0.0, None
    for _ in range(sc.n_frames):
        frame = world.step()
        for piece in pieces:
            assert np.all(piece.clearance(frame.torso[:, :2]) >= radius - 1e-9)
        if previous is not None:
            moved += np.linalg.norm(frame.torso[:, :2] - previous, axis=1).sum()
        previous = frame.torso[:, :2]
    assert moved > 8 * 5.0
    # The same walkers without furniture walk elsewhere (placement and steps avoid it).
    plain = World(scenario(people=8, duration=20.0, rate=10.0, seed=seed)).step()
    assert not np.array_equal(plain.torso, World(sc).step().torso)


def test_furniture_filling_the_room_is_refused_at_placement():
    sc = scenario(people=2, room={"x": [1.0, 3.0], "y": [-1.0, 1.0]},
                  furniture=[{"kind": "table", "at": [2.0, 0.0], "size": [1.8, 1.8, 0.7]}])
    with pytest.raises(ConfigError, match="cannot place 2 walkers .* out of 1 pieces"):
        World(sc).step()


# -- the same people as before; the world's message ------------------------------------------
#: Torso centres summed over the first 3 s of the shipped scenarios, and the last frame's,
#: as they were before people had bodies (commit c961601): bodies must not move anyone.
#: paper_walk's are those since walkers step aside from a scripted person (its crosser came
#: within 0.33 m of a walker at frame 85 before): its walker h03 alone moved.
GOLDEN = {
    "paper_crowd": ([1769.4587841015875, -246.1370023282833, 719.0676451090509],
                    [1.460560645127371, 0.12399000432529927, 0.9510786162176945]),
    "paper_walk": ([561.7297267855284, -93.10785916531182, 262.53892893581633],
                   [2.5, 0.41066666666666674, 1.0062499999999999]),
}


@pytest.mark.parametrize("name", sorted(GOLDEN))
def test_people_are_where_they_were_before_bodies(name):
    sc = load_scenario(os.path.join(SCENARIOS, f"{name}.yaml")).with_overrides(duration=3.0)
    frames = Simulation(sc).run()
    torso = np.array([[p.torso for p in f.people] for f in frames])
    total, first_last = GOLDEN[name]
    assert torso.sum(axis=(0, 1)).tolist() == total
    assert torso[-1, 0].tolist() == first_last
    world = World(sc)
    for frame in frames:
        step = world.step()
        assert np.array_equal(step.torso, [p.torso for p in frame.people])
        assert np.array_equal(step.joints[:, J["torso"]], step.torso)
        assert np.array_equal(step.joints[:, J["head"], 2], step.height)


def test_world_message_carries_every_joint_and_rebuilds_the_bodies():
    sc = load_scenario(os.path.join(SCENARIOS, "depth_room.yaml")).with_overrides(duration=2.0)
    world = World(sc)
    for _ in range(40):
        frame = world.step()
    people = world_detections(frame)
    assert all(p.joint_names == JOINT_NAMES and len(p.joints) == 16 for p in people)
    assert all(p.position == (p.joints[2][0], p.joints[2][1], 0.0) for p in people)
    ids, torso, height = people_from_detections(people)
    assert ids == list(frame.ids) and np.allclose(torso, frame.torso)
    bodies = bodies_from_detections(people)
    for body, mine in zip(bodies, world.crowd.poses()):
        assert np.allclose(body.centres, mine.centres) and np.allclose(body.radii, mine.radii)
    assert [b.height for b in bodies] == pytest.approx(height.tolist())
    short = people[1].__class__(people[1].sensor, "h02", people[1].position, people[1].roi, 1.0,
                                people[1].joints[:4], JOINT_NAMES[:4])
    with pytest.raises(ValueError, match=r"person 'h02': need joints .* missing \['left_"):
        bodies_from_detections([people[0], short])
    broken = people[0].__class__(people[0].sensor, "h01", people[0].position, people[0].roi,
                                 1.0, ((0.0, 0.0, 0.0),) * 16, JOINT_NAMES)
    with pytest.raises(ValueError, match="person 'h01': joints give height"):
        bodies_from_detections([broken])


def test_depth_streams_are_their_own():
    sc = load_scenario(os.path.join(SCENARIOS, "paper_walk.yaml"))
    first = depth_rng(sc, "id2").random(4)
    assert np.array_equal(first, depth_rng(sc, "id2").random(4))
    assert not np.array_equal(first, depth_rng(sc, "id1").random(4))
    expected = np.random.default_rng(np.random.SeedSequence(sc.seed,
                                                            spawn_key=(DEPTH_STREAM, 1)))
    assert np.array_equal(first, expected.random(4))
    for stream in np.random.SeedSequence(sc.seed).spawn(4):    # not one of the old four
        assert not np.array_equal(first, np.random.default_rng(stream).random(4))
    with pytest.raises(ConfigError, match="'id9' is not in the calibration"):
        depth_rng(sc, "id9")

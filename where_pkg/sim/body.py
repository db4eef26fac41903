"""Articulated simulated people: 16 joints of a walking or gesturing pose, and body-part ellipsoids.

A body is built in two steps: :func:`body_joints` places the joints from a person's floor
point, heading, size and gait; :meth:`BodyPose.from_joints` derives every body part (an
ellipsoid between two joints) from those joints alone. The second step needs nothing but the
joints because units render people from the ``/sim/people`` message, which carries only them.

Proportions are fractions of the stature after Drillis & Contini's segment table (as given in
Winter, *Biomechanics and Motor Control of Human Movement*): shoulder joints at 0.818, hip
joints at 0.530, knees at 0.285, chin at 0.870 of the height; upper arm 0.186, forearm 0.146,
hand 0.108, thigh 0.245 of it. Widths follow the body radius of the detection-level model:
shoulders plus arms span the body's diameter, as its cylinder did.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

#: Joint order of every (16, 3) joint array and of the ``/sim/people`` message.
JOINT_NAMES = ("head", "neck", "torso", "pelvis", "left_shoulder", "left_elbow",
               "left_hand", "right_shoulder", "right_elbow", "right_hand", "left_hip",
               "left_knee", "left_foot", "right_hip", "right_knee", "right_foot")
#: Index of each joint name.
JOINT = {name: i for i, name in enumerate(JOINT_NAMES)}
#: Body parts, one ellipsoid each, in the order of :attr:`BodyPose.centres`.
PART_NAMES = ("head", "neck", "torso", "shoulders", "pelvis", "left_upper_arm",
              "left_forearm", "right_upper_arm", "right_forearm", "left_thigh", "left_shin",
              "right_thigh", "right_shin")

# Heights above the floor and segment lengths, fractions of the stature.
SHOULDER_Z = 0.818
HIP_Z = 0.530
CHIN_Z = 0.870
UPPER_ARM = 0.186
#: Elbow to the hand's centre: the forearm and half the hand.
FOREARM_HAND = 0.146 + 0.054
HALF_HAND = 0.054
THIGH = HIP_Z - 0.285
SHIN = 0.285                 # knee to sole: the foot joint is on the floor when standing
HIP_HALF_SPACING = 0.055     # hip joint centres either side of the pelvis

# Part radii, fractions of the stature (mid-segment girths of an average adult).
HEAD_HALF_WIDTH, HEAD_HALF_DEPTH = 0.045, 0.055
NECK_RADIUS = 0.030
UPPER_ARM_RADIUS = 0.026
FOREARM_RADIUS = 0.020
THIGH_RADIUS = 0.045
SHIN_RADIUS = 0.030
GIRDLE_HALF_HEIGHT = 0.035   # the shoulder girdle, a flat ellipsoid across the shoulders
PELVIS_HALF_HEIGHT = 0.060
#: Front-back half depth of the torso over the body radius (0.12 m at a radius of 0.22 m).
TORSO_DEPTH_PER_RADIUS = 0.55
#: Half depths of the shoulder girdle and the pelvis over the torso's.
GIRDLE_DEPTH, PELVIS_DEPTH = 0.8, 0.9
#: Limbs reach past their joints by this fraction of their radius, so parts overlap there.
LIMB_OVERLAP = 0.5

# Gait.
#: Speed (m/s) from which the swing is full; slower walks swing less.
FULL_SWING_SPEED = 1.4
#: Hip swing at full speed either way, radians (the hips drop 6 % of their height).
LEG_SWING = math.radians(20.0)
#: Shoulder swing at full speed over the leg's.
ARM_SWING_PER_LEG = 0.7
#: Knee flexion of the forward-swinging leg at full speed, radians.
KNEE_FLEX = math.radians(45.0)
#: Elbow flexion while walking at full speed, radians, plus the forward swing itself.
ELBOW_FLEX = math.radians(12.0)
#: Upper arm of a waving arm: raised sideways this far (as ``arm_raise``; 0.5 horizontal),
#: so that the hand on the upright forearm stays below the top of the head.
WAVE_UPPER_LIFT = 0.4


def stride_length(height: float, speed: float) -> float:
    """Length of one gait cycle (two steps), metres: longer for taller and faster walkers.

    About 0.84 of the height at 1.3 m/s and 0.6 of it at 0.5 m/s, as measured for adults;
    the crowd advances the gait phase by 2 pi per stride walked.
    """
    return height * (0.45 + 0.3 * min(max(speed, 0.0), 2.0))


def _lift(vf: float, vz: float, out: float, angle: float) -> tuple[float, float, float]:
    """Local (forward, left, up) of the sagittal vector (vf, 0, vz) turned by ``angle`` about
    the forward axis, so that down moves out to the side (``out`` = +1 left, -1 right)."""
    c, s = math.cos(angle), math.sin(angle)
    return vf, out * -vz * s, vz * c


def body_joints(floor_xy: Sequence[float], heading: float, height: float, radius: float,
                torso_height: float, phase: float = 0.0, speed: float = 0.0,
                arm_raise: Sequence[float] = (0.0, 0.0), arm_wave: Sequence[float] = (0.0, 0.0),
                wave_swing: Sequence[float] = (0.0, 0.0)) -> np.ndarray:
    """The (16, 3) psn joints (:data:`JOINT_NAMES` order) of one person.

    Walking, the legs swing about the hips and the hips drop so that the lower foot stays on
    the floor (the pelvis bobs, head and torso centre stay level: they are the ground truth).

    Parameters
    ----------
    floor_xy : (2,) floor point under the body, psn metres.
    heading : direction the person faces, radians from +x towards +y.
    height : stature; the top of the head is at this height.
    radius : half the body's width across the shoulders and arms, metres (for radii below
        about 0.05 of the height, a little more: the arms keep their thickness).
    torso_height : height of the torso centre (the ground-truth point); must lie between the
        hips and the shoulders.
    phase : gait phase, radians; the left leg is furthest forward at pi / 2.
    speed : walking speed, m/s; 0 stands with the legs together and the arms down. The swing
        grows with it up to :data:`FULL_SWING_SPEED`.
    arm_raise : (left, right) in [0, 1]: 0 down, 1 straight up above the head (raised
        sideways, through the horizontal at 0.5).
    arm_wave : (left, right) in [0, 1]: how far each arm is in the waving pose: the upper arm
        out sideways a little below the horizontal (:data:`WAVE_UPPER_LIFT`), the forearm
        pointing up, so the hand is above the shoulder but below the top of the head.
    wave_swing : (left, right) angle of the waving forearm from vertical, radians, in the
        body's frontal plane (+: towards the body); the caller swings it in time.
    """
    h, radius = float(height), float(radius)
    if not (h > 0.0 and radius > 0.0):
        raise ValueError(f"body: need height > 0 and radius > 0, got height {height}, "
                         f"radius {radius}")
    # The arms hang outside the shoulder joints; for a body too slim for its arms (radius
    # below twice their thickness) the shoulders keep half the radius.
    shoulder_half = max(radius - UPPER_ARM_RADIUS * h, 0.5 * radius)
    if not HIP_Z * h < torso_height < SHOULDER_Z * h:
        raise ValueError(f"body: torso_height must lie between the hips ({HIP_Z * h:.3f}) "
                         f"and the shoulders ({SHOULDER_Z * h:.3f}), got {torso_height}")
    gait = min(max(float(speed), 0.0) / FULL_SWING_SPEED, 1.0)
    swing, cycle = math.sin(phase), math.cos(phase)
    # Joints in the body's local frame (forward, left, up), metres, then turned into psn.
    local = {"head": (0.0, 0.0, h), "neck": (0.0, 0.0, SHOULDER_Z * h),
             "torso": (0.0, 0.0, float(torso_height))}
    legs = {}
    for side, out in (("left", 1.0), ("right", -1.0)):
        # Legs swing about the hip, opposite each other; the leg swinging forward bends.
        theta = out * gait * LEG_SWING * swing
        bend = gait * KNEE_FLEX * max(0.0, out * cycle)
        knee = (THIGH * h * math.sin(theta), -THIGH * h * math.cos(theta))
        foot = (knee[0] + SHIN * h * math.sin(theta - bend),
                knee[1] - SHIN * h * math.cos(theta - bend))
        legs[side] = (out * HIP_HALF_SPACING * h, knee, foot)
    # Hips as low as keeps both feet on or above the floor.
    hip_z = -min(legs["left"][2][1], legs["right"][2][1])
    local["pelvis"] = (0.0, 0.0, hip_z)
    for side, (y, knee, foot) in legs.items():
        local[f"{side}_hip"] = (0.0, y, hip_z)
        local[f"{side}_knee"] = (knee[0], y, hip_z + knee[1])
        local[f"{side}_foot"] = (foot[0], y, hip_z + foot[1])
    raises = np.clip(np.asarray(arm_raise, dtype=float).reshape(2), 0.0, 1.0)
    waves = np.clip(np.asarray(arm_wave, dtype=float).reshape(2), 0.0, 1.0)
    swings = np.asarray(wave_swing, dtype=float).reshape(2)
    for side, out, lift, wave, wave_angle in (("left", 1.0, raises[0], waves[0], swings[0]),
                                              ("right", -1.0, raises[1], waves[1], swings[1])):
        # Arms counter-swing; a raised arm goes up sideways, straight, and stops swinging.
        # A waving arm goes up sideways too, its forearm turning towards vertical.
        held = max(lift, wave)
        alpha = -out * gait * LEG_SWING * ARM_SWING_PER_LEG * swing * (1.0 - held)
        elbow_bend = (gait * ELBOW_FLEX + max(alpha, 0.0)) * (1.0 - held)
        angle = math.pi * max(lift, WAVE_UPPER_LIFT * wave)
        fore_angle = angle + wave * (math.pi + wave_angle - angle)
        upper = _lift(math.sin(alpha), -math.cos(alpha), out, angle)
        lower = _lift(math.sin(alpha + elbow_bend), -math.cos(alpha + elbow_bend), out,
                      fore_angle)
        shoulder = (0.0, out * shoulder_half, SHOULDER_Z * h)
        elbow = tuple(a + UPPER_ARM * h * b for a, b in zip(shoulder, upper))
        hand = tuple(a + FOREARM_HAND * h * b for a, b in zip(elbow, lower))
        local[f"{side}_shoulder"], local[f"{side}_elbow"], local[f"{side}_hand"] = (
            shoulder, elbow, hand)
    c, s = math.cos(heading), math.sin(heading)
    frame = np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])   # rows: forward, left, up
    joints = np.array([local[name] for name in JOINT_NAMES]) @ frame
    joints[:, 0] += floor_xy[0]
    joints[:, 1] += floor_xy[1]
    return joints


@dataclass(frozen=True, eq=False)
class BodyPose:
    """One person's joints and body-part ellipsoids, psn metres.

    Build it with :meth:`from_joints` (or :func:`body_pose`): every other field follows from
    the joints. Part ``k`` is the ellipsoid ``{p : |diag(1/radii[k]) axes[k].T (p -
    centres[k])| <= 1}``: ``axes[k]`` has the part's unit axes as columns (along the segment,
    across it sideways, front-back) and ``radii[k]`` the semi-axes along them.

    Attributes
    ----------
    joints : (16, 3) in :data:`JOINT_NAMES` order.
    centres : (P, 3) part centres, :data:`PART_NAMES` order.
    axes : (P, 3, 3) part axes (columns).
    radii : (P, 3) semi-axes.
    height : stature: head top above the lower foot.
    radius : half the width across shoulders and arms.
    """

    joints: np.ndarray
    centres: np.ndarray
    axes: np.ndarray
    radii: np.ndarray
    height: float
    radius: float

    @property
    def torso_depth(self) -> float:
        """Front-back half depth of the torso ellipsoid, metres."""
        return float(self.radii[PART_NAMES.index("torso"), 2])

    def joint(self, name: str) -> np.ndarray:
        """(3,) psn point of the joint called ``name``."""
        return self.joints[JOINT[name]]

    @classmethod
    def from_joints(cls, joints: np.ndarray) -> "BodyPose":
        """The body of a (16, 3) joint array in :data:`JOINT_NAMES` order.

        Sizes come from the joints: the stature is the head above the lower foot, the body
        radius follows from the shoulder spacing; ValueError if the joints cannot be a body.
        """
        j = np.array(joints, dtype=float)
        if j.shape != (len(JOINT_NAMES), 3):
            raise ValueError(f"body: need ({len(JOINT_NAMES)}, 3) finite joints in the order "
                             f"{list(JOINT_NAMES)}, got shape {j.shape}")
        bodies, problems = _build(j[None])
        if problems[0]:
            raise ValueError(f"body: {problems[0]}")
        return bodies[0]

    @classmethod
    def many(cls, joints: np.ndarray, names: Sequence[str] | None = None) -> list["BodyPose"]:
        """The bodies of (n, 16, 3) joints, as :meth:`from_joints` each but in one go (a
        frame of people costs about one body); ValueError naming the first bad one (by its
        ``names`` entry, else its index)."""
        j = np.array(joints, dtype=float).reshape(-1, len(JOINT_NAMES), 3)
        bodies, problems = _build(j)
        for i, problem in enumerate(problems):
            if problem:
                who = f"body {i}" if names is None else f"person {names[i]!r}"
                raise ValueError(f"{who}: {problem}")
        return bodies


def _problems(j: np.ndarray, sizes: tuple[np.ndarray, ...]) -> list[str]:
    """Per body of (n, 16, 3) joints, why it cannot be a body ('' if it can), given their
    :func:`_sizes`."""
    problems = []
    height, shoulder_half, hips_apart, length = sizes[:4]
    for i, joints in enumerate(j):
        if not np.all(np.isfinite(joints)):
            problems.append(f"need ({len(JOINT_NAMES)}, 3) finite joints, got "
                            f"{joints.tolist()}")
        elif not (height[i] > 0.0 and shoulder_half[i] > 0.0 and hips_apart[i]):
            problems.append(f"joints give height {height[i]:.3f} m and shoulder spacing "
                            f"{2 * shoulder_half[i]:.3f} m; need both > 0 and the hips apart")
        elif np.any(length[i] < 1e-9):
            problems.append(f"the joints of the {PART_NAMES[int(np.argmin(length[i]))]} "
                            f"coincide")
        else:
            problems.append("")
    return problems


def _sizes(j: np.ndarray) -> tuple[np.ndarray, ...]:
    """Stature, half shoulder spacing, whether the hips are apart, part lengths, segments,
    part start points and the shoulder vector of (n, 16, 3) joints."""
    # Walking, the hips drop so that the lower foot stays on the floor: the stature is the
    # head above that foot (exact for every pose body_joints makes).
    height = j[:, _HEAD, 2] - np.minimum(j[:, _FEET[0], 2], j[:, _FEET[1], 2])
    across = j[:, _SHOULDERS[0]] - j[:, _SHOULDERS[1]]
    shoulder_half = 0.5 * np.sqrt(np.einsum("ni,ni->n", across, across))
    hips_across = j[:, _HIPS[0]] - j[:, _HIPS[1]]
    hips_apart = np.einsum("ni,ni->n", hips_across, hips_across) > 0.0
    chin = j[:, _NECK] + (CHIN_Z - SHOULDER_Z) / (1.0 - SHOULDER_Z) * (j[:, _HEAD] - j[:, _NECK])
    points = np.concatenate([j, chin[:, None]], axis=1)
    start = points[:, _PART_START]
    seg = points[:, _PART_END] - start
    length = np.sqrt(np.einsum("npi,npi->np", seg, seg))
    return height, shoulder_half, hips_apart, length, seg, start, across, hips_across


def _build(j: np.ndarray) -> tuple[list[BodyPose | None], list[str]]:
    """The bodies of (n, 16, 3) joints, and per body what is wrong with it ('' if nothing;
    such a body is None)."""
    n = len(j)
    with np.errstate(invalid="ignore", over="ignore"):
        sizes = _sizes(j)
    problems = _problems(j, sizes)
    good = np.array([not p for p in problems], dtype=bool)
    if not good.all():
        # The bad bodies are dropped; a standing body in their place keeps the sums finite.
        j = j.copy()
        j[~good] = _STANDING
        sizes = _sizes(j)
    height, shoulder_half, _, length, seg, start, across, hips_across = sizes
    radius = shoulder_half + UPPER_ARM_RADIUS * height
    torso_depth = TORSO_DEPTH_PER_RADIUS * radius
    # The body's own frame: left along the shoulders (level), forward = left x up.
    left = across.copy()
    left[:, 2] = 0.0
    flat = np.einsum("ni,ni->n", left, left) < 1e-18
    left[flat] = hips_across[flat] * (1.0, 1.0, 0.0)
    left /= np.sqrt(np.einsum("ni,ni->n", left, left))[:, None]
    forward = np.stack([left[:, 1], -left[:, 0], np.zeros(n)], axis=1)
    along = seg / length[:, :, None]
    reach_start, reach_end = _REACH_START * height[:, None], _REACH_END * height[:, None]
    centres = start + along * (0.5 * (length + reach_end - reach_start))[:, :, None]
    widths, depths = _WIDTH * height[:, None], _DEPTH * height[:, None]
    widths[:, _TORSO_PART] = shoulder_half
    depths[:, _TORSO_PART] = torso_depth
    depths[:, _GIRDLE_PART] = GIRDLE_DEPTH * torso_depth
    depths[:, _PELVIS_PART] = PELVIS_DEPTH * torso_depth
    # Second axis: the body's left (up for the parts across it) made perpendicular to the
    # segment; where the segment runs along it (an arm raised sideways), forward instead.
    ref = np.repeat(left[:, None], len(PART_NAMES), axis=1)
    ref[:, _ACROSS_UP] = (0.0, 0.0, 1.0)
    side = ref - np.einsum("npi,npi->np", ref, along)[:, :, None] * along
    norm = np.sqrt(np.einsum("npi,npi->np", side, side))
    weak = norm < 0.3
    if weak.any():
        fwd = np.repeat(forward[:, None], len(PART_NAMES), axis=1)[weak]
        side[weak] = fwd - np.einsum("ki,ki->k", fwd, along[weak])[:, None] * along[weak]
        norm = np.sqrt(np.einsum("npi,npi->np", side, side))
    side /= norm[:, :, None]
    axes = np.empty((n, len(PART_NAMES), 3, 3))
    axes[..., 0] = along
    axes[..., 1] = side
    axes[..., 0, 2] = along[..., 1] * side[..., 2] - along[..., 2] * side[..., 1]
    axes[..., 1, 2] = along[..., 2] * side[..., 0] - along[..., 0] * side[..., 2]
    axes[..., 2, 2] = along[..., 0] * side[..., 1] - along[..., 1] * side[..., 0]
    radii = np.stack([0.5 * (length + reach_start + reach_end), widths, depths], axis=-1)
    bodies = [BodyPose(j[i], centres[i], axes[i], radii[i], float(height[i]), float(radius[i]))
              if good[i] else None for i in range(n)]
    return bodies, problems


def _part_table() -> dict[str, np.ndarray]:
    """Per part: start and end point (joint index; 16 = the chin), how far it reaches past
    them, half width and half depth (fractions of the stature; the torso's, girdle's and
    pelvis's depths and the torso's width are set from the body radius), and whether its
    width axis is vertical (parts lying across the body)."""
    chin = len(JOINT_NAMES)
    limb = LIMB_OVERLAP
    rows = {
        "head": ("chin", "head", 0.0, 0.0, HEAD_HALF_WIDTH, HEAD_HALF_DEPTH, False),
        "neck": ("neck", "chin", 0.0, 0.0, NECK_RADIUS, NECK_RADIUS, False),
        "torso": ("pelvis", "neck", 0.0, 0.0, 0.0, 0.0, False),
        "shoulders": ("right_shoulder", "left_shoulder", limb * UPPER_ARM_RADIUS,
                      limb * UPPER_ARM_RADIUS, GIRDLE_HALF_HEIGHT, 0.0, True),
        "pelvis": ("right_hip", "left_hip", THIGH_RADIUS, THIGH_RADIUS, PELVIS_HALF_HEIGHT,
                   0.0, True),
    }
    for side in ("left", "right"):
        rows[f"{side}_upper_arm"] = (f"{side}_shoulder", f"{side}_elbow", limb * UPPER_ARM_RADIUS,
                                     limb * UPPER_ARM_RADIUS, UPPER_ARM_RADIUS, UPPER_ARM_RADIUS,
                                     False)
        rows[f"{side}_forearm"] = (f"{side}_elbow", f"{side}_hand", limb * FOREARM_RADIUS,
                                   HALF_HAND, FOREARM_RADIUS, FOREARM_RADIUS, False)
        rows[f"{side}_thigh"] = (f"{side}_hip", f"{side}_knee", limb * THIGH_RADIUS,
                                 limb * THIGH_RADIUS, THIGH_RADIUS, THIGH_RADIUS, False)
        rows[f"{side}_shin"] = (f"{side}_knee", f"{side}_foot", limb * SHIN_RADIUS, 0.0,
                                SHIN_RADIUS, SHIN_RADIUS, False)
    index = dict(JOINT, chin=chin)
    table = [rows[name] for name in PART_NAMES]
    return {"start": np.array([index[r[0]] for r in table]),
            "end": np.array([index[r[1]] for r in table]),
            "reach_start": np.array([r[2] for r in table]),
            "reach_end": np.array([r[3] for r in table]),
            "width": np.array([r[4] for r in table]),
            "depth": np.array([r[5] for r in table]),
            "across_up": np.array([r[6] for r in table])}


_TABLE = _part_table()
_PART_START, _PART_END = _TABLE["start"], _TABLE["end"]
_REACH_START, _REACH_END = _TABLE["reach_start"], _TABLE["reach_end"]
_WIDTH, _DEPTH, _ACROSS_UP = _TABLE["width"], _TABLE["depth"], _TABLE["across_up"]
_TORSO_PART, _GIRDLE_PART, _PELVIS_PART = (PART_NAMES.index(n)
                                           for n in ("torso", "shoulders", "pelvis"))
_HEAD, _NECK = JOINT["head"], JOINT["neck"]
_SHOULDERS = (JOINT["left_shoulder"], JOINT["right_shoulder"])
_HIPS = (JOINT["left_hip"], JOINT["right_hip"])
_FEET = (JOINT["left_foot"], JOINT["right_foot"])
#: A standing body's joints (stand-in for a bad one while the others are computed).
_STANDING = body_joints((0.0, 0.0), 0.0, 1.75, 0.22, 1.0)


def body_pose(floor_xy: Sequence[float], heading: float, height: float, radius: float,
              torso_height: float, phase: float = 0.0, speed: float = 0.0,
              arm_raise: Sequence[float] = (0.0, 0.0), arm_wave: Sequence[float] = (0.0, 0.0),
              wave_swing: Sequence[float] = (0.0, 0.0)) -> BodyPose:
    """:func:`body_joints` made into a :class:`BodyPose` (same parameters)."""
    return BodyPose.from_joints(body_joints(floor_xy, heading, height, radius, torso_height,
                                            phase, speed, arm_raise, arm_wave, wave_swing))

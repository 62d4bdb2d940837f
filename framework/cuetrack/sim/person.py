"""A person built from primitives around a head-centre pose: head, neck, torso, arms, legs.

Proportions are an adult's, measured from the head centre down (metres). The trajectory moves the
head; the body hangs below it, the legs bend (two-link inverse kinematics) when the head is lower
than a standing person's, and arms and legs swing with the gait phase.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cuetrack.sim import materials as mat
from cuetrack.sim.config import parse_colour
from cuetrack.sim.labels import Part, person_label
from cuetrack.sim.primitives import Primitive, frame_axes, segment_capsule
from cuetrack.sim.schema import PersonConfig
from cuetrack.sim.textures import ValueNoise

UP = np.array([0.0, -1.0, 0.0])  # scene frame: y points down

# Head ellipsoid semi-axes as multiples of the ground-truth radius (width, height, depth).
HEAD_SHAPE = (0.95, 1.15, 1.0)
NECK_TOP, NECK_BOTTOM, NECK_RADIUS = 0.06, 0.2, 0.06
SHOULDER_DROP, SHOULDER_HALF = 0.245, 0.17
TORSO_TOP, TORSO_BOTTOM = 0.255, 0.66  # capsule segment; the rounded ends add TORSO_CAP
TORSO_WIDTH, TORSO_DEPTH, TORSO_CAP = 0.19, 0.115, 0.075
HIP_DROP, HIP_HALF = 0.76, 0.095
UPPER_ARM, FOREARM, ARM_RADIUS, FOREARM_RADIUS, HAND_RADIUS = 0.29, 0.25, 0.045, 0.037, 0.048
THIGH, SHIN, THIGH_RADIUS, SHIN_RADIUS = 0.44, 0.44, 0.075, 0.055
ANKLE_HEIGHT = 0.06
SLEEVE = 0.45  # fraction of the upper arm covered by the sleeve
PHOTO_SKIN = "#d2a68e"  # skin colour of the face photograph (and the default PersonConfig.skin)


@dataclass
class PersonLook:
    """The materials of one person, built once per scene."""

    head: mat.Head
    skin: object
    shirt: object
    sleeve: mat.Split
    trousers: object
    shoes: object
    index: int

    def label(self, part: Part) -> int:
        return person_label(self.index, part)


def make_look(person: PersonConfig, index: int, noise: ValueNoise, where: str) -> PersonLook:
    """Materials of person ``index`` (0 = tracked) from its config."""
    skin_c = np.array(parse_colour(person.skin, f"{where}.skin"))
    hair_c = np.array(parse_colour(person.hair, f"{where}.hair"))
    c1 = np.array(parse_colour(person.shirt.colour, f"{where}.shirt.colour"))
    c2 = np.array(parse_colour(person.shirt.colour2, f"{where}.shirt.colour2"))
    trousers_c = np.array(parse_colour(person.trousers, f"{where}.trousers"))
    pattern = person.shirt.pattern
    if pattern == "stripes":
        shirt: object = mat.Striped(c1, c2, person.shirt.period, noise)
    elif pattern == "checks":
        shirt = mat.Checked(c1, c2, person.shirt.period, noise)
    elif pattern == "noise":
        shirt = mat.Mottled(c1, c2, noise, scale=1.0 / person.shirt.period)
    else:
        shirt = mat.Plain(c1, noise, variation=0.1, scale=30)
    skin = mat.Plain(skin_c, noise, variation=0.05, scale=15)
    # A chosen face photo (the families') has its skin recoloured to this person's skin, eyes
    # and teeth kept. The default photo of the shipped scenarios is multiplied by the colour
    # ratio as it always was (identity for the default skin), so that they render unchanged.
    tint, skin_target = None, None
    if person.face_image is None:
        tint = skin_c / np.array(parse_colour(PHOTO_SKIN, "photo skin"))
        tint = None if np.allclose(tint, 1.0, atol=0.02) else tint
    else:
        skin_target = (float(skin_c[0]), float(skin_c[1]), float(skin_c[2]))
    look = PersonLook(
        head=mat.Head(
            mat.Hair(hair_c, noise),
            person_label(index, Part.FACE),
            person_label(index, Part.HAIR),
            show_face=person.face,
            tint=tint,
            face_name=person.face_image,
            blend=person.face_image is not None,
            skin=skin_target,
        ),
        skin=skin,
        shirt=shirt,
        sleeve=mat.Split(
            shirt,
            skin,
            -1.0 + 2.0 * SLEEVE,
            person_label(index, Part.SHIRT),
            person_label(index, Part.SKIN),
        ),
        trousers=mat.Mottled(trousers_c, trousers_c * 0.75, noise, scale=12),
        shoes=mat.Plain(np.array([0.08, 0.08, 0.09]), noise, variation=0.1),
        index=index,
    )
    return look


def body_axes(yaw: float) -> tuple[np.ndarray, np.ndarray]:
    """``right`` (the person's left, the image's right at yaw 0) and ``facing`` unit vectors."""
    right = np.array([np.cos(yaw), 0.0, np.sin(yaw)])
    facing = np.array([np.sin(yaw), 0.0, -np.cos(yaw)])
    return right, facing


def head_centre_scene(pose: np.ndarray) -> np.ndarray:
    """Scene-frame head centre ``(3,)`` of a pose row (room x, height, z, ...)."""
    return np.array([pose[0], -pose[1], pose[2]], dtype=np.float64)


def _swing(direction: np.ndarray, facing: np.ndarray, angle: float) -> np.ndarray:
    """Rotate the downward ``direction`` towards ``facing`` by ``angle`` (sagittal plane)."""
    return direction * np.cos(angle) + facing * np.sin(angle)


def build_person(
    person: PersonConfig, look: PersonLook, pose: np.ndarray, gait: tuple[float, float]
) -> list[Primitive]:
    """Primitives of one person at ``pose`` (a :data:`~cuetrack.sim.trajectory.POSE_FIELDS` row).

    Parameters
    ----------
    person : PersonConfig
    look : PersonLook
    pose : (6,) float64
        Room x, head height, z, yaw, head yaw, head pitch (radians).
    gait : (phase, amplitude)
        Gait phase (radians) and swing amplitude factor in [0, 1].
    """
    head = head_centre_scene(pose)
    yaw, head_yaw, head_pitch = float(pose[3]), float(pose[4]), float(pose[5])
    right, facing = body_axes(yaw)
    down = -UP
    r = person.head_radius
    shape = HEAD_SHAPE if person.head_shape is None else tuple(person.head_shape)
    phase, amplitude = gait
    swing = np.deg2rad(person.arm_swing) * amplitude * np.sin(phase)
    prims: list[Primitive] = []

    # Head: body yaw plus head yaw about the vertical, then the nod about the head's own x axis.
    h_right, h_facing = body_axes(yaw + head_yaw)
    h_up = UP * np.cos(head_pitch) + h_facing * np.sin(head_pitch)
    prims.append(
        Primitive(
            "ellipsoid",
            head,
            frame_axes(h_right, h_up),
            r * np.array(shape),
            look.head,
            look.label(Part.HAIR),
        )
    )
    # Neck, slightly behind the face.
    neck_top = head + down * NECK_TOP - facing * 0.02
    neck_bottom = head + down * NECK_BOTTOM - facing * 0.01
    prims.append(
        segment_capsule(neck_bottom, neck_top, NECK_RADIUS, look.skin, look.label(Part.SKIN), right)
    )
    # Torso: a flattened capsule (shoulders are its rounded top).
    prims.append(
        segment_capsule(
            head + down * TORSO_BOTTOM,
            head + down * TORSO_TOP,
            TORSO_WIDTH,
            look.shirt,
            look.label(Part.SHIRT),
            right,
            depth_radius=TORSO_DEPTH,
            cap_radius=TORSO_CAP,
        )
    )
    # Arms: upper arm (short sleeve, then skin), forearm bent a little forward, hand.
    for side in (-1.0, 1.0):
        shoulder = head + down * SHOULDER_DROP + right * side * SHOULDER_HALF
        angle = side * swing  # arms swing opposite to each other
        out = right * side * 0.12  # hang slightly away from the body
        upper_dir = _swing(down, facing, angle) + out
        upper_dir /= np.linalg.norm(upper_dir)
        elbow = shoulder + upper_dir * UPPER_ARM
        fore_dir = _swing(down, facing, angle + np.deg2rad(20)) + out * 0.5
        fore_dir /= np.linalg.norm(fore_dir)
        wrist = elbow + fore_dir * FOREARM
        prims.append(
            segment_capsule(shoulder, elbow, ARM_RADIUS, look.sleeve, look.label(Part.SHIRT), right)
        )
        prims.append(
            segment_capsule(elbow, wrist, FOREARM_RADIUS, look.skin, look.label(Part.SKIN), right)
        )
        prims.append(
            Primitive(
                "ellipsoid",
                wrist + fore_dir * 0.05,
                frame_axes(right, UP),
                np.array([HAND_RADIUS * 0.6, HAND_RADIUS * 1.3, HAND_RADIUS]),
                look.skin,
                look.label(Part.SKIN),
            )
        )
    # Legs: hips to ankles; knees bend forward when the hips are lower than the legs are long.
    hip_height = float(pose[1]) - HIP_DROP
    leg = THIGH + SHIN
    for side in (-1.0, 1.0):
        hip = head + down * HIP_DROP + right * side * HIP_HALF
        angle = -side * swing * 0.8
        direction = _swing(down, facing, angle)
        reach = max(0.05, (hip_height - ANKLE_HEIGHT) / max(np.cos(angle), 0.5))
        if reach >= leg:  # straight (stretched to reach the floor when the head is high)
            knee = hip + direction * reach / 2
            ankle = hip + direction * reach
        else:
            ankle = hip + direction * reach
            forward = _swing(facing, UP, angle)  # perpendicular to the leg, pointing forward
            bend = np.sqrt(max(0.0, (leg / 2) ** 2 - (reach / 2) ** 2))
            knee = hip + direction * reach / 2 + forward * bend
        prims.append(
            segment_capsule(
                hip, knee, THIGH_RADIUS, look.trousers, look.label(Part.TROUSERS), right
            )
        )
        prims.append(
            segment_capsule(
                knee, ankle, SHIN_RADIUS, look.trousers, look.label(Part.TROUSERS), right
            )
        )
        foot_centre = ankle + facing * 0.06 + down * (ANKLE_HEIGHT * 0.4)
        prims.append(
            Primitive(
                "ellipsoid",
                foot_centre,
                frame_axes(right, UP),
                np.array([0.05, 0.04, 0.125]),
                look.shoes,
                look.label(Part.SHOES),
            )
        )
    return prims

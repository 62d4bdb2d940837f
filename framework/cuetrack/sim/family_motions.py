"""The families' motions: a trajectory under construction (:class:`Motion`) and one build
function per family, which also adds the family's special objects and people."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from cuetrack.sim.family_draws import Rig, colour_cast, draw_person, stand
from cuetrack.sim.family_ranges import (
    SKIN_TONES,
    Interval,
    Ranges,
    face_names,
    hex_colour,
    integer,
    random_colour,
    rgb,
    rounded,
    uniform,
)
from cuetrack.sim.schema import (
    Keyframe,
    LightingConfig,
    LightKey,
    ObjectConfig,
    PersonConfig,
    RoomConfig,
    SimulateConfig,
)


@dataclass
class Motion:
    """A trajectory under construction: keyframes of the tracked head."""

    rng: np.random.Generator
    ranges: Ranges
    rig: Rig
    height: float
    keys: list[Keyframe] = dataclasses.field(default_factory=list)

    @property
    def t(self) -> float:
        return self.keys[-1].t if self.keys else 0.0

    def start(self, still: float, distance: Interval | None = None) -> None:
        x, z = self.rig.sample_point(self.rng, self.height, distance or (2.0, 3.2))
        self.keys = [Keyframe(0.0, rounded(x, 3), rounded(self.height, 3), rounded(z, 3))]
        self.hold(still)

    def hold(self, seconds: float, **pose: float) -> None:
        last = self.keys[-1]
        self.keys.append(dataclasses.replace(last, t=rounded(last.t + seconds, 3), **pose))

    def move_to(
        self,
        x: float,
        z: float,
        speed: float,
        height: float | None = None,
        yaw: float | None = None,
        head_yaw: float = 0.0,
        head_pitch: float = 0.0,
    ) -> None:
        last = self.keys[-1]
        h = self.height if height is None else height
        dist = math.hypot(x - last.x, z - last.z) + abs(h - last.y)
        dt = max(dist / max(speed, 1e-3), 0.25)
        if yaw is None:
            # Turned partly towards the walking direction (0 faces the cameras).
            sideways = math.degrees(math.atan2(x - last.x, max(abs(z - last.z), 0.3)))
            yaw = float(np.clip(0.5 * sideways, *self.ranges.body_turn))
        self.keys.append(
            Keyframe(
                t=rounded(last.t + dt, 3),
                x=rounded(x, 3),
                y=rounded(h, 3),
                z=rounded(z, 3),
                yaw=rounded(yaw, 2),
                head_yaw=rounded(head_yaw, 2),
                head_pitch=rounded(head_pitch, 2),
            )
        )

    def wander(self, until: float, speed: Interval, distance: Interval | None = None) -> None:
        """Walk between random visible points until time ``until``."""
        rng, ranges = self.rng, self.ranges
        while self.t < until:
            x, z = self.rig.sample_point(rng, self.height, distance or ranges.distance)
            self.move_to(
                x,
                z,
                uniform(rng, speed),
                head_yaw=uniform(rng, ranges.head_turn),
                head_pitch=uniform(rng, ranges.head_nod),
            )
            if rng.random() < 0.3:
                self.hold(uniform(rng, (0.3, 1.0)))


def build_walk(ctx: FamilyContext) -> None:
    m = ctx.motion
    m.start(ctx.still)
    m.wander(ctx.duration, ctx.ranges.walk_speed)


def build_occlusion(ctx: FamilyContext) -> None:
    """A panel (or a pillar the person passes behind) hides the head in both views."""
    rng = ctx.rng
    m = ctx.motion
    m.start(ctx.still, (2.6, 3.6))
    m.wander(ctx.duration, (0.2, 0.6), (2.6, 3.8))
    # The panel crosses between the cameras and the person, centred on the person's path.
    t_pass = uniform(rng, (0.35, 0.65)) * ctx.duration
    head = ctx.head_at(t_pass)
    z = uniform(rng, (1.0, 1.8))
    x_mid = 0.5 * ctx.cfg.camera.baseline
    # Panel centre on the line of sight from the rig's middle to the head at t_pass.
    x_pass = x_mid + (head[0] - x_mid) * z / head[2]
    width = uniform(rng, (0.7, 1.4))
    speed = uniform(rng, (0.4, 1.2))
    direction = 1.0 if rng.random() < 0.5 else -1.0
    travel = 2.5
    t0, t1 = t_pass - travel / speed, t_pass + travel / speed
    texture = str(rng.choice(["noise", "plain", "wood", "stripes"]))
    ctx.objects.append(
        ObjectConfig(
            shape="box",
            size=[rounded(width, 3), rounded(max(2.2, head[1] + 0.5), 3), 0.06],
            texture=texture,
            colour=random_colour(rng, (0.05, 0.6), (0.2, 0.7)),
            colour2=random_colour(rng, (0.05, 0.6), (0.1, 0.5)),
            period=rounded(uniform(rng, (0.1, 0.3)), 3),
            keyframes=[
                Keyframe(
                    t=rounded(t0, 3),
                    x=rounded(x_pass - direction * travel, 3),
                    y=1.1,
                    z=rounded(z, 3),
                ),
                Keyframe(
                    t=rounded(t1, 3),
                    x=rounded(x_pass + direction * travel, 3),
                    y=1.1,
                    z=rounded(z, 3),
                ),
            ],
        )
    )


def build_turn_away(ctx: FamilyContext) -> None:
    """The person turns their back for 1-4 s, once or twice."""
    rng = ctx.rng
    m = ctx.motion
    m.start(ctx.still)
    for _ in range(integer(rng, (1, 2))):
        if m.t > ctx.duration - 1.5:
            break
        m.wander(m.t + uniform(rng, (0.5, 1.5)), ctx.ranges.walk_speed)
        back = uniform(rng, (150.0, 210.0)) * (1 if rng.random() < 0.5 else -1)
        m.hold(uniform(rng, (0.4, 0.9)), yaw=rounded(back, 2), head_yaw=0.0)
        x, z = m.rig.sample_point(rng, m.height, ctx.ranges.distance)
        m.move_to(x, z, uniform(rng, (0.2, 0.6)), yaw=back)
        m.hold(max(0.0, uniform(rng, (1.0, 4.0)) - 0.5), yaw=rounded(back, 2))
        m.hold(uniform(rng, (0.4, 0.9)), yaw=rounded(uniform(rng, (-20, 20)), 2))
    m.wander(ctx.duration, ctx.ranges.walk_speed)


def build_lighting(ctx: FamilyContext) -> None:
    """Strong brightness and colour changes (and flicker) while the person walks slowly."""
    rng = ctx.rng
    m = ctx.motion
    m.start(ctx.still)
    m.wander(ctx.duration, (0.2, 0.7))
    gain = ctx.lighting.keys[0].gain
    keys = [
        LightKey(0.0, gain, ctx.lighting.keys[0].cast),
        LightKey(ctx.still, gain, ctx.lighting.keys[0].cast),
    ]
    t = ctx.still
    while t < ctx.duration:
        t += uniform(rng, (1.0, 2.5))
        keys.append(
            LightKey(
                rounded(t, 3),
                rounded(uniform(rng, (0.3, 1.6)), 3),
                colour_cast(uniform(rng, (0.0, 1.0))),
            )
        )
    ctx.lighting.keys = keys
    ctx.lighting.flicker = rounded(uniform(rng, (0.02, 0.06)))


def build_distractor(ctx: FamilyContext) -> None:
    """Skin-coloured objects, face pictures and posters in view, maybe a second person."""
    rng = ctx.rng
    m = ctx.motion
    m.start(ctx.still)
    m.wander(ctx.duration, ctx.ranges.walk_speed)
    far = ctx.room.depth - ctx.room.back
    x_mid = 0.5 * ctx.cfg.camera.baseline
    faces = [f for f in face_names() if f != ctx.person.face_image]
    for _ in range(integer(rng, (1, 3))):  # face pictures: posters on the far wall or on a stand
        w = uniform(rng, (0.25, 0.6))
        face = faces[int(rng.integers(len(faces)))]
        if rng.random() < 0.5:
            x, y, z = x_mid + uniform(rng, (-1.8, 1.8)), uniform(rng, (1.2, 1.9)), far - 0.02
        else:
            x, y, z = (
                x_mid + uniform(rng, (-2.0, 2.0)),
                uniform(rng, (1.0, 1.8)),
                uniform(rng, (4.0, far - 0.5)),
            )
            ctx.objects.append(stand(x, z, y - w * 0.6))
        ctx.objects.append(
            ObjectConfig(
                shape="poster",
                size=[rounded(w, 3), rounded(w * 1.2, 3)],
                texture="face",
                face_image=face,
                keyframes=[Keyframe(x=rounded(x, 3), y=rounded(y, 3), z=rounded(z, 3))],
            )
        )
    for _ in range(integer(rng, (1, 4))):  # skin-coloured things: balls on stands, boxes, wood
        skin = rgb(SKIN_TONES[int(rng.integers(len(SKIN_TONES)))]) * uniform(rng, (0.85, 1.15))
        x = x_mid + uniform(rng, (-2.2, 2.2))
        z = uniform(rng, (3.2, far - 0.4))
        if abs(x - x_mid) < 1.0 and z < 4.2:
            z += 1.0
        if rng.random() < 0.6:
            r = uniform(rng, (0.07, 0.14))
            top = uniform(rng, (0.9, 1.7))
            ctx.objects.append(
                ObjectConfig(
                    shape="sphere",
                    size=[rounded(r, 3)],
                    texture="plain",
                    colour=hex_colour(skin),
                    keyframes=[Keyframe(x=rounded(x, 3), y=rounded(top + r, 3), z=rounded(z, 3))],
                )
            )
            ctx.objects.append(stand(x, z, top))
        else:
            w, h = uniform(rng, (0.3, 0.9)), uniform(rng, (0.3, 1.0))
            ctx.objects.append(
                ObjectConfig(
                    shape="box",
                    size=[rounded(w, 3), rounded(h, 3), 0.4],
                    texture=str(rng.choice(["plain", "wood"])),
                    colour=hex_colour(skin),
                    colour2=hex_colour(skin * 0.7),
                    keyframes=[Keyframe(x=rounded(x, 3), y=rounded(h / 2, 3), z=rounded(z, 3))],
                )
            )
    if rng.random() < 0.5:  # a second person standing further back, facing the cameras
        x = x_mid + uniform(rng, (-1.5, 1.5))
        z = uniform(rng, (4.0, max(4.1, far - 0.8)))
        ctx.people.append(
            draw_person(
                rng,
                ctx.ranges,
                [
                    Keyframe(
                        0.0,
                        rounded(x, 3),
                        rounded(uniform(rng, ctx.ranges.standing_head_height), 3),
                        rounded(z, 3),
                    )
                ],
                face=faces[int(rng.integers(len(faces)))],
            )
        )


def build_fast(ctx: FamilyContext) -> None:
    """Fast zig-zags with sudden reversals (linear interpolation), up to 2.5 m/s."""
    m = ctx.motion
    m.start(ctx.still)
    ctx.interpolation = "linear"
    while m.t < ctx.duration:
        x, z = m.rig.sample_point(ctx.rng, m.height, (1.6, 3.6))
        m.move_to(x, z, uniform(ctx.rng, (1.2, 2.5)))


def build_crouch(ctx: FamilyContext) -> None:
    """Crouching (head down by 0.45-0.7 m) and sitting down (on a stool) and standing up."""
    rng = ctx.rng
    m = ctx.motion
    m.start(ctx.still)
    sat = False
    while m.t < ctx.duration - 1.0:
        m.wander(m.t + uniform(rng, (0.5, 1.5)), (0.3, 0.8))
        last = m.keys[-1]
        low = m.height - uniform(rng, (0.45, 0.7))
        if not sat and rng.random() < 0.5:  # sit on a stool
            sat = True
            ctx.objects.append(
                ObjectConfig(
                    shape="box",
                    size=[0.4, rounded(low - 0.85, 3), 0.4],
                    texture="wood",
                    colour="#8a6240",
                    colour2="#5a3c26",
                    keyframes=[
                        Keyframe(
                            x=last.x, y=rounded((low - 0.85) / 2, 3), z=rounded(last.z + 0.25, 3)
                        )
                    ],
                )
            )
        m.move_to(
            last.x,
            last.z + 0.02,
            uniform(rng, (0.5, 1.0)),
            height=low,
            yaw=0.0,
            head_pitch=uniform(rng, (0, 15)),
        )
        m.hold(uniform(rng, (0.5, 2.5)))
        m.move_to(last.x, last.z, uniform(rng, (0.5, 1.0)), height=m.height, yaw=0.0)
    m.wander(ctx.duration, (0.3, 0.8))


def build_leave_return(ctx: FamilyContext) -> None:
    """The person walks out of both views (sideways), stays out 1-3 s, walks back in."""
    rng = ctx.rng
    m = ctx.motion
    m.start(ctx.still)
    m.wander(m.t + uniform(rng, (0.5, 1.5)), ctx.ranges.walk_speed)
    side = 1.0 if rng.random() < 0.5 else -1.0
    z = uniform(rng, (2.0, 3.2))
    x = 0.5 * ctx.cfg.camera.baseline
    while not m.rig.out_of_view(x, m.height, z) and abs(x) < 6:
        x += side * 0.2
    x += side * 0.4
    speed = uniform(rng, (0.8, 1.5))
    m.move_to(x, z, speed, yaw=90.0 * side)
    m.hold(uniform(rng, (1.0, 3.0)), yaw=-90.0 * side)
    bx, bz = m.rig.sample_point(rng, m.height, (1.8, 3.0))
    m.move_to(bx, bz, speed, yaw=-60.0 * side)
    m.hold(0.5, yaw=0.0)
    m.wander(ctx.duration, ctx.ranges.walk_speed)
    ctx.room.width = max(ctx.room.width, 2 * abs(x) + 2.0)


def build_crossing(ctx: FamilyContext) -> None:
    """A second person walks across behind the tracked one (both in view)."""
    rng = ctx.rng
    m = ctx.motion
    m.start(ctx.still, (1.8, 2.8))
    m.wander(ctx.duration, (0.2, 0.6), (1.8, 2.8))
    t_pass = uniform(rng, (0.3, 0.7)) * ctx.duration
    head = ctx.head_at(t_pass)
    z = head[2] + uniform(rng, (0.6, 1.8))
    speed = uniform(rng, (0.8, 1.6))
    direction = 1.0 if rng.random() < 0.5 else -1.0
    travel = 3.0
    x_pass = 0.5 * ctx.cfg.camera.baseline + (head[0] - 0.5 * ctx.cfg.camera.baseline) * z / head[2]
    faces = [f for f in face_names() if f != ctx.person.face_image]
    ctx.people.append(
        draw_person(
            rng,
            ctx.ranges,
            [
                Keyframe(
                    t=rounded(t_pass - travel / speed, 3),
                    x=rounded(x_pass - direction * travel, 3),
                    y=rounded(uniform(rng, ctx.ranges.standing_head_height), 3),
                    z=rounded(z, 3),
                    yaw=90.0 * direction,
                    head_yaw=-30.0 * direction,
                ),
                Keyframe(
                    t=rounded(t_pass + travel / speed, 3),
                    x=rounded(x_pass + direction * travel, 3),
                    y=rounded(uniform(rng, ctx.ranges.standing_head_height), 3),
                    z=rounded(z, 3),
                    yaw=90.0 * direction,
                    head_yaw=-30.0 * direction,
                ),
            ],
            face=faces[int(rng.integers(len(faces)))],
        )
    )
    ctx.room.width = max(ctx.room.width, 2 * travel + 2.0)


@dataclass
class FamilyContext:
    """Everything a family function may read and change while a scene is drawn."""

    rng: np.random.Generator
    ranges: Ranges
    cfg: SimulateConfig
    motion: Motion
    duration: float
    still: float
    room: RoomConfig
    lighting: LightingConfig
    person: PersonConfig
    objects: list[ObjectConfig] = dataclasses.field(default_factory=list)
    people: list[PersonConfig] = dataclasses.field(default_factory=list)
    interpolation: str = "pchip"

    def head_at(self, t: float) -> tuple[float, float, float]:
        """Room ``(x, height, z)`` of the tracked head at ``t`` (from the keyframes so far)."""
        from cuetrack.sim.trajectory import Trajectory

        pose = Trajectory(self.motion.keys, self.interpolation).at(t)
        return float(pose[0]), float(pose[1]), float(pose[2])

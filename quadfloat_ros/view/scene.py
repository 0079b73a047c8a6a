# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The 3D scene of the live view, as plain data: what is drawn, where, in which frame.

:meth:`Scene.entities` turns a :class:`SceneState` into :class:`Entity` objects (water and
wall or pipe, hull, thrust arrows, LiDAR beams, setpoint, the water current's arrow and
the moving surface at the hull; with a mission, the whole pipe with its walls at the
waterline, end and junction faces, the stations and the vehicle's track; docs/view.md,
What is served),
which :mod:`~quadfloat_ros.view.channels` sends to Foxglove and
:mod:`~quadfloat_ros.view.render` draws, so the two cannot differ.  Imports neither
rclpy nor foxglove.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Sequence
import dataclasses
from dataclasses import dataclass
import math

from quadfloat_ros.mission.file import Mission
from quadfloat_ros.model.environment import Environment
from quadfloat_ros.model.frames import (
    BASE_LINK,
    LIDAR_FRONT,
    LIDAR_LEFT,
    ODOM,
    Transform,
    frame_id,
    odom_to_base,
    odom_to_base_from_state,
    static_transforms,
)
from quadfloat_ros.model.geometry import quaternion_from_euler_flat
from quadfloat_ros.model.sensors import LidarModel
from quadfloat_ros.model.urdf import ELECTRONICS_BOX_M, PONTOON_BAR_WIDTH_M, hull_geometry
from quadfloat_ros.params import (
    Config,
    EnvironmentParams,
    ImuParams,
    LidarParams,
    VehicleParams,
    ViewParams,
)

__all__ = [
    'PIPE_DRAWN_LENGTH_M',
    'PIPE_RING_SPACING_M',
    'WALL_SEGMENTS',
    'Color',
    'Pose',
    'Primitive',
    'Entity',
    'SceneState',
    'Scene',
    'beam_ranges',
    'CURRENT_ARROW_M_PER_M_S',
    'SURFACE_EXAGGERATION',
    'STATION_ARROW_M',
    'TRACK_POINTS',
    'TRACK_STEP_M',
    'Track',
]

#: Length of pipe drawn around the vehicle (the pipe is endless), m.
PIPE_DRAWN_LENGTH_M = 4.0
#: Distance between the pipe's drawn rings, m (a mission's long pipe: at most
#: ``PIPE_MAX_RINGS`` of them, farther apart).
PIPE_RING_SPACING_M = 0.5
PIPE_MAX_RINGS = 40
#: Verticals drawn on the pool wall (and lines along the pipe).
WALL_SEGMENTS = 24
#: Length of the current's arrow per m/s of the water's speed, m (0.1 m/s: 0.2 m, the
#: hull's span).
CURRENT_ARROW_M_PER_M_S = 2.0
#: The moving surface at the hull is drawn this many times higher and steeper than it
#: is: the waves are millimetres high and at most a few hundredths steep (docs/waves.md;
#: 3 mm RMS ambient waves of 1 s: 3 mm and 0.02 RMS at the hull, 8 mm and 0.06 at most),
#: which a picture of a 1.5 m pool does not show; 5 keeps the steepest under 17 degrees.
SURFACE_EXAGGERATION = 5.0
#: Length of a station's inspection-heading arrows, m (about the hull's span).
STATION_ARROW_M = 0.2
#: A drawn track's newest points at most, and their least spacing, m: at least the
#: last 10 m of the path, however long the vehicle holds still.
TRACK_POINTS = 2000
TRACK_STEP_M = 0.005
#: The drawn surface patch's diameter per hull span (the pontoon's bar).
_SURFACE_PATCH_SPANS = 1.25
#: Points of a drawn circle.
CIRCLE_POINTS = 72
#: Thickness of the pontoon's arms and rotor discs, m (drawing only).
_DISC_M = 0.004
_ARM_WIDTH_M = 0.012
_SPHERE_M = 0.03
# +x of an arrow turned onto +z: -90 degrees about y.
_X_TO_Z = (0.0, -math.sqrt(0.5), 0.0, math.sqrt(0.5))
_IDENTITY = (0.0, 0.0, 0.0, 1.0)

Vector3 = tuple[float, float, float]
Color = tuple[float, float, float, float]  # r, g, b, a in [0, 1]

WATER: Color = (0.2, 0.5, 0.9, 0.35)
WALL: Color = (0.45, 0.45, 0.5, 1.0)
HULL: Color = (0.95, 0.6, 0.1, 1.0)
ELECTRONICS: Color = (0.1, 0.3, 0.6, 1.0)
ARM: Color = (0.25, 0.25, 0.25, 1.0)
ROTOR_CW: Color = (0.2, 0.7, 0.3, 0.8)
ROTOR_CCW: Color = (0.8, 0.2, 0.2, 0.8)
THRUST: Color = (0.9, 0.1, 0.6, 1.0)
BEAM: Color = (1.0, 0.1, 0.1, 1.0)
SETPOINT: Color = (0.1, 0.8, 0.1, 0.9)
CURRENT: Color = (0.0, 0.75, 0.85, 1.0)
SURFACE: Color = (0.1, 0.4, 0.95, 0.55)
WATERLINE: Color = (0.15, 0.15, 0.2, 1.0)
END_FACE: Color = (0.3, 0.3, 0.35, 0.9)
JUNCTION_FACE: Color = (0.55, 0.35, 0.1, 0.9)
STATION: Color = (0.0, 0.62, 0.45, 1.0)
TRACK: Color = (0.0, 0.45, 0.7, 1.0)
ESTIMATE_TRACK: Color = (0.9, 0.62, 0.0, 1.0)


@dataclass(frozen=True)
class Pose:
    """A position and orientation (unit quaternion x, y, z, w) in an entity's frame."""

    position: Vector3 = (0.0, 0.0, 0.0)
    orientation: tuple[float, float, float, float] = _IDENTITY


@dataclass(frozen=True)
class Primitive:
    """One drawn shape, as Foxglove's primitives define them.

    :ivar kind: ``cube``, ``cylinder`` (axis along the pose's z), ``sphere``, ``arrow``
        (along the pose's +x, ``size[0]`` long, ``size[1]`` shaft diameter) or
        ``line`` (a polyline through ``points``; ``size[0]`` is its width).
    :ivar pose: centre (cube, cylinder, sphere) or tail (arrow) in the entity's frame.
    :ivar size: extent along the pose's x, y, z, m.
    :ivar points: the polyline's points in the entity's frame (``line`` only).
    """

    kind: str
    pose: Pose
    size: Vector3
    color: Color
    points: tuple[Vector3, ...] = ()


@dataclass(frozen=True)
class Entity:
    """A named group of primitives in one frame (a Foxglove ``SceneEntity``)."""

    id: str
    frame_id: str
    primitives: tuple[Primitive, ...]

    def of_kind(self, kind: str) -> list[Primitive]:
        """The primitives of one kind, in drawing order."""
        return [p for p in self.primitives if p.kind == kind]


@dataclass(frozen=True)
class SceneState:
    """The newest values the scene is drawn from (None: not received yet).

    :ivar position: ``base_link`` in odom, m (``sim/ground_truth``).
    :ivar orientation: ``base_link`` in odom, quaternion x, y, z, w.
    :ivar thrusts_n: the four motor commands (``motors/thrust_cmd`` efforts), N.
    :ivar ranges_m: (front, left) ranges (``lidar/front/range``, ``lidar/left/range``).
    :ivar setpoint: (x, y, psi) of ``setpoint``.
    :ivar current_m_s: the water's (x, y) velocity in odom (``sim/current``), m/s.
    :ivar surface: the water at the hull (``sim/surface``): slope ``d eta/dx``,
        ``d eta/dy`` and elevation ``eta`` in m, odom.
    :ivar track: the recent (x, y) of ``base_link`` (the ground truth), oldest first;
        drawn with a mission only.
    :ivar estimate_track: the recent (x, y) of the mission's estimate (``mission/pose``).
    """

    position: Vector3 | None = None
    orientation: tuple[float, float, float, float] | None = None
    thrusts_n: tuple[float, ...] | None = None
    ranges_m: tuple[float | None, float | None] = (None, None)
    setpoint: tuple[float, float, float] | None = None
    current_m_s: tuple[float, float] | None = None
    surface: tuple[float, float, float] | None = None
    track: tuple[tuple[float, float], ...] = ()
    estimate_track: tuple[tuple[float, float], ...] = ()

    @classmethod
    def from_plant_state(
        cls,
        state: Sequence[float],
        thrusts_n: Sequence[float] | None = None,
        ranges_m: tuple[float | None, float | None] = (None, None),
        setpoint: tuple[float, float, float] | None = None,
    ) -> SceneState:
        """The state of a plant state vector ``[x, y, z, phi, theta, psi, ...]``."""
        tf = odom_to_base_from_state(state)
        return cls(
            tf.translation,
            tf.rotation,
            tuple(float(t) for t in thrusts_n) if thrusts_n is not None else None,
            ranges_m,
            setpoint,
        )


class Track:
    """A recent path on the water: points at least ``step_m`` apart, the newest
    ``max_points`` of them (the scene's ``track``)."""

    def __init__(self, max_points: int = TRACK_POINTS, step_m: float = TRACK_STEP_M) -> None:
        self.step_m = float(step_m)
        self._points: deque[tuple[float, float]] = deque(maxlen=max_points)

    def add(self, x_m: float, y_m: float) -> None:
        """Add a position unless it is within ``step_m`` of the last (or not finite)."""
        if not math.isfinite(x_m + y_m):
            return
        if self._points:
            last = self._points[-1]
            if math.hypot(x_m - last[0], y_m - last[1]) < self.step_m:
                return
        self._points.append((float(x_m), float(y_m)))

    def clear(self) -> None:
        """Forget the path."""
        self._points.clear()

    @property
    def points(self) -> tuple[tuple[float, float], ...]:
        """The points, oldest first."""
        return tuple(self._points)


def beam_ranges(state: Sequence[float], lidar: LidarModel) -> tuple[float, float]:
    """Noise-free (front, left) ranges of a plant state: the beams' first hits, m."""
    front, left = lidar.true_hits(state)
    return front.distance_m, left.distance_m


def _wetted_section(
    x_m: float, centre_y_m: float, axis_z_m: float, radius_m: float
) -> tuple[Vector3, ...]:
    """The pipe's wetted cross-section at ``x_m``, closed: the circle's arc under the
    water (z < 0) from one waterline wall to the other, and the surface chord back."""
    # The waterline walls are at angle +-a0 below the horizontal through the axis.
    a0 = math.asin(max(-1.0, min(1.0, axis_z_m / radius_m)))
    start, stop = math.pi + a0, 2.0 * math.pi - a0
    pts = []
    for k in range(CIRCLE_POINTS // 2 + 1):
        a = start + (stop - start) * k / (CIRCLE_POINTS // 2)
        pts.append((x_m, centre_y_m + radius_m * math.cos(a), axis_z_m + radius_m * math.sin(a)))
    return (*pts, pts[0])


def _circle(
    centre: Vector3, radius: float, axis: str = 'z', count: int = CIRCLE_POINTS
) -> tuple[Vector3, ...]:
    """A closed polyline: a circle about ``centre`` in the plane normal to ``axis``."""
    cx, cy, cz = centre
    out = []
    for k in range(count + 1):
        a = 2.0 * math.pi * k / count
        u, v = radius * math.cos(a), radius * math.sin(a)
        out.append((cx + u, cy + v, cz) if axis == 'z' else (cx, cy + u, cz + v))
    return tuple(out)


class Scene:
    """The scene of one vehicle in its pool or pipe; see the module docstring.

    :param vehicle: the ``vehicle`` section (rotor spacing, hull, thrust limit).
    :param environment: the ``environment`` section (pool or pipe).
    :param imu: the ``imu`` section (its mount, for the static transforms).
    :param lidar: the ``lidar`` section (sensor offsets).
    :param prefix: frame prefix of every frame id (``frame_prefix``, e.g. ``qf1/``).
    :param arrow_m_per_n: length of a thrust arrow per N (``view.thrust_arrow_m_per_n``).
    :param mission: a pipe mission: its pipe in place of ``environment``'s, drawn over
        its whole length with its faces, stations and the track (:meth:`with_mission`).
    :raises FrameError: a bad prefix.
    """

    def __init__(
        self,
        vehicle: VehicleParams,
        environment: EnvironmentParams,
        imu: ImuParams,
        lidar: LidarParams,
        *,
        prefix: str = '',
        arrow_m_per_n: float = ViewParams().thrust_arrow_m_per_n,
        mission: Mission | None = None,
    ) -> None:
        self._sections = (vehicle, environment, imu, lidar)
        self.mission = mission
        if mission is not None:
            environment = dataclasses.replace(environment, **mission.environment_changes())
        self.vehicle = vehicle
        self.prefix = prefix
        self.arrow_m_per_n = float(arrow_m_per_n)
        self.environment = Environment(environment)
        self.lidar = LidarModel(lidar, self.environment, seed=0)
        v = vehicle
        # The URDF's geometry (model.urdf), so the scene and robot_description agree.
        self.hull = hull_geometry(v)
        #: Motor positions (x, y) in base_link, from the allocation's roll and pitch rows.
        self.motor_xy: tuple[tuple[float, float], ...] = self.hull.motor_xy
        self.thrust_max_n = float(v.motor_thrust_max_n)
        self.deck_z_m = self.hull.deck_z_m
        self.keel_z_m = self.hull.keel_z_m
        self.rotor_radius_m = self.hull.rotor_radius_m
        self.static = static_transforms(imu, lidar, prefix)
        self.odom_frame = frame_id(ODOM, prefix)
        self.base_frame = frame_id(BASE_LINK, prefix)
        self._environment = self._environment_entity()
        self._hull = self._hull_entity()
        self._mission = self._mission_entities() if mission is not None else []

    @classmethod
    def from_config(cls, config: Config, prefix: str = '') -> Scene:
        """The scene of a loaded configuration (its ``view`` section included)."""
        return cls(
            config.vehicle,
            config.environment,
            config.imu,
            config.lidar,
            prefix=prefix,
            arrow_m_per_n=config.view.thrust_arrow_m_per_n,
        )

    def with_mission(self, mission: Mission | None) -> Scene:
        """This scene in ``mission``'s pipe (None: as configured)."""
        return Scene(
            *self._sections,
            prefix=self.prefix,
            arrow_m_per_n=self.arrow_m_per_n,
            mission=mission,
        )

    # ------------------------------------------------------------ transforms
    def transforms(self, state: SceneState) -> list[Transform]:
        """``odom -> base_link`` of the state (none before the first pose)."""
        if state.position is None or state.orientation is None:
            return []
        return [odom_to_base(state.position, state.orientation, self.prefix)]

    # ------------------------------------------------------------ entities
    def entities(self, state: SceneState) -> list[Entity]:
        """Every entity of the scene for ``state`` (the static ones included)."""
        out = [self._environment, self._hull, self.thrust_entity(state.thrusts_n)]
        out += self.beam_entities(state.ranges_m)
        if self.mission is not None:
            out += self._mission
            out.append(self.track_entity(state.track, state.estimate_track))
        if state.setpoint is not None:
            out.append(self.setpoint_entity(*state.setpoint))
        if state.position is not None:
            if state.current_m_s is not None:
                out.append(self.current_entity(state.position, state.current_m_s))
            if state.surface is not None:
                out.append(self.surface_entity(state.position, state.surface))
        return out

    def _environment_entity(self) -> Entity:
        env, p = self.environment, self.environment.params
        floor, top = env.floor_z_m, env.wall_top_z_m
        prims: list[Primitive] = []
        if env.geometry == 'pool':
            cx, cy, r = env.centre_x_m, env.centre_y_m, env.radius_m
            prims.append(
                Primitive('cylinder', Pose((cx, cy, 0.5 * floor)), (2 * r, 2 * r, -floor), WATER)
            )
            prims.append(
                Primitive('line', Pose(), (0.005, 0, 0), WALL, _circle((cx, cy, floor), r))
            )
            prims.append(Primitive('line', Pose(), (0.005, 0, 0), WALL, _circle((cx, cy, top), r)))
            for k in range(WALL_SEGMENTS):
                a = 2.0 * math.pi * k / WALL_SEGMENTS
                x, y = cx + r * math.cos(a), cy + r * math.sin(a)
                prims.append(
                    Primitive('line', Pose(), (0.003, 0, 0), WALL, ((x, y, floor), (x, y, top)))
                )
        else:
            cy, r, zc = env.centre_y_m, env.radius_m, env.axis_z_m
            # A mission's pipe from end to end; else 4 m about the start (it is endless).
            length = PIPE_DRAWN_LENGTH_M if self.mission is None else self.mission.pipe.length_m
            half = 0.5 * length
            start = p.start_x_m if self.mission is None else half
            width = 2.0 * env.water_half_width_m
            prims.append(
                Primitive('cube', Pose((start, cy, 0.5 * floor)), (length, width, -floor), WATER)
            )
            # A long mission pipe's rings farther apart: at most PIPE_MAX_RINGS a scene.
            rings = min(int(round(length / PIPE_RING_SPACING_M)), PIPE_MAX_RINGS)
            for k in range(rings + 1):
                x = start - half + k * length / rings
                prims.append(
                    Primitive('line', Pose(), (0.004, 0, 0), WALL, _circle((x, cy, zc), r, 'x'))
                )
            for k in range(WALL_SEGMENTS):
                a = 2.0 * math.pi * k / WALL_SEGMENTS
                y, z = cy + r * math.cos(a), zc + r * math.sin(a)
                prims.append(
                    Primitive(
                        'line',
                        Pose(),
                        (0.002, 0, 0),
                        WALL,
                        ((start - half, y, z), (start + half, y, z)),
                    )
                )
        return Entity('environment', self.odom_frame, tuple(prims))

    def _mission_entities(self) -> list[Entity]:
        """The mission's pipe (``pipe``: the free surface's two walls at the waterline
        from end to end, the end faces and the junction faces as the wetted section)
        and its stations (``stations``: a sphere on the centre line at each distance,
        a line across the water, an arrow per inspection heading)."""
        m, env = self.mission, self.environment
        assert m is not None
        axis, b, length = m.pipe.axis_y_m, m.half_width_m, m.pipe.length_m
        pipe: list[Primitive] = []
        for y in (axis + b, axis - b):
            wall = ((0.0, y, 0.0), (length, y, 0.0))
            pipe.append(Primitive('line', Pose(), (0.008, 0, 0), WATERLINE, wall))
        for x in m.faces_x_m:
            color = END_FACE if x in (0.0, length) else JUNCTION_FACE
            section = _wetted_section(x, axis, env.axis_z_m, env.radius_m)
            pipe.append(Primitive('line', Pose(), (0.008, 0, 0), color, section))
        stations: list[Primitive] = []
        for st in m.stations:
            x = st.distance_m
            stations.append(Primitive('sphere', Pose((x, axis, 0.0)), (_SPHERE_M,) * 3, STATION))
            across = ((x, axis - b, 0.0), (x, axis + b, 0.0))
            stations.append(Primitive('line', Pose(), (0.004, 0, 0), STATION, across))
            for heading in st.inspection_headings_rad:
                q = quaternion_from_euler_flat(0.0, 0.0, heading)
                stations.append(
                    Primitive(
                        'arrow', Pose((x, axis, 0.0), q), (STATION_ARROW_M, 0.006, 0.006), STATION
                    )
                )
        return [
            Entity('pipe', self.odom_frame, tuple(pipe)),
            Entity('stations', self.odom_frame, tuple(stations)),
        ]

    def track_entity(
        self,
        track: Sequence[tuple[float, float]],
        estimate_track: Sequence[tuple[float, float]] = (),
    ) -> Entity:
        """The vehicle's recent path on the water (the truth; the estimate dashed in
        its own colour), a line each with at least two points."""
        paths = ((track, TRACK, 0.006), (estimate_track, ESTIMATE_TRACK, 0.004))
        prims = tuple(
            Primitive('line', Pose(), (width, 0, 0), color, tuple((x, y, 0.0) for x, y in path))
            for path, color, width in paths
            if len(path) > 1
        )
        return Entity('track', self.odom_frame, prims)

    def _hull_entity(self) -> Entity:
        g = self.hull
        height = g.height_m
        # The pontoon's two bars along the diagonals, then the electronics box.
        prims = [
            Primitive(
                'cube',
                Pose(
                    (0.0, 0.0, self.keel_z_m + 0.5 * height),
                    quaternion_from_euler_flat(0.0, 0.0, yaw),
                ),
                (g.bar_length_m, PONTOON_BAR_WIDTH_M, height),
                HULL,
            )
            for yaw in (0.25 * math.pi, -0.25 * math.pi)
        ]
        box = ELECTRONICS_BOX_M
        prims.append(
            Primitive('cube', Pose((0.0, 0.0, self.deck_z_m + 0.5 * box[2])), box, ELECTRONICS)
        )
        deck = self.deck_z_m
        for i, (x, y) in enumerate(self.motor_xy):
            prims.append(
                Primitive(
                    'line', Pose(), (_ARM_WIDTH_M, 0, 0), ARM, ((0.0, 0.0, deck), (x, y, deck))
                )
            )
            d = 2.0 * self.rotor_radius_m
            color = ROTOR_CW if i in (0, 3) else ROTOR_CCW
            prims.append(Primitive('cylinder', Pose((x, y, deck)), (d, d, _DISC_M), color))
        return Entity('hull', self.base_frame, tuple(prims))

    def thrust_entity(self, thrusts_n: Sequence[float] | None) -> Entity:
        """One arrow up from each rotor, ``arrow_m_per_n`` long per N of its command.

        A command is clipped to [0, ``motor_thrust_max_n``] for drawing; no commands
        yet: no arrows.
        """
        prims = []
        for (x, y), t in zip(self.motor_xy, thrusts_n or ()):
            length = self.arrow_m_per_n * min(max(float(t), 0.0), self.thrust_max_n)
            if not length > 0.0:
                continue
            prims.append(
                Primitive(
                    'arrow',
                    Pose((x, y, self.deck_z_m), _X_TO_Z),
                    (length, 0.008, 0.008),
                    THRUST,
                )
            )
        return Entity('thrust', self.base_frame, tuple(prims))

    def beam_entities(self, ranges_m: tuple[float | None, float | None]) -> list[Entity]:
        """Each LiDAR beam along its frame's +x to its range, a sphere at the hit."""
        out = []
        for name, distance in zip((LIDAR_FRONT, LIDAR_LEFT), ranges_m):
            prims: tuple[Primitive, ...] = ()
            if distance is not None and math.isfinite(distance) and distance > 0.0:
                d = float(distance)
                prims = (
                    Primitive(
                        'line', Pose(), (0.004, 0, 0), BEAM, ((0.0, 0.0, 0.0), (d, 0.0, 0.0))
                    ),
                    Primitive('sphere', Pose((d, 0.0, 0.0)), (_SPHERE_M,) * 3, BEAM),
                )
            out.append(Entity(f'beam_{name}', frame_id(name, self.prefix), prims))
        return out

    def setpoint_entity(self, x_m: float, y_m: float, psi_rad: float) -> Entity:
        """A sphere at the setpoint on the water and an arrow along its heading."""
        q = quaternion_from_euler_flat(0.0, 0.0, psi_rad)
        return Entity(
            'setpoint',
            self.odom_frame,
            (
                Primitive('sphere', Pose((x_m, y_m, 0.0)), (_SPHERE_M,) * 3, SETPOINT),
                Primitive('arrow', Pose((x_m, y_m, 0.0), q), (0.15, 0.006, 0.006), SETPOINT),
            ),
        )

    def current_entity(self, position: Vector3, current_m_s: tuple[float, float]) -> Entity:
        """An arrow on the water from the vehicle along the current, in odom,
        :data:`CURRENT_ARROW_M_PER_M_S` long per m/s (none in still water)."""
        vx, vy = (float(v) for v in current_m_s)
        speed = math.hypot(vx, vy)
        prims: tuple[Primitive, ...] = ()
        if math.isfinite(speed) and speed > 0.0:
            q = quaternion_from_euler_flat(0.0, 0.0, math.atan2(vy, vx))
            prims = (
                Primitive(
                    'arrow',
                    Pose((position[0], position[1], 0.0), q),
                    (CURRENT_ARROW_M_PER_M_S * speed, 0.01, 0.01),
                    CURRENT,
                ),
            )
        return Entity('current', self.odom_frame, prims)

    def surface_entity(self, position: Vector3, surface: tuple[float, float, float]) -> Entity:
        """The water surface at the hull: a disc under the vehicle, raised by the
        elevation and turned to the surface normal ``(-d eta/dx, -d eta/dy, 1)``, both
        :data:`SURFACE_EXAGGERATION` times (none for a non-finite value)."""
        slope_x, slope_y, eta = (float(v) for v in surface)
        if not math.isfinite(slope_x + slope_y + eta):
            return Entity('surface', self.odom_frame, ())
        k = SURFACE_EXAGGERATION
        nx, ny = -k * slope_x, -k * slope_y
        # The shortest turn of +z onto the normal n: q ~ (z x n, 1 + n . z), |n| = 1.
        norm = math.sqrt(nx * nx + ny * ny + 1.0)
        nx, ny, nz = nx / norm, ny / norm, 1.0 / norm
        w = 1.0 + nz
        qn = math.sqrt(ny * ny + nx * nx + w * w)
        q = (-ny / qn, nx / qn, 0.0, w / qn)
        d = _SURFACE_PATCH_SPANS * self.hull.bar_length_m
        return Entity(
            'surface',
            self.odom_frame,
            (
                Primitive(
                    'cylinder',
                    Pose((position[0], position[1], k * eta), q),
                    (d, d, _DISC_M),
                    SURFACE,
                ),
            ),
        )

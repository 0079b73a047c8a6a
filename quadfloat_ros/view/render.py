# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The live view's 3D scene drawn with matplotlib: a picture of a bag at one instant.

The entities of :class:`~quadfloat_ros.view.scene.Scene` (the very ones the live view
sends) in the figure style of :mod:`~quadfloat_ros.analysis.plotting`; :func:`bag_state`
reads a recorded run at a time (a mission's bag: in its pipe, with its stations and
the track).
"""

from __future__ import annotations

from collections.abc import Sequence
import dataclasses
import itertools
import math
from pathlib import Path
from typing import Any

import numpy as np

from quadfloat_ros.analysis.plotting import Drawn, save, styled
from quadfloat_ros.mission.file import Mission
from quadfloat_ros.model.frames import Transform, compose
from quadfloat_ros.model.geometry import rotation_matrix_from_quaternion
from quadfloat_ros.view.scene import Entity, Primitive, Scene, SceneState

__all__ = ['MISSION_STRETCH', 'draw_scene', 'bag_state', 'bag_mission', 'render_bag']

_NS = 1_000_000_000
#: A mission's whole pipe is drawn with its cross-section this many times its size (a
#: 10 m pipe of 0.6 m would be a line).
MISSION_STRETCH = 5.0
# Facets of a drawn disc or cylinder.
_FACETS = 48


def _frames(scene: Scene, state: SceneState) -> dict[str, Transform]:
    """``odom -> frame`` of every frame of the tree (identity for odom)."""
    odom = scene.odom_frame
    out = {odom: Transform(odom, odom, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0))}
    for t in scene.transforms(state):
        out[t.child] = t
    base = out.get(scene.base_frame)
    if base is not None:
        for mount in scene.static:
            out[mount.child] = compose(base, mount)
    return out


def _placer(tf: Transform, pose: Any) -> Any:
    """A function mapping points of a primitive's own axes to odom."""
    r_frame = rotation_matrix_from_quaternion(tf.rotation)
    r_pose = rotation_matrix_from_quaternion(pose.orientation)
    r = r_frame @ r_pose
    t = r_frame @ np.asarray(pose.position) + np.asarray(tf.translation)
    return lambda pts: np.asarray(pts, dtype=float) @ r.T + t


def _disc(radius_x: float, radius_y: float, z: float) -> np.ndarray:
    a = np.linspace(0.0, 2.0 * math.pi, _FACETS, endpoint=False)
    return np.column_stack([radius_x * np.cos(a), radius_y * np.sin(a), np.full_like(a, z)])


Box = tuple[float, float, float, float]  # x min, x max, y min, y max of a panel


def _inside(pt: Any, box: Box) -> bool:
    return bool(box[0] <= pt[0] <= box[1] and box[2] <= pt[1] <= box[3])


def _draw(ax: Any, p: Primitive, tf: Transform, box: Box, z_top_m: float = math.inf) -> None:
    """Draw one primitive; lines are cut at the panel's box and top (matplotlib 3D clips
    nothing)."""
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection  # type: ignore[import-untyped]

    place = _placer(tf, p.pose)
    sx, sy, sz = p.size
    color = p.color
    if p.kind == 'line':
        frame_only = _placer(tf, type(p.pose)())
        corners = frame_only(p.points)
        # Densify each segment, then blank the points outside the box (NaN breaks a line).
        pts = np.concatenate(
            [np.linspace(a, b, 40) for a, b in itertools.pairwise(corners)] or [corners]
        )
        outside = ~np.array([_inside(q, box) and q[2] <= z_top_m for q in pts])
        pts[outside] = np.nan
        ax.plot(pts[:, 0], pts[:, 1], pts[:, 2], color=color[:3], alpha=color[3], lw=0.8, zorder=3)
    elif p.kind == 'sphere':
        c = place([[0.0, 0.0, 0.0]])[0]
        if _inside(c, box):
            ax.scatter([c[0]], [c[1]], [c[2]], color=[color], s=18, depthshade=False, zorder=5)
    elif p.kind == 'arrow':
        tail = place([[0.0, 0.0, 0.0]])[0]
        tip = place([[sx, 0.0, 0.0]])[0]
        d = tip - tail
        ax.quiver(
            *tail,
            *d,
            color=color[:3],
            alpha=color[3],
            arrow_length_ratio=0.3,
            linewidth=2.0,
            zorder=6,
        )
    elif p.kind == 'cube':
        x, y, z = 0.5 * sx, 0.5 * sy, 0.5 * sz
        corners = place([[i * x, j * y, k * z] for i in (-1, 1) for j in (-1, 1) for k in (-1, 1)])
        faces = [
            (0, 1, 3, 2),
            (4, 5, 7, 6),
            (0, 1, 5, 4),
            (2, 3, 7, 6),
            (0, 2, 6, 4),
            (1, 3, 7, 5),
        ]
        ax.add_collection3d(
            Poly3DCollection(
                [corners[list(f)] for f in faces],
                facecolor=color,
                edgecolor=(0.2, 0.2, 0.2, 0.6),
                linewidth=0.3,
                zorder=2,
            )
        )
    elif p.kind == 'cylinder':
        top = place(_disc(0.5 * sx, 0.5 * sy, 0.5 * sz))
        bottom = place(_disc(0.5 * sx, 0.5 * sy, -0.5 * sz))
        n = len(top)
        sides = [[top[i], top[(i + 1) % n], bottom[(i + 1) % n], bottom[i]] for i in range(n)]
        ax.add_collection3d(
            Poly3DCollection(
                [top] + sides, facecolor=color, edgecolor='none', linewidth=0, zorder=1
            )
        )
    else:
        raise ValueError(f'primitive kind {p.kind!r}: not one the scene draws')


def _panel(
    ax: Any,
    scene: Scene,
    entities: Sequence[Entity],
    frames: dict[str, Transform],
    path_xy: Sequence[tuple[float, float]],
    box: Box,
    z_top_m: float,
    whole: bool,
    stretch: float = 1.0,
) -> None:
    """One 3D panel over ``box``; ``stretch``: y and z drawn that many times their
    length against x (a long pipe)."""
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    # Draw order is z order (matplotlib's own depth sort hides the small parts).
    ax.computed_zorder = False
    for e in entities:
        tf = frames.get(e.frame_id)
        if tf is None:
            continue  # its frame is not known yet (no pose)
        for p in e.primitives:
            if not whole and e.id == 'environment' and p.kind != 'line':
                continue  # the water volume is wider than a close-up
            _draw(ax, p, tf, box, z_top_m)
    if not whole:
        x0, x1, y0, y1 = box
        surface = [[(x0, y0, 0.0), (x1, y0, 0.0), (x1, y1, 0.0), (x0, y1, 0.0)]]
        ax.add_collection3d(
            Poly3DCollection(surface, facecolor=(0.2, 0.5, 0.9, 0.25), edgecolor='none', zorder=0)
        )
    if len(path_xy) > 1:
        xy = np.asarray(path_xy, dtype=float)
        xy[~np.array([_inside(q, box) for q in xy])] = np.nan
        ax.plot(xy[:, 0], xy[:, 1], np.zeros(len(xy)), color='k', lw=0.9, ls='--', zorder=4)
    floor = scene.environment.floor_z_m
    ax.set_xlim(box[0], box[1])
    ax.set_ylim(box[2], box[3])
    ax.set_zlim(floor, z_top_m)
    # True proportions (the water is shallow, the wall low), but for the stretch.
    ax.set_box_aspect((box[1] - box[0], stretch * (box[3] - box[2]), stretch * (z_top_m - floor)))
    ax.set_xlabel('x (m)')
    ax.set_ylabel('y (m)')
    ax.set_zlabel('z (m)')
    ax.set_zticks([0.0, round(z_top_m, 2)])
    ax.view_init(elev=38, azim=-128)


def draw_scene(
    scene: Scene,
    state: SceneState,
    *,
    path_xy: Sequence[tuple[float, float]] = (),
    title: str = '',
    close_up_m: float = 0.25,
) -> Drawn:
    """Draw the scene's entities for ``state`` in odom: the whole pool (or pipe section)
    and a close-up of the vehicle, with the path travelled so far.

    :param path_xy: (x, y) of ``base_link`` up to now, drawn on the water surface.
    :param close_up_m: half width of the close-up around the vehicle, m.
    :return: the figure (save it with :func:`quadfloat_ros.analysis.plotting.save`);
        its marks name the entities drawn.
    """
    frames = _frames(scene, state)
    entities: list[Entity] = scene.entities(state)
    env = scene.environment
    if env.geometry == 'pool':
        r = env.radius_m
        centre = (env.centre_x_m, env.centre_y_m)
    else:
        r = 0.5 * env.params.pipe_diameter_m
        centre = (env.params.start_x_m, env.centre_y_m)
    whole_box = (centre[0] - r, centre[0] + r, centre[1] - r, centre[1] + r)
    stretch, panel_title, size, grid = 1.0, f'(a) {env.geometry}', (7.0, 3.9), (1, 2)
    if scene.mission is not None:
        # The whole pipe, its cross-section drawn MISSION_STRETCH times its size.
        length = scene.mission.pipe.length_m
        whole_box = (-0.2, length + 0.2, centre[1] - r - 0.05, centre[1] + r + 0.05)
        stretch, panel_title = (
            MISSION_STRETCH,
            f'(a) {scene.mission.mission.name} (y, z x{MISSION_STRETCH:g})',
        )
        size, grid = (7.0, 6.4), (2, 1)
    here = state.position[:2] if state.position is not None else centre
    near_box = (
        here[0] - close_up_m,
        here[0] + close_up_m,
        here[1] - close_up_m,
        here[1] + close_up_m,
    )
    with styled() as plt:
        fig = plt.figure(figsize=size)
        drawn = Drawn(fig)
        whole = fig.add_subplot(*grid, 1, projection='3d')
        _panel(
            whole,
            scene,
            entities,
            frames,
            path_xy,
            whole_box,
            env.wall_top_z_m + 0.05,
            True,
            stretch,
        )
        whole.set_title(panel_title, fontsize=9.5)
        near = fig.add_subplot(*grid, 2, projection='3d')
        _panel(near, scene, entities, frames, path_xy, near_box, 0.2, False)
        near.set_title('(b) the vehicle', fontsize=9.5)
        for e in entities:
            if e.primitives and e.frame_id in frames:
                drawn.mark('entity', e.id)
        if title:
            fig.suptitle(title)
    return drawn


def bag_state(
    bag: Path, at_s: float | None = None, namespace: str = ''
) -> tuple[SceneState, list[tuple[float, float]], float]:
    """The scene's state at ``at_s`` (sim s since the first ground truth; None: the end).

    With a mission (``mission/pose`` recorded), the state's tracks are the truth's and
    the mission's estimate's paths up to then.

    :return: ``(state, path (x, y) up to then, the time drawn in s)``.
    :raises ValueError: the bag has no ground truth.
    """
    from quadfloat_ros.bag.reader import open_bag
    from quadfloat_ros.model.geometry import euler_from_quaternion

    ns = namespace.rstrip('/')
    names = {
        f'{ns}/mission/pose': 'estimate',
        f'{ns}/sim/ground_truth': 'gt',
        f'{ns}/motors/thrust_cmd': 'thrust',
        f'{ns}/lidar/front/range': 'front',
        f'{ns}/lidar/left/range': 'left',
        f'{ns}/setpoint': 'setpoint',
        f'{ns}/sim/current': 'current',
        f'{ns}/sim/surface': 'surface',
    }
    rows: dict[str, list[tuple[int, Any]]] = {k: [] for k in names.values()}
    with open_bag(bag) as reader:
        for m in reader.messages([t for t in names if t in reader.topics]):
            msg = reader.deserialize(m.data, m.msgtype)
            stamp = msg.header.stamp.sec * _NS + msg.header.stamp.nanosec
            rows[names[m.topic]].append((stamp, msg))
    if not rows['gt']:
        raise ValueError(f'bag {bag}: no {ns}/sim/ground_truth to draw the vehicle from')
    for values in rows.values():
        values.sort(key=lambda r: r[0])
    t0 = rows['gt'][0][0]
    end = rows['gt'][-1][0]
    t = end if at_s is None else min(end, t0 + int(round(at_s * _NS)))

    def latest(kind: str) -> Any:
        before = [msg for stamp, msg in rows[kind] if stamp <= t]
        return before[-1] if before else None

    gt = latest('gt')
    p, q = gt.pose.pose.position, gt.pose.pose.orientation
    thrust = latest('thrust')
    sp = latest('setpoint')
    setpoint = None
    if sp is not None:
        o = sp.pose.orientation
        setpoint = (
            sp.pose.position.x,
            sp.pose.position.y,
            euler_from_quaternion([o.x, o.y, o.z, o.w])[2],
        )
    ranges = tuple(
        (float(r.range) if r is not None else None) for r in (latest('front'), latest('left'))
    )
    current, surface = latest('current'), latest('surface')
    state = SceneState(
        position=(p.x, p.y, p.z),
        orientation=(q.x, q.y, q.z, q.w),
        thrusts_n=tuple(thrust.effort) if thrust is not None else None,
        ranges_m=(ranges[0], ranges[1]),
        setpoint=setpoint,
        current_m_s=(current.vector.x, current.vector.y) if current is not None else None,
        surface=(
            (surface.vector.x, surface.vector.y, surface.vector.z) if surface is not None else None
        ),
    )
    path = [(m.pose.pose.position.x, m.pose.pose.position.y) for s, m in rows['gt'] if s <= t]
    if rows['estimate']:
        estimate = [
            (m.pose.pose.position.x, m.pose.pose.position.y) for s, m in rows['estimate'] if s <= t
        ]
        state = dataclasses.replace(state, track=tuple(path), estimate_track=tuple(estimate))
    return state, path, (t - t0) / _NS


def bag_mission(bag: Path, namespace: str = '') -> Mission | None:
    """The mission of a bag's ``mission/file`` (None: not a mission's bag)."""
    from quadfloat_ros.analysis.mission_bag import read_mission
    from quadfloat_ros.bag.reader import open_bag

    topic = f'{namespace.rstrip("/")}/mission/file'
    with open_bag(bag) as reader:
        return read_mission(reader, topic) if topic in reader.topics else None


def render_bag(
    bag: Path, out: Path, scene: Scene, at_s: float | None = None, namespace: str = ''
) -> list[Path]:
    """Draw a bag at ``at_s`` into ``out`` (PNG, and its SVG twin); return the files.

    A mission's bag is drawn in its mission's pipe (:meth:`Scene.with_mission`), the
    path as the scene's track."""
    mission = bag_mission(bag, namespace)
    if mission is not None:
        scene = scene.with_mission(mission)
    state, path, t = bag_state(bag, at_s, namespace)
    title = f'{bag.name}: t = {t:.1f} s'
    path_xy = () if mission is not None else path
    return save(draw_scene(scene, state, path_xy=path_xy, title=title), out)

# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The Quad-float as a URDF robot description, generated from the configuration.

Its links are the frames of :mod:`~quadfloat_ros.model.frames` (so the URDF,
``/tf_static`` and the bags' transforms agree) with the pontoon, box, arms and rotors as
visuals (:class:`HullGeometry`, shared with the live view).  The XML is written with
:mod:`xml.etree.ElementTree`; ours is the geometry.  No rclpy.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
import xml.etree.ElementTree as ET

from quadfloat_ros.model.frames import BASE_LINK, Transform, static_transforms
from quadfloat_ros.model.geometry import euler_from_quaternion
from quadfloat_ros.model.mixer import Mixer
from quadfloat_ros.params import Config, ImuParams, LidarParams, VehicleParams

__all__ = [
    'ROBOT_NAME',
    'PONTOON_BAR_WIDTH_M',
    'ELECTRONICS_BOX_M',
    'HullGeometry',
    'hull_geometry',
    'robot_description',
]

ROBOT_NAME = 'quadfloat'
#: Width of each pontoon bar (the paper's 50 mm Styrofoam sheet cut to the X frame: two
#: 340 x 80 mm bars); the length follows from ``vehicle.waterplane_area_m2``.
PONTOON_BAR_WIDTH_M = 0.08
#: The electronics compartment on the deck (drawing only: not in the model), m.
ELECTRONICS_BOX_M = (0.10, 0.06, 0.04)
#: Thickness of an arm and of a rotor disc (drawing only), m.
ARM_THICKNESS_M = 0.012
DISC_THICKNESS_M = 0.004


@dataclass(frozen=True)
class HullGeometry:
    """Where the visible parts of the vehicle are, in ``base_link`` (m).

    :ivar motor_xy: (x, y) of ``motor_1`` ... ``motor_4``, from the allocation matrix's
        roll row (y) and pitch row (-x).
    :ivar rotor_radius_m: ``vehicle.hull_radius_m`` minus the arm's half diagonal (the
        rotor tips bound the vehicle seen from above).
    :ivar deck_z_m: top of the pontoon (``hull_height_m - draft_m``): arms and rotors.
    :ivar keel_z_m: bottom of the pontoon (``-draft_m``, at rest on calm water).
    :ivar bar_length_m: length of each of the two diagonal bars.
    """

    motor_xy: tuple[tuple[float, float], ...]
    rotor_radius_m: float
    deck_z_m: float
    keel_z_m: float
    bar_length_m: float

    @property
    def height_m(self) -> float:
        """Pontoon thickness."""
        return self.deck_z_m - self.keel_z_m


def hull_geometry(vehicle: VehicleParams) -> HullGeometry:
    """The :class:`HullGeometry` of a ``vehicle`` section."""
    a = Mixer(vehicle).allocation_matrix
    motor_xy = tuple((-float(a[2, i]), float(a[1, i])) for i in range(4))
    arm = math.hypot(0.5 * vehicle.arm_lx_m, 0.5 * vehicle.arm_ly_m)
    w = PONTOON_BAR_WIDTH_M
    # Two crossing bars of width w: footprint 2 L w - w^2 = A_wp.
    bar_length = (vehicle.waterplane_area_m2 + w * w) / (2.0 * w)
    return HullGeometry(
        motor_xy=motor_xy,
        rotor_radius_m=max(vehicle.hull_radius_m - arm, 0.01),
        deck_z_m=vehicle.hull_height_m - vehicle.draft_m,
        keel_z_m=-vehicle.draft_m,
        bar_length_m=bar_length,
    )


def _num(value: float) -> str:
    return f'{float(value):.9g}'


def _vec(values: tuple[float, ...] | list[float]) -> str:
    return ' '.join(_num(v) for v in values)


def _origin(parent: ET.Element, xyz: tuple[float, ...], rpy: tuple[float, ...]) -> None:
    ET.SubElement(parent, 'origin', xyz=_vec(xyz), rpy=_vec(rpy))


def _visual(
    link: ET.Element,
    name: str,
    xyz: tuple[float, ...],
    rpy: tuple[float, ...],
    shape: str,
    material: str,
    **size: str,
) -> None:
    # (A visual's name is not in urdf_parser_py's schema: a comment says what it is.)
    link.append(ET.Comment(f' {name} '))
    visual = ET.SubElement(link, 'visual')
    _origin(visual, xyz, rpy)
    geometry = ET.SubElement(visual, 'geometry')
    ET.SubElement(geometry, shape, attrib=dict(size))
    ET.SubElement(visual, 'material', name=material)


def _joint(robot: ET.Element, tf: Transform, child: str) -> None:
    joint = ET.SubElement(robot, 'joint', name=f'{child}_joint', type='fixed')
    ET.SubElement(joint, 'parent', link=tf.parent)
    ET.SubElement(joint, 'child', link=tf.child)
    _origin(joint, tf.translation, euler_from_quaternion(tf.rotation))


def robot_description(
    vehicle: VehicleParams, imu: ImuParams, lidar: LidarParams, name: str = ROBOT_NAME
) -> str:
    """The URDF (XML text) of the vehicle described by these sections.

    Frame ids are unprefixed: ``robot_state_publisher`` adds its ``frame_prefix``.
    """
    g = hull_geometry(vehicle)
    robot = ET.Element('robot', name=name)
    for material, rgba in (
        ('pontoon', (0.95, 0.6, 0.1, 1.0)),
        ('frame', (0.25, 0.25, 0.25, 1.0)),
        ('electronics', (0.1, 0.3, 0.6, 1.0)),
        ('rotor_cw', (0.2, 0.7, 0.3, 0.8)),
        ('rotor_ccw', (0.8, 0.2, 0.2, 0.8)),
        ('sensor', (0.1, 0.1, 0.1, 1.0)),
    ):
        ET.SubElement(ET.SubElement(robot, 'material', name=material), 'color', rgba=_vec(rgba))
    base = ET.SubElement(robot, 'link', name=BASE_LINK)
    inertial = ET.SubElement(base, 'inertial')
    _origin(inertial, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    ET.SubElement(inertial, 'mass', value=_num(vehicle.mass_kg))
    ET.SubElement(
        inertial,
        'inertia',
        ixx=_num(vehicle.inertia_xx_kg_m2),
        ixy='0',
        ixz='0',
        iyy=_num(vehicle.inertia_yy_kg_m2),
        iyz='0',
        izz=_num(vehicle.inertia_zz_kg_m2),
    )
    mid_z = g.keel_z_m + 0.5 * g.height_m
    bar = _vec((g.bar_length_m, PONTOON_BAR_WIDTH_M, g.height_m))
    for k, yaw in enumerate((0.25 * math.pi, -0.25 * math.pi)):
        _visual(
            base, f'pontoon_bar_{k + 1}', (0, 0, mid_z), (0, 0, yaw), 'box', 'pontoon', size=bar
        )
    bx, by, bz = ELECTRONICS_BOX_M
    _visual(
        base,
        'electronics_box',
        (0.0, 0.0, g.deck_z_m + 0.5 * bz),
        (0, 0, 0),
        'box',
        'electronics',
        size=_vec((bx, by, bz)),
    )
    for i, (x, y) in enumerate(g.motor_xy):
        length = math.hypot(x, y)
        _visual(
            base,
            f'arm_{i + 1}',
            (0.5 * x, 0.5 * y, g.deck_z_m + 0.5 * ARM_THICKNESS_M),
            (0, 0, math.atan2(y, x)),
            'box',
            'frame',
            size=_vec((length, ARM_THICKNESS_M, ARM_THICKNESS_M)),
        )
    z_rotor = g.deck_z_m + ARM_THICKNESS_M
    for i, (x, y) in enumerate(g.motor_xy):
        rotor = f'rotor_{i + 1}'
        link = ET.SubElement(robot, 'link', name=rotor)
        # motor_1 and motor_4 spin one way, motor_2 and motor_3 the other (docs/model.md).
        _visual(
            link,
            rotor,
            (0, 0, 0),
            (0, 0, 0),
            'cylinder',
            'rotor_cw' if i in (0, 3) else 'rotor_ccw',
            radius=_num(g.rotor_radius_m),
            length=_num(DISC_THICKNESS_M),
        )
        _joint(robot, Transform(BASE_LINK, rotor, (x, y, z_rotor), (0.0, 0.0, 0.0, 1.0)), rotor)
    for tf in static_transforms(imu, lidar):
        link = ET.SubElement(robot, 'link', name=tf.child)
        _visual(
            link, tf.child, (0, 0, 0), (0, 0, 0), 'box', 'sensor', size=_vec((0.02, 0.02, 0.01))
        )
        _joint(robot, tf, tf.child)
    ET.indent(robot)
    return '<?xml version="1.0"?>\n' + ET.tostring(robot, encoding='unicode') + '\n'


def robot_description_of(config: Config, name: str = ROBOT_NAME) -> str:
    """:func:`robot_description` of a loaded configuration."""
    return robot_description(config.vehicle, config.imu, config.lidar, name)

# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The URDF: generated from the configuration, installed, parsed as ROS's tools parse it."""

import math
from pathlib import Path

import pytest
from urdf_parser_py.urdf import URDF

from quadfloat_ros.cli.main import main as cli_main
from quadfloat_ros.model.frames import static_transforms
from quadfloat_ros.model.geometry import quaternion_from_euler
from quadfloat_ros.model.urdf import PONTOON_BAR_WIDTH_M, robot_description_of
from quadfloat_ros.params import default_config_path, load_config

ROOT = Path(__file__).resolve().parent.parent
INSTALLED = ROOT / 'urdf' / 'quadfloat.urdf'
CONFIG = load_config()


def _parse(text: str, capfd) -> URDF:
    robot = URDF.from_xml_string(text.encode())
    # urdf_parser_py warns (on stderr) about anything outside the URDF schema.
    assert capfd.readouterr().err == ''
    return robot


def test_the_installed_urdf_is_the_one_of_the_default_configuration():
    # Regenerate with: quadfloat urdf -o urdf/quadfloat.urdf
    assert INSTALLED.read_text() == robot_description_of(load_config(default_config_path()))
    assert "glob('urdf/*.urdf')" in (ROOT / 'setup.py').read_text()


def test_urdf_parses_and_has_every_part_at_its_configured_place(capfd):
    robot = _parse(INSTALLED.read_text(), capfd)
    assert robot.get_root() == 'base_link'
    assert {link.name for link in robot.links} == {
        'base_link',
        'rotor_1',
        'rotor_2',
        'rotor_3',
        'rotor_4',
        'imu_link',
        'lidar_front',
        'lidar_left',
    }
    assert all(j.type == 'fixed' for j in robot.joints)
    # The sensor mounts are /tf_static's, to the last digit written.
    joints = {j.child: j for j in robot.joints}
    for tf in static_transforms(CONFIG.imu, CONFIG.lidar):
        joint = joints[tf.child]
        assert joint.parent == tf.parent
        assert joint.origin.xyz == pytest.approx(tf.translation, abs=1e-9)
        q = quaternion_from_euler(*joint.origin.rpy)
        assert (
            min(
                max(abs(a - b) for a, b in zip(q, tf.rotation)),
                max(abs(a + b) for a, b in zip(q, tf.rotation)),
            )
            < 1e-8
        )
    # Rotors at the mixer's motor positions; their tips at hull_radius_m.
    v = CONFIG.vehicle
    a, b = 0.5 * v.arm_lx_m, 0.5 * v.arm_ly_m
    positions = [c for i in range(1, 5) for c in joints[f'rotor_{i}'].origin.xyz[:2]]
    assert positions == pytest.approx([-b, -a, -b, a, b, -a, b, a])
    disc = robot.link_map['rotor_1'].visuals[0].geometry
    assert math.hypot(a, b) + disc.radius == pytest.approx(v.hull_radius_m)
    # The body: the model's mass and inertia; two pontoon bars of the waterplane area,
    # the keel at the rest draft; the electronics box and four arms.
    base = robot.link_map['base_link']
    assert base.inertial.mass == pytest.approx(v.mass_kg)
    assert base.inertial.inertia.ixx == pytest.approx(v.inertia_xx_kg_m2)
    assert base.inertial.inertia.izz == pytest.approx(v.inertia_zz_kg_m2)
    boxes = [vis for vis in base.visuals if vis.geometry.__class__.__name__ == 'Box']
    bars = [vis for vis in boxes if vis.material.name == 'pontoon']
    assert len(bars) == 2 and len(boxes) == 2 + 1 + 4
    length, width, height = bars[0].geometry.size
    assert width == PONTOON_BAR_WIDTH_M and height == v.hull_height_m
    assert 2 * length * width - width**2 == pytest.approx(v.waterplane_area_m2)
    assert bars[0].origin.xyz[2] - 0.5 * height == pytest.approx(-v.draft_m)
    assert {round(vis.origin.rpy[2], 9) for vis in bars} == {
        round(math.pi / 4, 9),
        round(-math.pi / 4, 9),
    }


def test_quadfloat_urdf_follows_another_configuration(tmp_path, capfd):
    import yaml

    doc = yaml.safe_load(default_config_path().read_text())
    doc['/**']['ros__parameters']['lidar']['front_offset_m'] = [0.12, 0.0, 0.03]
    config = tmp_path / 'mine.yaml'
    config.write_text(yaml.safe_dump(doc))
    out = tmp_path / 'mine.urdf'
    assert cli_main(['urdf', '--config', str(config), '-o', str(out)]) == 0
    robot = _parse(out.read_text(), capfd)
    front = next(j for j in robot.joints if j.child == 'lidar_front')
    assert front.origin.xyz == pytest.approx([0.12, 0.0, 0.03])
    bad = tmp_path / 'bad.yaml'
    doc['/**']['ros__parameters']['vehicle']['mass_kg'] = -1.0
    bad.write_text(yaml.safe_dump(doc))
    assert cli_main(['urdf', '--config', str(bad)]) == 2
    assert 'vehicle.mass_kg' in capfd.readouterr().err

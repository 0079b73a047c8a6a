# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The mission node's conversions, the mission graph's description, ``quadfloat mission``'s
outcome: pure, no graph started."""

import io
import math
from pathlib import Path

import pytest
import yaml

from quadfloat_ros.cli.main import main as cli_main
from quadfloat_ros.cli.mission import MissionProgress, outcome_code
from quadfloat_ros.graph.description import GraphOptions, describe_graph
from quadfloat_ros.mission import (
    MissionCore,
    MissionLogicError,
    MissionStatus,
    load_mission,
    status_entry,
    status_from_entry,
)
from quadfloat_ros.nodes.mission import pose_variances, read_mission, status_array
from quadfloat_ros.params import ConfigError, load_config
from quadfloat_ros.ros.diagnostics_pub import entry_from_msg
from quadfloat_ros.ros.messages import UNOBSERVED_VARIANCE_M2
from quadfloat_ros.safety.diagnostics import ERROR, OK, WARN

EXAMPLE = Path(__file__).resolve().parent.parent / 'config' / 'mission_pipe.yaml'


def _status(phase='sail', **kw):
    values = dict(
        mission='m',
        phase=phase,
        station=1,
        heading_setpoint_deg=-90.0,
        setpoint_x_m=2.5,
        setpoint_y_m=0.0,
        along_std_m=0.1234567890123,
        current_estimate_m_s=-0.1,
        face_fix=True,
    )
    values.update(kw)
    return MissionStatus(**values)


@pytest.mark.parametrize(('phase', 'level'), [('dwell', OK), ('hold', WARN), ('stopped', ERROR)])
def test_the_status_goes_out_and_comes_back_as_it_was(phase, level):
    status = _status(phase, cause='' if level == OK else 'mission_wall_contact', detail='d')
    entry = status_entry(status)
    assert (entry.name, entry.level, entry.message, entry.hardware_id) == (
        'mission',
        level,
        phase,
        'm',
    )
    assert entry.value('face_fix') == '1' and entry.value('station') == '1'
    assert status_from_entry(entry) == status  # every double to the bit
    with pytest.raises(MissionLogicError, match="phase 'drift'"):
        status_entry(_status('drift'))


def test_a_status_that_is_not_the_missions_is_refused():
    entry = status_entry(_status())
    with pytest.raises(MissionLogicError, match="no value 'cause'"):
        status_from_entry(
            type(entry)(entry.name, entry.level, entry.message, '', entry.values[:8])
        )
    with pytest.raises(MissionLogicError, match='level 2 in phase'):
        status_from_entry(type(entry)(entry.name, ERROR, entry.message, '', entry.values))


def test_the_first_tick_of_the_example_as_the_node_sends_it():
    mission = load_mission(EXAMPLE)
    config = mission.apply_to(load_config())
    core = MissionCore(mission, config.environment, config.lidar, config.vehicle, config.plant)
    # At rest where it is put in, level, no LiDAR pair: the start pose, calibrating.
    tick = core.step(0, (0.0, 0.0, 0.0), 0.0, None)
    msg = status_array(core, tick, 0, 'odom')
    assert msg.header.frame_id == 'odom' and len(msg.status) == 1
    status = status_from_entry(entry_from_msg(msg.status[0]))
    assert (status.phase, status.station, status.cause) == ('calibrate_turn', 0, '')
    assert (status.setpoint_x_m, status.setpoint_y_m) == (0.5, 0.0)
    assert status.current_estimate_m_s == pytest.approx(-0.1)
    # The pose's variances: the filter's along the pipe, 'not measured' across it
    # until a wall has been ranged.
    var_x, var_y = pose_variances(tick, 1e-5)
    assert var_x == pytest.approx(tick.pose.x_std_m**2) and var_y == UNOBSERVED_VARIANCE_M2


def test_the_node_reads_its_mission_from_a_file_or_the_text(tmp_path):
    mission, text = read_mission(str(EXAMPLE), '')
    assert text == EXAMPLE.read_text() and mission.source == str(EXAMPLE)
    again, _ = read_mission('', text)
    assert again.stations == mission.stations and again.source == 'mission_text'
    bad = tmp_path / 'bad.yaml'
    raw = yaml.safe_load(text)
    raw['pipe']['water_depth_m'] = 0.7
    bad.write_text(yaml.safe_dump(raw))
    with pytest.raises(ConfigError, match=r'bad.yaml: pipe.water_depth_m = 0.7'):
        read_mission(str(bad), '')
    with pytest.raises(ConfigError, match='mission_file or mission_text'):
        read_mission('', '')


def test_the_mission_graph_replaces_the_scenario_and_the_lidar_driver():
    graph = describe_graph(GraphOptions(mission=EXAMPLE, duration_s=30.0, seed=3))
    names = [n.name for n in graph.nodes]
    assert names == ['mission', 'mixer', 'controller', 'imu_driver', 'plant']
    assert graph.mission is not None and graph.duration_s == 30.0
    mission = graph.node('mission').overrides
    assert mission['mission_file'] == str(EXAMPLE) and mission['duration_s'] == 30.0
    remap = (('lidar/pose', 'mission/pose'),)
    assert graph.node('controller').remaps == remap and graph.node('mixer').remaps == remap
    assert (
        graph.node('plant').remaps == ()
        and graph.node('controller').overrides['setpoint_every_tick']
    )
    # Every node has the mission's environment: the pipe, its faces, the current.
    for node in graph.nodes:
        assert node.overrides['environment.geometry'] == 'pipe'
        assert node.overrides['environment.pipe_faces_x_m'] == [0.0, 10.0]
        assert node.overrides['environment.current_direction_rad'] == math.pi
    assert graph.node('plant').overrides['stop_at_s'] == 30.0
    # Without a cap the mission ends the run, the plant never stops by itself.
    assert describe_graph(GraphOptions(mission=EXAMPLE)).node('plant').overrides['stop_at_s'] == 0
    # A graph without a mission is as before.
    plain = describe_graph(GraphOptions())
    assert 'lidar_driver' in [n.name for n in plain.nodes] and plain.mission is None
    assert all(n.remaps == () for n in plain.nodes)


def test_a_bad_mission_file_exits_2_naming_the_file_and_key(tmp_path, capsys):
    raw = yaml.safe_load(EXAMPLE.read_text())
    raw['stations'][1]['distance_m'] = 2.0
    bad = tmp_path / 'm.yaml'
    bad.write_text(yaml.safe_dump(raw))
    assert cli_main(['mission', str(bad)]) == 2
    err = capsys.readouterr().err
    assert f'{bad}: stations[1].distance_m = 2.0' in err and 'Traceback' not in err


def test_the_progress_says_each_change_once_and_the_outcome():
    out = io.StringIO()
    progress = MissionProgress(out)
    assert 'did not run' in progress.outcome() and outcome_code(0, None) == 1
    progress.update(1.0, _status('sail'))
    progress.update(1.5, _status('sail'))
    progress.update(9.0, _status('hold', cause='mission_along_uncertainty'))
    stopped = _status('stopped', cause='mission_along_uncertainty', detail='1-sigma 0.31 m')
    progress.update(14.0, stopped)
    lines = out.getvalue().splitlines()
    assert len(lines) == 3 and 'hold, station 1 (mission_along_uncertainty)' in lines[1]
    assert progress.outcome() == (
        'quadfloat mission: stopped at 14.00 s, failsafe(mission_along_uncertainty): '
        '1-sigma 0.31 m'
    )
    assert outcome_code(0, stopped) == 1 and outcome_code(130, stopped) == 130
    assert outcome_code(0, _status('done')) == 0

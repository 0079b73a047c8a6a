# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The mission's Monte-Carlo: its draws, its interval, its runs against simulate_mission."""

from __future__ import annotations

import json
import math
from pathlib import Path
import shlex

import pytest
import yaml

from quadfloat_ros.analysis.errors import MonteCarloError
from quadfloat_ros.analysis.mission_montecarlo import (
    draw_run,
    run_mission_montecarlo,
    success_interval,
)
from quadfloat_ros.cli.main import main
from quadfloat_ros.mission import Mission, mission_from_mapping, mission_report, simulate_mission
from quadfloat_ros.params import Config, load_config

EXAMPLE = Path(__file__).resolve().parent.parent / 'config' / 'mission_pipe.yaml'


def _short_raw() -> dict:
    """The example cut to a 3 s calibration and one station 0.5 m on, one 1 s dwell:
    about 46 s of mission, 1 s of wall time a run."""
    raw = yaml.safe_load(EXAMPLE.read_text())
    raw['mission']['calibrate_s'] = 3.0
    raw['stations'] = [{'distance_m': 1.0, 'inspection_headings_deg': [90.0], 'dwell_s': 1.0}]
    return raw


@pytest.fixture(scope='module')
def short() -> Mission:
    return mission_from_mapping(_short_raw(), source='short')


@pytest.fixture(scope='module')
def config() -> Config:
    return load_config()


def test_the_interval_is_wilsons_score_interval():
    # Newcombe (1998), Statistics in Medicine 17, 857-872, Table I: 81/263 and 0/20,
    # the score interval (method 3) to four places.
    assert success_interval(81, 263) == pytest.approx((0.2553, 0.3662), abs=5e-5)
    assert success_interval(0, 20) == pytest.approx((0.0, 0.1611), abs=5e-5)
    low, high = success_interval(190, 200)
    assert low < 0.95 < high  # 95 % observed: the goal's 95 % is inside
    with pytest.raises(MonteCarloError, match='3 successes in 2 runs'):
        success_interval(3, 2)


def test_each_run_draws_its_own_within_the_spread(short: Mission):
    draws = [draw_run(short, 7, i, 30.0, 30.0) for i in range(50)]
    # A run's draws are its own: the same whatever else is drawn, different from the next.
    assert draw_run(short, 7, 12, 30.0, 30.0) == draws[12]
    assert len({d.sensor_seed for d in draws}) == 50
    for d in draws:
        for f in (d.current_factor, d.damping_x_factor, d.damping_y_factor):
            assert 0.7 <= f <= 1.3
        assert d.current_speed_m_s == pytest.approx(0.1 * d.current_factor)
    # Spread across the range (50 uniform draws on [0.7, 1.3]).
    assert (
        min(d.damping_x_factor for d in draws) < 0.8 < 1.2 < max(d.damping_x_factor for d in draws)
    )
    still = draw_run(short, 7, 12, 0.0, 0.0)
    assert (still.current_factor, still.damping_x_factor, still.damping_y_factor) == (1, 1, 1)
    assert still.sensor_seed == draws[12].sensor_seed
    with pytest.raises(MonteCarloError, match='damping spread = 100'):
        draw_run(short, 7, 0, 30.0, 100.0)


@pytest.mark.slow  # about 6 s: four runs of the short mission, two of them in two processes
def test_runs_are_simulate_missions_own_and_the_split_changes_nothing(
    short: Mission, config: Config
):
    # Zero spread: run i is simulate_mission with the run's sensor seed, report for report.
    still = run_mission_montecarlo(
        short, config, 1, current_spread_pct=0.0, damping_spread_pct=0.0, seed=3, first_run=1
    )
    (draw,) = still.draws
    alone = simulate_mission(short, config, seed=draw.sensor_seed)
    reference = mission_report(short, alone.series)
    (outcome,) = still.outcomes
    assert outcome.report == reference
    assert outcome.success and outcome.final_phase == 'done'
    # Drawn: the same runs in one process and in two.
    kw = {'current_spread_pct': 30.0, 'damping_spread_pct': 30.0, 'seed': 3}
    one = run_mission_montecarlo(short, config, 2, jobs=1, **kw)
    two = run_mission_montecarlo(short, config, 2, jobs=2, **kw)
    assert one.draws == two.draws
    assert [o.report for o in one.outcomes] == [o.report for o in two.outcomes]
    # The drawn current and damping reached the plant: the calibration learns the
    # current's drag over the damping it believes, -v_c D_plant / D_believed.
    for d, o in zip(one.draws, one.outcomes):
        expected = -d.current_speed_m_s * d.damping_x_factor
        assert o.current_estimate_m_s == pytest.approx(expected, abs=0.01)
    assert one.draws[0].damping_x_factor != pytest.approx(1.0, abs=0.05)


def test_the_cli_refuses_options_of_the_other_mode(tmp_path: Path, capsys):
    assert main(['montecarlo', '--damping-spread', '30', '--out', str(tmp_path)]) == 2
    assert '--damping-spread: a mission option, needs --mission FILE' in capsys.readouterr().err
    args = ['montecarlo', '--mission', str(EXAMPLE), '--out', str(tmp_path)]
    assert main([*args, '--spread', '10']) == 2
    assert '--spread: a Table 1 option, not for --mission' in capsys.readouterr().err
    assert main([*args, '--set', 'controller.integral_frame']) == 2
    assert 'must be SECTION.KEY=VALUE' in capsys.readouterr().err
    assert main([*args, '--set', 'controller.integral_frame=sideways']) == 2
    assert 'controller.integral_frame' in capsys.readouterr().err
    assert not list(tmp_path.iterdir())


@pytest.mark.slow  # about 6 s: two runs of the short mission through the verb, one rerun, figures
def test_the_cli_writes_the_files_and_reruns_a_run(tmp_path: Path, capsys):
    mission = tmp_path / 'short.yaml'
    mission.write_text(yaml.safe_dump(_short_raw()))
    out = tmp_path / 'mc'
    argv = ['montecarlo', '--mission', str(mission), '--runs', '2', '--seed', '5']
    assert main([*argv, '--set', 'controller.integral_frame=odom', '--out', str(out)]) == 0
    printed = capsys.readouterr().out
    assert 'success' in printed and '95% interval' in printed
    worst = json.loads((out / 'worst.json').read_text())
    assert worst['runs'] == 2 and worst['set'] == ['controller.integral_frame=odom']
    for name in ('runs.csv', 'summary.csv', 'mission_montecarlo.png'):
        assert (out / name).is_file()
    first = worst['worst'][0]
    assert '--only-run' in first['rerun'] and '--runs' not in first['rerun']
    # The printed command reruns that run: the same goals' values.
    rerun = shlex.split(first['rerun'])[1:]
    assert main(rerun) == 0
    text = capsys.readouterr().out
    run = first['run']
    assert f'run {run}: {first["final_phase"]}' in text
    assert (out / f'run_{run}' / f'run_{run}.png').is_file()
    assert f'{first["lateral"]:.3f} m' in (out / f'run_{run}' / f'run_{run}.md').read_text()


class _Counted:
    """A stand-in Monte-Carlo whose runs succeed below a known speed."""

    def __init__(self, threshold_m_s: float) -> None:
        self.threshold_m_s = threshold_m_s

    def __call__(self, mission: Mission, config: Config, runs: int, **kw: object):
        speed = mission.current.speed_m_s
        ok = runs if speed <= self.threshold_m_s else runs // 2 - 1  # below the share
        return type('R', (), {'successes': ok, 'failure_causes': lambda self: {}})()


@pytest.mark.parametrize('threshold', [0.173, 0.05, 1.5])
def test_the_bisection_finds_a_known_crossing(
    short: Mission, config: Config, monkeypatch, threshold
):
    from quadfloat_ros.analysis import mission_montecarlo

    monkeypatch.setattr(mission_montecarlo, 'run_mission_montecarlo', _Counted(threshold))
    search = mission_montecarlo.strongest_current(short, config, 4, min_share=0.5)
    assert search.succeeds_m_s <= threshold < search.fails_m_s
    assert search.fails_m_s - search.succeeds_m_s <= 0.01
    assert search.tried[0][0] == short.current.speed_m_s  # the file's speed first
    if threshold < 0.1:
        assert search.tried[1][0] == 0.0  # then still water
    else:
        assert search.tried[1][0] == 0.2  # then doubled


def test_no_speed_succeeds_and_the_record_reads_back(
    short: Mission, config: Config, monkeypatch, tmp_path: Path
):
    from quadfloat_ros.analysis import mission_montecarlo
    from quadfloat_ros.analysis.mission_montecarlo_report import read_strongest, strongest_record

    monkeypatch.setattr(mission_montecarlo, 'run_mission_montecarlo', _Counted(-1.0))
    search = mission_montecarlo.strongest_current(short, config, 4)
    assert [v for v, _ in search.tried] == [0.1, 0.0]
    assert math.isnan(search.succeeds_m_s) and search.fails_m_s == 0.0
    (tmp_path / 'strongest_current.json').write_text(json.dumps(strongest_record({'n': search})))
    (back,) = read_strongest(tmp_path / 'strongest_current.json').values()
    assert back.tried == search.tried and back.goals == search.goals
    assert math.isnan(back.succeeds_m_s) and back.fails_m_s == 0.0


def test_set_changes_the_mission_file_or_the_configuration_each_where_it_lives():
    from quadfloat_ros.cli.errors import UsageError
    from quadfloat_ros.cli.montecarlo_mission import apply_mission_sets, apply_sets
    from quadfloat_ros.mission.errors import MissionFileError

    example = Path(__file__).resolve().parent.parent / 'config' / 'mission_pipe.yaml'
    sets = ['mission.integral_frame=body', 'controller.kp_x=0.5']
    mission = apply_mission_sets(example, sets)
    config = apply_sets(load_config(), sets)
    assert mission.mission.integral_frame == 'body' and config.controller.kp_x == 0.5
    # The mission sets the controller's integral frame: its own --set is what counts.
    assert mission.apply_to(config).controller.integral_frame == 'body'
    assert apply_mission_sets(example, []).apply_to(config).controller.integral_frame == 'odom'
    with pytest.raises(MissionFileError, match='mission.integral_frame'):
        apply_mission_sets(example, ['mission.integral_frame=sideways'])
    with pytest.raises(UsageError, match="no section 'weather'"):
        apply_sets(load_config(), ['weather.rain=1'])

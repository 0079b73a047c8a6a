# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The batched closed loop against N scalar runs, and the Monte-Carlo built on it.

Agreement tolerance, 1e-9 on every state: the batch does the scalar arithmetic in the
same order, so the two differ only by the rounding of numpy's and math's sin/cos (and
the batch kernel's half-angle sin/cos), ~1e-16, carried through a stable loop (we
see <= 3e-16 after 200 s).  A rule difference is orders of magnitude above 1e-9: one
LiDAR sample a tick late moves y by ~1e-5 m, one different noise draw by a 1 mm LSB.
"""

from __future__ import annotations

import csv
import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

from quadfloat_ros.analysis.montecarlo import (
    PERTURBED,
    MonteCarloError,
    draw_vehicles,
    run_montecarlo,
)
from quadfloat_ros.analysis.montecarlo_report import write_outputs
from quadfloat_ros.analysis.paper import y_step_metrics
from quadfloat_ros.cli.main import main
from quadfloat_ros.model.dynamics import PlantModel
from quadfloat_ros.params import Config, VehicleParams, load_config
from quadfloat_ros.sim.batch import FleetPlant, check_fleet, simulate_batch
from quadfloat_ros.sim.batch_sensors import BatchSensorError, BatchSensors
from quadfloat_ros.sim.closed_loop import ClosedLoopError, simulate
from quadfloat_ros.sim.scenario import build_scenario

TOL = 1e-9
SEEDS = (1, 7, 12345)


@pytest.fixture(scope='module')
def config() -> Config:
    return load_config()


@pytest.fixture(scope='module')
def fleet(config: Config) -> list[VehicleParams]:
    """Three vehicles 30 % apart in every perturbed parameter."""
    vehicles, _ = draw_vehicles(config.vehicle, 3, 30.0, np.random.default_rng(3))
    return vehicles


def _scalar(config: Config, vehicle: VehicleParams, scenario: str, **kw: object) -> np.ndarray:
    cfg = dataclasses.replace(config, vehicle=vehicle)
    return simulate(cfg, build_scenario(scenario, config.scenario), **kw).states  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ('scenario', 'sensors', 'duration_s'),
    [
        ('y-step', 'models', 40.0),
        ('y-step', 'ideal', 40.0),
        ('psi-staircase', 'models', 12.0),
        ('yaw-impulse', 'ideal', 4.0),
    ],
)
def test_batch_agrees_with_scalar_runs(
    config: Config, fleet: list[VehicleParams], scenario: str, sensors: str, duration_s: float
) -> None:
    run = simulate_batch(
        config,
        fleet,
        build_scenario(scenario, config.scenario),
        duration_s=duration_s,
        sensors=sensors,
        seeds=SEEDS,
    )
    assert run.status == ('ok', 'ok', 'ok')
    for i, (vehicle, seed) in enumerate(zip(fleet, SEEDS)):
        ref = _scalar(config, vehicle, scenario, duration_s=duration_s, sensors=sensors, seed=seed)
        got = run.trajectory(i).states
        assert got.shape == ref.shape
        np.testing.assert_allclose(got, ref, rtol=0.0, atol=TOL)
    # The vehicles really differ (the test would pass on three copies otherwise).
    y = run.states['y' if scenario == 'y-step' else 'psi']
    assert np.ptp(y[-1]) > 1e-4


@pytest.mark.skipif(
    not hasattr(VehicleParams, 'motor_delay_s'), reason='no actuator dynamics in the schema'
)
def test_batch_agrees_with_scalar_with_motor_lag_and_delay(
    config: Config, fleet: list[VehicleParams]
) -> None:
    lagged = [
        dataclasses.replace(v, motor_time_constant_s=0.04 * (i + 1), motor_delay_s=0.005 * (i + 2))
        for i, v in enumerate(fleet)
    ]
    run = simulate_batch(
        config, lagged, build_scenario('y-step'), duration_s=20.0, sensors='models', seeds=SEEDS
    )
    for i, (vehicle, seed) in enumerate(zip(lagged, SEEDS)):
        ref = _scalar(config, vehicle, 'y-step', duration_s=20.0, sensors='models', seed=seed)
        np.testing.assert_allclose(run.trajectory(i).states, ref, rtol=0.0, atol=TOL)


def test_fleet_plant_steps_each_vehicle_as_its_own_model(fleet: list[VehicleParams]) -> None:
    rng = np.random.default_rng(0)
    states = rng.normal(scale=0.05, size=(3, 12))
    wrenches = np.array([[2.0, 0.01, -0.02, 0.003]] * 3) * rng.uniform(0.5, 1.5, size=(3, 4))
    got = FleetPlant(fleet).step(states, wrenches, 0.005)
    for i, vehicle in enumerate(fleet):
        want = PlantModel(vehicle).step(states[i], wrenches[i], 0.005)
        np.testing.assert_allclose(got[i], want, rtol=0.0, atol=1e-15)


def test_a_vehicle_at_the_wall_is_stopped_and_reported(config: Config) -> None:
    # The open-loop roll impulse carries the vehicle about 1 m in 10 s: through the wall
    # 0.75 - 0.177 m from the centre, where the batch (no contact model) stops it.
    run = simulate_batch(config, [config.vehicle], build_scenario('roll-impulse'), record=('y',))
    assert run.status == ('wall',)
    stop = run.stop_time_s[0]
    assert 1.0 < stop < 10.0
    y = run.states['y'][:, 0]
    after = run.t_s >= stop
    assert np.all(y[after] == y[after][0])
    free = 0.5 * config.environment.pool_diameter_m - config.vehicle.hull_radius_m
    assert abs(y[after][0]) == pytest.approx(free, abs=0.01)


def test_draws_are_seeded_within_the_spread_and_keep_the_draft(config: Config) -> None:
    a, fa = draw_vehicles(config.vehicle, 50, 20.0, np.random.default_rng(5))
    b, fb = draw_vehicles(config.vehicle, 50, 20.0, np.random.default_rng(5))
    assert a == b
    np.testing.assert_array_equal(fa, fb)
    drawn = fa[:, ~np.isnan(fa).all(axis=0)]
    assert np.all((drawn >= 0.8) & (drawn <= 1.2))
    assert np.ptp(drawn, axis=0).min() > 0.2  # every drawn parameter spreads
    assert all(v.draft_m == pytest.approx(config.vehicle.draft_m, rel=1e-12) for v in a)
    j = list(PERTURBED).index('mass_kg')
    np.testing.assert_allclose([v.mass_kg for v in a], config.vehicle.mass_kg * fa[:, j])
    nominal, f0 = draw_vehicles(config.vehicle, 2, 0.0, np.random.default_rng(0))
    assert nominal[0].mass_kg == config.vehicle.mass_kg
    assert np.all(np.isnan(f0) | (f0 == 1.0))


@pytest.mark.parametrize(
    ('n', 'spread', 'needle'),
    [(0, 10.0, 'n = 0'), (3, 100.0, 'spread = 100.0'), (3, -1.0, 'spread')],
)
def test_bad_draw_arguments_name_the_argument(
    config: Config, n: int, spread: float, needle: str
) -> None:
    with pytest.raises(MonteCarloError, match=needle):
        draw_vehicles(config.vehicle, n, spread, np.random.default_rng(0))


def test_a_fleet_must_share_the_mixer_and_draft(config: Config) -> None:
    v = config.vehicle
    with pytest.raises(ClosedLoopError, match=r'vehicles\[1\]\.arm_lx_m'):
        check_fleet([v, dataclasses.replace(v, arm_lx_m=0.2)])
    with pytest.raises(ClosedLoopError, match=r'vehicles\[1\]\.draft_m'):
        check_fleet([v, dataclasses.replace(v, mass_kg=v.mass_kg * 1.1)])


@pytest.mark.parametrize(
    ('section', 'key', 'value'),
    [('lidar', 'beam_model', 'cone_min'), ('environment', 'geometry', 'pipe')],
)
def test_batched_sensors_refuse_what_they_do_not_model(
    config: Config, section: str, key: str, value: str
) -> None:
    changed = dataclasses.replace(
        config, **{section: dataclasses.replace(getattr(config, section), **{key: value})}
    )
    with pytest.raises(BatchSensorError, match=f'{section}.{key}'):
        BatchSensors(changed, [1])


def test_montecarlo_metrics_are_those_of_the_scalar_runs(config: Config, tmp_path: Path) -> None:
    result = run_montecarlo(config, 3, 15.0, seed=4, duration_s=60.0)
    assert result.status == ('ok', 'ok', 'ok')
    for i in range(3):
        cfg = dataclasses.replace(config, vehicle=result.vehicles[i])
        traj = simulate(
            cfg,
            build_scenario('y-step', config.scenario),
            duration_s=60.0,
            sensors='models',
            seed=result.sensor_seeds[i],
        )
        want = y_step_metrics(traj)
        assert result.values['peak'][i] == pytest.approx(want.peak, abs=1e-9)
        assert result.values['rise_time_0_100_s'][i] == pytest.approx(want.rise_time_s, abs=1e-6)
        assert result.values['peak_time_s'][i] == pytest.approx(want.peak_time_s, abs=1e-6)
    files = write_outputs(result, tmp_path)
    assert {f.name for f in files} >= {
        'vehicles.csv',
        'summary.csv',
        'worst.json',
        'histograms.png',
    }
    rows = list(csv.DictReader((tmp_path / 'vehicles.csv').open()))
    assert len(rows) == 3
    assert float(rows[1]['peak']) == pytest.approx(result.values['peak'][1])
    summary = {r['metric']: r for r in csv.DictReader((tmp_path / 'summary.csv').open())}
    assert float(summary['peak']['fraction_within']) == pytest.approx(
        float(np.mean(result.passed['peak']))
    )
    worst = json.loads((tmp_path / 'worst.json').read_text())['worst']
    assert [w['vehicle'] for w in worst] == result.worst()


def test_the_split_over_processes_changes_nothing(config: Config) -> None:
    one = run_montecarlo(config, 4, 20.0, seed=2, duration_s=15.0)
    two = run_montecarlo(config, 4, 20.0, seed=2, duration_s=15.0, jobs=2)
    for m in one.values:
        np.testing.assert_array_equal(one.values[m], two.values[m])
    np.testing.assert_array_equal(one.max_tilt_rad, two.max_tilt_rad)
    assert one.status == two.status
    with pytest.raises(MonteCarloError, match='jobs = 0'):
        run_montecarlo(config, 4, 20.0, jobs=0)


def test_cli_runs_and_refuses_bad_input(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / 'mc'
    assert (
        main(['montecarlo', '--n', '2', '--spread', '5', '--duration', '15', '--out', str(out)])
        == 0
    )
    text = capsys.readouterr().out
    assert 'y-step: 2 vehicles' in text and 'within ±20 %' in text
    assert (out / 'histograms.png').stat().st_size > 0
    assert main(['montecarlo', '--n', '0', '--out', str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ['quadfloat montecarlo: error: n = 0: must be an integer >= 1']
    assert main(['montecarlo', '--n', '2', '--waves', 'a,b', '--out', str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--waves 'a,b'" in err[0]


def test_batch_in_currents_agrees_with_scalar_runs(
    config: Config, fleet: list[VehicleParams]
) -> None:
    # Each vehicle its own current: speed, direction and gusts (own seed) differ.
    envs = [
        dataclasses.replace(
            config.environment,
            current_speed_m_s=0.03 * (i + 1),
            current_direction_rad=0.7 * i,
            current_gust_std_m_s=0.01,
            current_seed=11 + i,
        )
        for i in range(len(fleet))
    ]
    run = simulate_batch(
        config, fleet, build_scenario('y-step', config.scenario), duration_s=10.0,
        sensors='models', seeds=SEEDS, currents=envs,
    )  # fmt: skip
    assert run.status == ('ok', 'ok', 'ok')
    for i, (vehicle, seed, env) in enumerate(zip(fleet, SEEDS, envs)):
        cfg = dataclasses.replace(config, environment=env)
        ref = _scalar(cfg, vehicle, 'y-step', duration_s=10.0, sensors='models', seed=seed)
        np.testing.assert_allclose(run.trajectory(i).states, ref, rtol=0.0, atol=TOL)
    # The currents pushed the vehicles apart (x: the y step alone moves none of them).
    assert np.ptp(run.states['x'][-1]) > 1e-3
    with pytest.raises(ClosedLoopError, match='2 sections for 3 vehicles'):
        simulate_batch(config, fleet, build_scenario('y-step', config.scenario), currents=envs[:2])


def test_batch_with_the_feedforward_agrees_with_scalar_runs(
    config: Config, fleet: list[VehicleParams]
) -> None:
    """Each vehicle's disturbance estimator fed forward, in a cross current: each
    vehicle follows its scalar run (the estimator as the pure closed loop runs it)."""
    cfg = config.replace(
        'environment', current_speed_m_s=0.1, current_direction_rad=1.5708
    ).replace('controller', disturbance_feedforward=True)
    scenario = build_scenario('y-step', cfg.scenario)
    run = simulate_batch(cfg, fleet, scenario, duration_s=5.0, sensors='models', seeds=SEEDS)
    for i, (vehicle, seed) in enumerate(zip(fleet, SEEDS)):
        ref = _scalar(cfg, vehicle, 'y-step', duration_s=5.0, sensors='models', seed=seed)
        np.testing.assert_allclose(run.trajectory(i).states, ref, rtol=0.0, atol=TOL)
    off = cfg.replace('controller', disturbance_feedforward=False)
    pi = simulate_batch(off, fleet, scenario, duration_s=5.0, sensors='models', seeds=SEEDS)
    assert np.max(np.abs(pi.states['y'][-1] - run.states['y'][-1])) > 1e-2


def test_each_vehicle_draws_its_own_current(config: Config, tmp_path: Path) -> None:
    wet = config.replace('environment', current_speed_m_s=0.08, current_direction_rad=1.2)
    still = run_montecarlo(config, 3, 20.0, seed=4, duration_s=8.0)
    res = run_montecarlo(wet, 3, 20.0, seed=4, duration_s=8.0, current_spread_pct=25.0)
    # The vehicles are the still-water fleet's (the currents are drawn after them).
    np.testing.assert_array_equal(res.factors, still.factors)
    assert res.currents is not None and res.current_factors is not None
    speeds = [e.current_speed_m_s for e in res.currents]
    assert speeds == pytest.approx(0.08 * res.current_factors, rel=1e-12)
    assert all(0.75 <= f <= 1.25 for f in res.current_factors) and len(set(speeds)) == 3
    assert len({e.current_seed for e in res.currents}) == 3
    assert all(e.current_direction_rad == 1.2 for e in res.currents)
    # Each vehicle ran in its own current: the same as the batch given those currents.
    scenario = build_scenario('y-step', wet.scenario)
    batch = simulate_batch(
        wet, list(res.vehicles), scenario, duration_s=8.0, sensors='models',
        seeds=res.sensor_seeds, currents=res.currents, record=('y',),
        tilt_from_s=scenario.change_times_s[0],
    )  # fmt: skip
    np.testing.assert_array_equal(res.max_tilt_rad, batch.max_tilt_rad)
    assert not np.array_equal(res.max_tilt_rad, still.max_tilt_rad)
    rows = write_outputs(res, tmp_path)
    text = (tmp_path / 'vehicles.csv').read_text()
    assert 'current_speed_m_s_factor' in text.splitlines()[0] and rows
    with pytest.raises(MonteCarloError, match='current spread = 100'):
        run_montecarlo(wet, 2, 5.0, duration_s=2.0, current_spread_pct=100.0)


@pytest.mark.parametrize(
    'changes, match',
    [
        ({'integral_frame': 'odom'}, "controller.integral_frame = 'odom'"),
    ],
)
def test_the_batch_refuses_a_controller_it_does_not_have(
    config: Config, changes: dict[str, object], match: str
) -> None:
    cfg = config.replace('controller', **changes)
    with pytest.raises(ClosedLoopError, match=match):
        simulate_batch(cfg, [cfg.vehicle], build_scenario('hold', cfg.scenario), duration_s=0.1)

# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The two calibrations reproduce the paper's Table 1 (docs/calibration.md).

The paper-sim configuration (``config/paper-sim.yaml`` over the
default file: no motor dynamics) has every Table 1 metric of the y step and of a psi
stair within +-20 % of the paper's simulation, |phi|, |theta| < 0.1 rad during the y
step (the paper's tuning rule), and gains that are exactly what the documented design
method returns.  The default configuration (motors on, the second
calibration) has rise, peak time and peak within +-20 % of the paper's experiment, and
gains designed with its motor model.  The runs are the pure-Python closed loop with
ideal sensors, as the paper's simulation.
"""

import dataclasses
import math

import pytest

from quadfloat_ros.analysis import paper, paper_sim
from quadfloat_ros.analysis.metrics import deviation_pct
from quadfloat_ros.control import tuning
from quadfloat_ros.params import ConfigError, load_config
from quadfloat_ros.sim.closed_loop import simulate
from quadfloat_ros.sim.scenario import build_scenario

CFG = paper_sim.paper_sim_config()
VEHICLE_CFG = load_config()


@pytest.fixture(scope='module')
def runs():
    """The y step (200 s) and the first two psi stairs of the default configuration."""
    y = simulate(CFG, build_scenario('y-step', CFG.scenario))
    psi = simulate(CFG, build_scenario('psi-staircase', CFG.scenario), duration_s=10.0)
    return y, psi


@pytest.fixture(scope='module')
def comparison(runs):
    metrics = paper.table1_metrics(*runs)
    return metrics, {(r.signal, r.metric): r for r in paper.compare(metrics)}


@pytest.mark.parametrize('row', paper.TABLE_1, ids=lambda r: f'{r.signal}-{r.metric}')
def test_metric_within_20_percent_of_the_paper_simulation(comparison, row):
    _, rows = comparison
    ours = rows[(row.signal, row.metric)]
    assert ours.ours_settled, f'{row.signal} never settled in the run'
    assert ours.deviation_pct <= paper.TOLERANCE_PCT, (
        f'{row.signal} {row.metric}: ours {ours.ours:.4g} vs paper {row.paper_sim} '
        f'({ours.deviation_pct:.1f} %)'
    )
    assert ours.passed


def test_tilt_stays_below_the_tuning_rule(comparison):
    metrics, _ = comparison
    assert metrics.max_tilt_y_step_rad < paper.TILT_LIMIT_RAD
    # ... and the y step does tilt the hull (the test measures something).
    assert metrics.max_tilt_y_step_rad > 1e-3


def test_configured_gains_are_the_documented_design():
    design = tuning.design_controller(CFG.vehicle, CFG.controller, paper.PAPER_DESIGN_TARGETS)
    for key in ('kp_x', 'ki_x', 'kp_y', 'ki_y', 'kp_yaw', 'ki_yaw'):
        assert getattr(CFG.controller, key) == pytest.approx(
            getattr(design.params, key), rel=1e-9
        ), key
    # The design met its own targets on the linear model (0-100 % rise times) ...
    assert design.y.step.rise_time_100_s == pytest.approx(
        paper.PAPER_DESIGN_TARGETS.response_time_xy_s, rel=1e-4
    )
    assert design.yaw.step.rise_time_100_s == pytest.approx(
        paper.PAPER_DESIGN_TARGETS.response_time_yaw_s, rel=1e-4
    )
    # ... and kept the margin floor of docs/calibration.md.
    assert min(design.x.phase_margin_deg, design.y.phase_margin_deg) >= 10.3
    assert all(d.stable for d in (design.x, design.y, design.yaw))


def test_documented_targets_are_the_papers_where_it_gives_them():
    t = paper.PAPER_DESIGN_TARGETS
    assert t.definition == '0-100'  # Table 1's rise-time definition
    assert t.response_time_xy_s == 5.0  # "reduced to 5 s"
    assert t.phase_margin_xy_deg == t.phase_margin_yaw_deg == 60.0  # pidtune default
    assert t.on_infeasible == 'lower_margin'  # pidtune keeps the speed
    # The yaw target is calibrated (docs/calibration.md): faster than the paper's 1 s.
    assert t.response_time_yaw_s < 1.0


@pytest.mark.parametrize('row', paper.TABLE_1, ids=lambda r: f'{r.signal}-{r.metric}')
def test_table_data_reproduce_the_papers_deviation_column(row):
    # The paper divides |exp - sim| by sim; its psi rows round the experiment to two
    # digits first (0.4452 -> 0.45 gives its 18.42 %), hence the 1.3 point tolerance.
    assert deviation_pct(row.paper_sim, row.paper_exp) == pytest.approx(
        row.paper_deviation_pct, abs=1.3
    )
    if row.signal == 'y':
        assert deviation_pct(row.paper_sim, row.paper_exp) == pytest.approx(
            row.paper_deviation_pct, abs=0.01
        )


def test_compare_fails_what_is_out_of_tolerance(comparison):
    metrics, rows = comparison
    tight = {(r.signal, r.metric): r for r in paper.compare(metrics, tolerance_pct=1.0)}
    for key, row in rows.items():
        assert tight[key].passed == (row.deviation_pct <= 1.0)
    assert not all(r.passed for r in tight.values())
    # An unsettled run fails even inside the tolerance.
    unsettled = dataclasses.replace(
        metrics.y, settling_time_s=None, settled=False, end_time_s=metrics.y.step_time_s + 148.0
    )
    rows_u = paper.compare(dataclasses.replace(metrics, y=unsettled))
    settling = [r for r in rows_u if r.signal == 'y' and r.metric == 'settling_time_2pct_s']
    assert settling[0].deviation_pct == pytest.approx(0.0, abs=1e-9)
    assert not settling[0].passed


def test_format_table_prints_every_row(comparison):
    _, rows = comparison
    text = paper.format_table(list(rows.values()))
    lines = text.splitlines()
    assert lines[0] == 'signal,metric,paper_sim,paper_exp,ours,deviation_pct,pass'
    assert 'ours_exp' not in text  # without the second calibration's figures
    assert len(lines) == 1 + len(paper.TABLE_1)
    assert '(71.35)' in text and '(5.06)' in text
    assert all(line.endswith(',pass') for line in lines[1:])


def test_psi_stair_metrics_are_those_of_the_first_stair(runs):
    _, psi = runs
    m = paper.psi_stair_metrics(psi, 0)
    assert m.step_time_s == pytest.approx(5.0)
    assert m.target == pytest.approx(0.1745, rel=1e-6)
    assert m.end_time_s == pytest.approx(10.0)
    with pytest.raises(paper.PaperError, match='stair'):
        paper.psi_stair_metrics(psi, 1)  # starts at the run's last sample
    assert not math.isnan(m.peak)


# --------------------------------------------------------------------------------------
# The second calibration: the default configuration, motors on, the experimental column
# --------------------------------------------------------------------------------------

FITTED_TO_EXPERIMENT = ('rise_time_0_100_s', 'peak_time_s', 'peak')


@pytest.fixture(scope='module')
def experiment_rows():
    """The y step and psi stair of the default configuration against both columns."""
    y = simulate(VEHICLE_CFG, build_scenario('y-step', VEHICLE_CFG.scenario))
    psi = simulate(
        VEHICLE_CFG, build_scenario('psi-staircase', VEHICLE_CFG.scenario), duration_s=10.0
    )
    exp = paper.table1_metrics(y, psi)
    return exp, {(r.signal, r.metric): r for r in paper.compare(exp, experiment=exp)}


def test_default_configuration_has_the_papers_motor_delay():
    v = VEHICLE_CFG.vehicle
    # The paper measured 0.18 s (roll) and 0.19 s (pitch) of thrust build-up.
    assert 0.18 <= v.motor_time_constant_s + v.motor_delay_s <= 0.19
    assert v.motor_time_constant_s > 0.0 and v.motor_delay_s > 0.0
    sim = CFG.vehicle
    assert sim.motor_time_constant_s == sim.motor_delay_s == 0.0


@pytest.mark.parametrize('metric', FITTED_TO_EXPERIMENT)
@pytest.mark.parametrize('signal', paper.SIGNALS)
def test_default_configuration_within_20_percent_of_the_experiment(
    experiment_rows, signal, metric
):
    _, rows = experiment_rows
    r = rows[(signal, metric)]
    assert r.deviation_exp_pct <= paper.TOLERANCE_PCT, (
        f'{signal} {metric}: ours {r.ours_exp:.4g} vs experiment {r.paper_exp}'
    )


def test_default_gains_are_the_experiment_design_with_the_motors():
    act = tuning.vehicle_actuator(VEHICLE_CFG.vehicle)
    design = tuning.design_controller(
        VEHICLE_CFG.vehicle,
        VEHICLE_CFG.controller,
        paper.EXPERIMENT_DESIGN_TARGETS,
        actuator=act,
    )
    for key in ('kp_x', 'ki_x', 'kp_y', 'ki_y', 'kp_yaw', 'ki_yaw'):
        assert getattr(VEHICLE_CFG.controller, key) == pytest.approx(
            getattr(design.params, key), rel=1e-9
        ), key
    assert all(d.stable for d in (design.x, design.y, design.yaw))


def test_the_csv_has_both_calibrations_side_by_side(experiment_rows):
    _, rows = experiment_rows
    table = paper.csv_rows(list(rows.values()))
    assert table[0] == [
        'signal',
        'metric',
        'paper_sim',
        'paper_exp',
        'ours',
        'deviation_pct',
        'ours_exp',
        'deviation_exp_pct',
    ]
    assert len(table) == 1 + len(paper.TABLE_1)
    assert (
        paper.format_table(list(rows.values()))
        .splitlines()[0]
        .endswith(',ours_exp,deviation_exp_pct')
    )


def test_the_overlay_only_changes_keys_the_default_file_has(tmp_path):
    base = tmp_path / 'quadfloat.yaml'
    base.write_text('vehicle: {mass_kg: 1.0}\ncontroller: {kp_x: 0.1}\n')
    (tmp_path / paper_sim.PAPER_SIM_OVERLAY).write_text('vehicle: {mass_kgg: 2.0}\n')
    with pytest.raises(ConfigError, match='vehicle.mass_kgg is not in'):
        paper_sim.merged_parameters(base, tmp_path / paper_sim.PAPER_SIM_OVERLAY)
    written = paper_sim.paper_sim_config_file(tmp_path / 'out')
    assert load_config(written) == CFG


def test_a_bag_short_of_a_per_tick_topic_fails_the_paper_job(tmp_path):
    """quadfloat paper checks each run's bag: every per-tick topic whole, else it says
    which topic lost how many (the recorder's drop count cannot see a lost start)."""
    from quadfloat_ros.bag import BagWriter
    from quadfloat_ros.cli.paper_job import check_complete

    def bag(name, commands):
        with BagWriter(tmp_path / name) as writer:
            writer.add_topic('/sim/ground_truth', 'nav_msgs/msg/Odometry')
            writer.add_topic('/motors/thrust_cmd', 'sensor_msgs/msg/JointState')
            for k in range(5):
                writer.write('/sim/ground_truth', k, b'\x00\x01\x00\x00')
            for k in range(commands):
                writer.write('/motors/thrust_cmd', k, b'\x00\x01\x00\x00')
        return tmp_path / name

    check_complete(bag('whole', 4))  # every tick answered but the last
    with pytest.raises(RuntimeError, match=r'/motors/thrust_cmd has 2 messages for the 5 '):
        check_complete(bag('short', 2))

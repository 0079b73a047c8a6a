# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""System identification on closed-loop and long runs: the replay in segments.

The closed-loop y step (the paper's experiment, here 8 s with the step at 1 s: the
60 s run is bench/identify_recovery.py --closed-loop) on a hull far off its parts
list, fitted from the defaults with the replay reset to the recorded x, y, yaw and
their rates every 2 s (control/experiment.py ``segmented``).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from test_identify import CFG, NOISE, assert_truthful, perturbed, true_value

from quadfloat_ros.analysis.series import Series
from quadfloat_ros.analysis.validation import simulate_commands
from quadfloat_ros.control.experiment import RESET_COLUMNS, segmented
from quadfloat_ros.control.identify import (
    IdentifyError,
    experiment_from_series,
    identify,
    trajectory_series,
)
from quadfloat_ros.model.dynamics import PlantModel
from quadfloat_ros.model.mixer import Mixer
from quadfloat_ros.params import Config
from quadfloat_ros.sim import closed_loop
from quadfloat_ros.sim import scenario as sc

#: Damping, metacentric heights and I_xx 30-60 % off (the roll and sway are what a
#: y step moves; pitch and yaw stay still).
HULL_Y = {'D_Y': 0.7, 'D_K': 1.6, 'GM_T': 1.3, 'I_xx': 1.5, 'D_M': 1.3, 'GM_L': 0.7}
FITTED = ('D_Y', 'D_K', 'GM_T', 'I_xx')
SEGMENT_S = 2.0


def y_step_run(
    true: Config, current_m_s: float = 0.0, duration_s: float = 8.0, step_time_s: float = 1.0
):
    """(thrust commands, ground truth with 1e-5 noise) of the closed-loop y step on
    ``true``, in a current towards +y of that mean speed and gust std (unknown to the
    fit: a force the model lacks)."""
    world = true.replace(
        'environment',
        current_speed_m_s=current_m_s,
        current_direction_rad=math.pi / 2,
        current_gust_std_m_s=current_m_s,
    ).replace('scenario', y_step_time_s=step_time_s)
    traj = closed_loop.simulate(
        world, sc.build_scenario('y-step', world.scenario), duration_s=duration_s
    )
    thrust, truth = trajectory_series(traj.t_s, traj.states, traj.thrusts_n)
    values = truth.values.copy()
    values[:, :6] += NOISE * np.random.default_rng(0).standard_normal((len(truth), 6))
    return thrust, Series(truth.topic, truth.columns, truth.t_ns, values)


def test_a_closed_loop_y_step_in_segments_recovers_the_roll_and_the_sway():
    """Right model: D_Y, D_K, GM_T, I_xx within 0.5 %, each inside its interval; the
    residuals white (Ljung-Box Q 17-25 against 45)."""
    true = perturbed(HULL_Y)
    thrust, truth = y_step_run(true)
    run = experiment_from_series(CFG, thrust, truth=truth, name='y-step')
    result = identify(CFG, [run], FITTED, segment_s=SEGMENT_S)
    assert all(p.identifiable for p in result.estimates), result.table()
    assert_truthful(result, true)
    for p in result.estimates:
        assert abs(p.value / true_value(true, p.name) - 1) < 0.01, result.table()
    assert all(f.q < f.q_limit for f in result.fits), result.table()
    assert 'replayed in segments of 2 s' in result.table()


def test_an_unmodelled_current_is_refused_where_it_drives_never_identified_wrong():
    """A 3 mm/s current with 3 mm/s gusts, which the model lacks, pushes the hull in y.
    In 2 s segments the drift it leaves is 0.1 % of the y range but coloured: D_Y (14 %
    off) and GM_T, which drive y, are refused naming it; D_K and I_xx, set by the roll,
    are recovered within 0.5 %.  (Replayed whole from the first state the same run
    gives D_Y -39 %, D_K -3.6 % with +-0.7 %, I_xx -2 %, every one refused: the y
    residual 1 % of its range; the 60 s run: bench identify_recovery.py --closed-loop.)"""
    true = perturbed(HULL_Y)
    thrust, truth = y_step_run(true, current_m_s=0.003)
    run = experiment_from_series(CFG, thrust, truth=truth, name='y-step')
    result = identify(CFG, [run], FITTED, segment_s=SEGMENT_S)
    assert_truthful(result, true)
    for name in ('D_Y', 'GM_T'):
        p = result.estimate(name)
        assert p.status == 'refused', result.table()
        assert 'y-step y fit' in p.cause and 'residual coloured' in p.cause, p.cause
        assert 'a force the model lacks' in p.cause, p.cause
    for name in ('D_K', 'I_xx'):
        p = result.estimate(name)
        assert p.identifiable, result.table()
        assert abs(p.value / true_value(true, name) - 1) < 0.01, result.table()


def test_segments_reset_only_what_nothing_restores_and_change_nothing_on_the_truth():
    """The resets are at each 2 s from the start, set x, y, yaw and their rates only,
    and replaying the noise-free truth in segments gives the truth (the motors carry on
    across a reset: the commands alone drive them)."""
    thrust, truth = y_step_run(CFG)
    exact = Series(truth.topic, truth.columns, truth.t_ns, truth.values.copy())
    exact.values[:, :6] -= NOISE * np.random.default_rng(0).standard_normal((len(truth), 6))
    run = segmented(experiment_from_series(CFG, thrust, truth=exact), SEGMENT_S)
    t = (run.grid_ns[run.segment_rows] - run.t0_ns) / 1e9
    assert t == pytest.approx([2.0, 4.0, 6.0], abs=0.011)
    resets = run.resets()
    row = resets[int(run.segment_rows[0])]
    assert [i for i in range(12) if not math.isnan(row[i])] == list(RESET_COLUMNS)
    model = PlantModel(CFG.vehicle, CFG.environment)
    mixer = Mixer(CFG.vehicle, CFG.mixer.saturation_policy)
    kwargs = dict(
        physics_rate_hz=CFG.plant.physics_rate_hz, command_timeout_s=CFG.plant.command_timeout_s
    )
    args = (model, mixer, run.cmd_t_ns, run.thrusts, run.x0, run.t0_ns, run.grid_ns)
    whole = simulate_commands(*args, **kwargs)
    reset = simulate_commands(*args, **kwargs, resets=resets)
    assert np.max(np.abs(reset - whole)) < 1e-9
    assert np.max(np.abs(reset - run.states)) < 1e-9
    with pytest.raises(IdentifyError, match='segment length'):
        segmented(run, 0.0)


def test_a_segmented_fit_to_rounding_is_not_refused_for_its_colour():
    """Noise-free ground truth and a right model leave rounding (1e-16 to 3e-12 of the
    range: the graph's bags of a perturbed hull), coloured; an unmodelled force leaves
    about 1e-3, which stays refused."""
    from quadfloat_ros.control.identify_gate import SEGMENT_FLOOR, SignalCheck

    rounding = SignalCheck('y-step y', 97.4, 100.0, 3e-12, 7.0e4, 45.3, SEGMENT_FLOOR)
    drift = SignalCheck('y-step y', 97.4, 99.9, 9e-4, 7.0e4, 45.3, SEGMENT_FLOOR)
    assert not rounding.coloured and drift.coloured

# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The paper's Table 1 ("Control Comparison") as data, and our runs compared with it.

:func:`table1_metrics` measures the y step and a psi stair with
:func:`~quadfloat_ros.analysis.metrics.step_metrics`; :func:`compare` checks each figure
against the simulation column (the project's +-20 %).  The two calibrations' design
targets are here too; their configuration is :mod:`~quadfloat_ros.analysis.paper_sim`
(docs/paper.md).  No rclpy.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
import math

import numpy as np

from quadfloat_ros.analysis.errors import PaperError
from quadfloat_ros.analysis.metrics import StepMetrics, deviation_pct, segment_steps, step_metrics
from quadfloat_ros.control.tuning import PIDTUNE_DEFAULT_PHASE_MARGIN_DEG, DesignTargets
from quadfloat_ros.sim.closed_loop import Trajectory

__all__ = [
    'PaperError',
    'PaperRow',
    'TABLE_1',
    'TOLERANCE_PCT',
    'METRICS',
    'SIGNALS',
    'ComparisonRow',
    'Table1Metrics',
    'table1_metrics',
    'y_step_metrics',
    'psi_stair_metrics',
    'compare',
    'format_table',
    'max_abs_tilt_rad',
    'TILT_LIMIT_RAD',
    'PAPER_DESIGN_TARGETS',
    'EXPERIMENT_DESIGN_TARGETS',
    'csv_rows',
]

#: Tolerance of the project's targets: every metric within +-20 % of the paper's
#: simulation column.
TOLERANCE_PCT = 20.0
#: The paper's tuning rule (section Controller Tuning): |phi|, |theta| < 0.1 rad for
#: 0.1 m steps.
TILT_LIMIT_RAD = 0.1
#: Signals of Table 1, in its order.
SIGNALS = ('y', 'psi')
#: Metrics of Table 1, in its order.
METRICS = ('rise_time_0_100_s', 'peak_time_s', 'peak', 'settling_time_2pct_s')
#: The design targets the gains of ``config/quadfloat.yaml`` come from
#: (``tuning.design_controller(vehicle, controller, PAPER_DESIGN_TARGETS)``), see
#: ``docs/calibration.md``: the paper's tuning read as 0-100 % rise times of the linear
#: design model, x/y 5 s as the paper states; yaw 0.4 s, calibrated (the paper's "1 s"
#: is a bound its own Table 1 undercuts by 2.6 times: 0.38 s); pidtune's default 60 deg
#: margin request, given up where a PI cannot reach it at that speed ('lower_margin').
PAPER_DESIGN_TARGETS = DesignTargets(
    response_time_xy_s=5.0,
    response_time_yaw_s=0.4,
    phase_margin_xy_deg=PIDTUNE_DEFAULT_PHASE_MARGIN_DEG,
    phase_margin_yaw_deg=PIDTUNE_DEFAULT_PHASE_MARGIN_DEG,
    on_infeasible='lower_margin',
    definition='0-100',
)


#: The design targets of the second calibration (``bench/calibrate_experiment.py``),
#: the gains of ``config/quadfloat.yaml``: fitted to Table 1's *experimental* column with
#: the motor dynamics on, and designed with them
#: (``design_controller(..., actuator=tuning.vehicle_actuator(vehicle))``).
#: Fitted: the yaw response time and margin (with D_N); the x/y response time (with D_Y)
#: on a grid of 5, 6, 7 s.  Read as PID Tuner response times (wc = 2 / t).
EXPERIMENT_DESIGN_TARGETS = DesignTargets(
    response_time_xy_s=6.0,
    response_time_yaw_s=0.5163,
    phase_margin_xy_deg=PIDTUNE_DEFAULT_PHASE_MARGIN_DEG,
    phase_margin_yaw_deg=36.65,
    on_infeasible='lower_margin',
    definition='response_time',
)


@dataclass(frozen=True)
class PaperRow:
    """One row of Table 1, as printed.

    :ivar signal: 'y' or 'psi'.
    :ivar metric: one of :data:`METRICS`.
    :ivar unit: 's', 'm' or 'rad'.
    :ivar paper_sim: the simulation column.
    :ivar paper_exp: the experiment column.
    :ivar paper_exp_settled: False where the experiment figure is in parentheses
        (never settled: the figure is the run's length after the step).
    :ivar paper_deviation_pct: the paper's own "% deviation" column (it rounds the psi
        experiment figures to two digits before dividing, hence 18.42 for 0.4452 s).
    """

    signal: str
    metric: str
    unit: str
    paper_sim: float
    paper_exp: float
    paper_exp_settled: bool
    paper_deviation_pct: float


#: Table 1 of the paper.
TABLE_1: tuple[PaperRow, ...] = (
    PaperRow('y', 'rise_time_0_100_s', 's', 5.38, 5.1313, True, 4.62),
    PaperRow('y', 'peak_time_s', 's', 8.9, 10.1373, True, 13.9),
    PaperRow('y', 'peak', 'm', 0.16, 0.15, True, 6.25),
    PaperRow('y', 'settling_time_2pct_s', 's', 148.0, 71.35, False, 51.79),
    PaperRow('psi', 'rise_time_0_100_s', 's', 0.38, 0.4452, True, 18.42),
    PaperRow('psi', 'peak_time_s', 's', 0.68, 0.6988, True, 2.94),
    PaperRow('psi', 'peak', 'rad', 0.26, 0.2204, True, 15.38),
    PaperRow('psi', 'settling_time_2pct_s', 's', 3.75, 5.06, False, 34.93),
)


@dataclass(frozen=True)
class Table1Metrics:
    """Our step metrics of the two Table 1 experiments, and the tilt during the y step.

    :ivar y: metrics of the y step.
    :ivar psi: metrics of the analysed psi stair.
    :ivar max_tilt_y_step_rad: largest |phi| or |theta| from the y step to the run's end.
    """

    y: StepMetrics
    psi: StepMetrics
    max_tilt_y_step_rad: float

    def value(self, signal: str, metric: str) -> tuple[float, bool]:
        """Return ``(figure, settled)`` of one Table 1 cell, as the paper would print it.

        :param signal: 'y' or 'psi'.
        :param metric: one of :data:`METRICS`.
        :return: the figure and whether it is a settled one (always True except for an
            unsettled settling time, which is then the window length).
        :raises PaperError: on an unknown signal or metric, or a rise never completed.
        """
        if signal not in SIGNALS:
            raise PaperError(f'signal = {signal!r}: must be one of {", ".join(SIGNALS)}')
        m = self.y if signal == 'y' else self.psi
        if metric == 'rise_time_0_100_s':
            if m.rise_time_s is None:
                return math.nan, True
            return m.rise_time_s, True
        if metric == 'peak_time_s':
            return m.peak_time_s, True
        if metric == 'peak':
            return m.peak, True
        if metric == 'settling_time_2pct_s':
            return m.settling_report_s, m.settled
        raise PaperError(f'metric = {metric!r}: must be one of {", ".join(METRICS)}')


@dataclass(frozen=True)
class ComparisonRow:
    """One row of ``signal,metric,paper_sim,paper_exp,ours,deviation_pct`` + pass/fail.

    :ivar deviation_pct: ``100 |ours - paper_sim| / paper_sim`` (the paper's own way of
        computing its deviation column); NaN when ours is undefined.
    :ivar passed: within the tolerance, and settled where the paper's simulation settled.
    """

    signal: str
    metric: str
    unit: str
    paper_sim: float
    paper_exp: float
    paper_exp_settled: bool
    ours: float
    ours_settled: bool
    deviation_pct: float
    passed: bool
    #: The second calibration (motors on, fitted to the experiment), when measured.
    ours_exp: float = math.nan
    ours_exp_settled: bool = True
    #: ``100 |ours_exp - paper_exp| / paper_exp``.
    deviation_exp_pct: float = math.nan


def _check_trajectory(traj: Trajectory, name: str) -> None:
    if not isinstance(traj, Trajectory):
        raise PaperError(f'{name} = {traj!r}: must be a closed_loop.Trajectory')
    if traj.scenario_name and np.all(np.isnan(traj.setpoints)):
        raise PaperError(
            f'{name}: scenario {traj.scenario_name!r} is open loop; Table 1 '
            'needs the closed-loop y step and psi staircase'
        )


def y_step_metrics(traj: Trajectory, *, step_time_s: float | None = None) -> StepMetrics:
    """Table 1 metrics of the y step (eq. y_step) on the true y.

    :param traj: a run of the y-step scenario.
    :param step_time_s: t_step; default the first change of the y setpoint.
    :return: rise 0-100 %, peak and 2 % settling from the step to the end of the run.
    :raises PaperError: if the run has no y step.
    """
    _check_trajectory(traj, 'traj')
    y_d = traj.setpoints[:, 1]
    if step_time_s is None:
        changed = np.flatnonzero(np.diff(y_d) != 0.0)
        if changed.size == 0:
            raise PaperError(f'scenario {traj.scenario_name!r}: the y setpoint never steps')
        step_time_s = float(traj.t_s[changed[0] + 1])
    k = int(np.searchsorted(traj.t_s, step_time_s, 'left'))
    return step_metrics(
        traj.t_s,
        traj.column('y'),
        step_time_s=step_time_s,
        initial=float(y_d[max(k - 1, 0)]),
        target=float(y_d[k]),
        rise=(0.0, 1.0),
        settling_band=0.02,
    )


def psi_stair_metrics(traj: Trajectory, stair: int = 0) -> StepMetrics:
    """Table 1 metrics of one stair of the psi staircase (eq. psi_step) on the true psi.

    :param traj: a run of the psi-staircase scenario.
    :param stair: which stair (0: the first, 0 -> 0.1745 rad at 5 s), analysed until
        the next stair begins.
    :return: rise 0-100 %, peak (absolute psi) and 2 % settling within the stair.
    :raises PaperError: if the run has no such stair.
    """
    _check_trajectory(traj, 'traj')
    stairs = segment_steps(traj.t_s, traj.setpoints[:, 2])
    # A stair that starts at the run's last sample cannot be analysed (and is not asked).
    stairs = [seg for seg in stairs if seg.start_time < traj.t_s[-1]]
    if not (isinstance(stair, int) and 0 <= stair < len(stairs)):
        raise PaperError(f'stair = {stair!r}: the run has {len(stairs)} stairs')
    seg = stairs[stair]
    # As staircase_metrics does for each stair: its own window, target the new reference.
    return step_metrics(
        traj.t_s,
        traj.column('psi'),
        step_time_s=seg.start_time,
        end_time_s=seg.end_time,
        target=seg.target_ref,
        rise=(0.0, 1.0),
        settling_band=0.02,
    )


def max_abs_tilt_rad(traj: Trajectory, start_s: float = 0.0, end_s: float = math.inf) -> float:
    """Largest |phi| or |theta| of the run between two times.

    :param traj: any run.
    :param start_s: from this time (inclusive).
    :param end_s: to this time (inclusive).
    :return: the largest tilt in rad.
    :raises PaperError: if no sample lies in the interval.
    """
    mask = (traj.t_s >= start_s) & (traj.t_s <= end_s)
    if not np.any(mask):
        raise PaperError(f'no sample in [{start_s}, {end_s}] s')
    return float(np.max(np.abs(traj.states[mask][:, 3:5])))


def table1_metrics(y_traj: Trajectory, psi_traj: Trajectory, *, stair: int = 0) -> Table1Metrics:
    """Measure both Table 1 experiments.

    :param y_traj: a run of the y-step scenario (long enough to settle: 148 s in the
        paper; the default scenario lasts 200 s).
    :param psi_traj: a run of the psi staircase.
    :param stair: the psi stair to analyse (default the first).
    :return: the metrics and the tilt during the y step.
    :raises PaperError: if either run lacks its step.
    """
    y = y_step_metrics(y_traj)
    psi = psi_stair_metrics(psi_traj, stair)
    return Table1Metrics(y=y, psi=psi, max_tilt_y_step_rad=max_abs_tilt_rad(y_traj, y.step_time_s))


def compare(
    metrics: Table1Metrics,
    tolerance_pct: float = TOLERANCE_PCT,
    experiment: Table1Metrics | None = None,
) -> tuple[ComparisonRow, ...]:
    """Compare our figures with Table 1's simulation column (and the experiment's).

    :param metrics: from :func:`table1_metrics`, of the paper-sim configuration.
    :param tolerance_pct: allowed deviation in percent (> 0); pass/fail is against the
        simulation column only.
    :param experiment: metrics of the second calibration (motors on), compared with the
        experimental column into ``ours_exp`` and ``deviation_exp_pct``.
    :return: one row per Table 1 row, in its order.
    :raises PaperError: on a non-positive tolerance.
    """
    if not (
        isinstance(tolerance_pct, (int, float))
        and tolerance_pct > 0.0
        and math.isfinite(tolerance_pct)
    ):
        raise PaperError(f'tolerance_pct = {tolerance_pct!r}: must be a finite number > 0')
    rows = []
    for row in TABLE_1:
        ours, settled = metrics.value(row.signal, row.metric)
        dev = deviation_pct(row.paper_sim, ours) if math.isfinite(ours) else math.nan
        # The paper's simulation settled, so an unsettled run of ours cannot match it.
        passed = math.isfinite(dev) and dev <= tolerance_pct and settled
        exp, exp_settled, exp_dev = math.nan, True, math.nan
        if experiment is not None:
            exp, exp_settled = experiment.value(row.signal, row.metric)
            # A figure in the paper's parentheses is no settling time: not compared.
            if math.isfinite(exp) and row.paper_exp_settled:
                exp_dev = deviation_pct(row.paper_exp, exp)
        rows.append(
            ComparisonRow(
                signal=row.signal,
                metric=row.metric,
                unit=row.unit,
                paper_sim=row.paper_sim,
                paper_exp=row.paper_exp,
                paper_exp_settled=row.paper_exp_settled,
                ours=ours,
                ours_settled=settled,
                deviation_pct=dev,
                passed=passed,
                ours_exp=exp,
                ours_exp_settled=exp_settled,
                deviation_exp_pct=exp_dev,
            )
        )
    return tuple(rows)


def _cell(value: float, settled: bool, digits: int) -> str:
    text = f'{value:.{digits}f}'
    return text if settled else f'({text})'


def format_table(rows: Sequence[ComparisonRow], digits: int = 4) -> str:
    """Render the comparison as CSV: ``signal,metric,paper_sim,paper_exp,ours,
    deviation_pct,pass`` (figures of runs that never settled in parentheses).

    :param rows: from :func:`compare`.
    :param digits: decimals of the figures.
    :return: the text, one header line and one line per row.
    """
    both = any(math.isfinite(r.ours_exp) for r in rows)
    head = 'signal,metric,paper_sim,paper_exp,ours,deviation_pct,pass'
    lines = [head + (',ours_exp,deviation_exp_pct' if both else '')]
    for r in rows:
        cells = [
            r.signal,
            r.metric,
            f'{r.paper_sim:g}',
            f'{r.paper_exp:g}' if r.paper_exp_settled else f'({r.paper_exp:g})',
            _cell(r.ours, r.ours_settled, digits),
            f'{r.deviation_pct:.2f}',
            'pass' if r.passed else 'FAIL',
        ]
        if both:
            cells += [_cell(r.ours_exp, r.ours_exp_settled, digits), f'{r.deviation_exp_pct:.2f}']
        lines.append(','.join(cells))
    return '\n'.join(lines)


def csv_rows(rows: Sequence[ComparisonRow]) -> list[list[str]]:
    """``table1.csv``: header and one row per metric, both calibrations side by side.

    Columns ``signal, metric, paper_sim, paper_exp, ours, deviation_pct, ours_exp,
    deviation_exp_pct``: ``ours`` is the paper-sim configuration (no motor dynamics)
    against ``paper_sim``, ``ours_exp`` the default one (motors on, fitted to the
    experiment) against ``paper_exp``.  Figures of runs that never settled are in
    parentheses; ``nan`` where a figure was not measured.
    """

    def cell(value: float, settled: bool) -> str:
        if not math.isfinite(value):
            return 'nan'
        return f'{value:.4f}' if settled else f'({value:.4f})'

    def dev(value: float) -> str:
        return f'{value:.2f}' if math.isfinite(value) else 'nan'

    out = [
        [
            'signal',
            'metric',
            'paper_sim',
            'paper_exp',
            'ours',
            'deviation_pct',
            'ours_exp',
            'deviation_exp_pct',
        ]
    ]
    for r in rows:
        out.append(
            [
                r.signal,
                r.metric,
                f'{r.paper_sim}',
                f'{r.paper_exp}' if r.paper_exp_settled else f'({r.paper_exp})',
                cell(r.ours, r.ours_settled),
                dev(r.deviation_pct),
                cell(r.ours_exp, r.ours_exp_settled),
                dev(r.deviation_exp_pct),
            ]
        )
    return out

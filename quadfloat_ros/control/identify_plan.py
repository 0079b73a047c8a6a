# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""System identification: which runs identify which parameters (``quadfloat identify --plan``).

Each scenario is simulated on the configured vehicle and recorded as its IMU and LiDAR
would record it (noise-free: the design, not one draw), or a bag is read; the
sensitivity of its signals to each parameter (:func:`~quadfloat_ros.control.identify.
log_jacobian`) then gives what the fit's rules 1-3 would say, with the configured
sensors' noise in place of a fitted residual (docs/identification.md, Planning the
experiments).  Ours (numpy); no rclpy.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
import math

import numpy as np

from quadfloat_ros.analysis.series import Series
from quadfloat_ros.control.errors import IdentifyError
from quadfloat_ros.control.experiment import (
    Experiment,
    experiment_from_series,
    segmented,
    trajectory_series,
)
from quadfloat_ros.control.identify import design_rules, log_jacobian, residuals, rule_status
from quadfloat_ros.control.identify_result import (
    DEFAULT_PARAMETERS,
    MAX_CONDITION,
    MIN_SENSITIVITY,
    PARAMETERS,
    Z95,
    parameter_value,
)
from quadfloat_ros.params import Config

__all__ = ['PLAN_SCENARIOS', 'RunPlan', 'Plan', 'record_scenario', 'plan_runs', 'plan_scenarios']

#: The experiments planned by default: (scenario, duration s or None for its own,
#: segment s or None).  The closed-loop y step is the paper's 60 s run, replayed in
#: segments as the fit does it (docs/identification.md, Closed-loop and long runs).
PLAN_SCENARIOS: tuple[tuple[str, float | None, float | None], ...] = (
    ('roll-impulse', None, None),
    ('pitch-impulse', None, None),
    ('yaw-impulse', None, None),
    ('roll-prbs', None, None),
    ('pitch-prbs', None, None),
    ('yaw-prbs', None, None),
    ('y-step', 60.0, 2.0),
)
#: Label of the row of every run together.
TOGETHER = 'all together'


@dataclass(frozen=True)
class RunPlan:
    """What one run (or all together) would identify.

    :ivar name: the scenario or bag (or :data:`TOGETHER`).
    :ivar duration_s: its length.
    :ivar signals: the signals it compares (moving above the floor).
    :ivar sensitivity: per parameter, the RMS of its log-Jacobian column (rule 1).
    :ivar rel_ci95: per parameter, the 95 % half-width / value the sensors' noise would
        leave (nan where not excited).
    :ivar status: per parameter, ``identified``, ``not excited``, ``correlated`` (with
        ``partner``) or ``uncertain``.
    :ivar partner: per parameter, the one it correlates most with ('' if none).
    :ivar rank: numerical rank of the excited columns (singular values above 1 /
        ``MAX_CONDITION`` of the largest, columns normalised).
    :ivar condition: condition number of those columns.
    """

    name: str
    duration_s: float
    signals: tuple[str, ...]
    sensitivity: tuple[float, ...]
    rel_ci95: tuple[float, ...]
    status: tuple[str, ...]
    partner: tuple[str, ...]
    rank: int
    condition: float

    @property
    def excited(self) -> int:
        """How many parameters pass rule 1."""
        return sum(s != 'not excited' for s in self.status)


@dataclass(frozen=True)
class Plan:
    """Per run, per parameter: identified, and how well.

    :ivar parameters: the names planned for.
    :ivar runs: one per run.
    :ivar together: every run together.
    :ivar noise: the noise assumed, per unit (``rad``, ``m``).
    """

    parameters: tuple[str, ...]
    runs: tuple[RunPlan, ...]
    together: RunPlan
    noise: dict[str, float]

    def run(self, name: str) -> RunPlan:
        """One run's plan by name.

        :raises KeyError: no such run.
        """
        for r in (*self.runs, self.together):
            if r.name == name:
                return r
        raise KeyError(name)

    def status(self, run: str, parameter: str) -> str:
        """What ``run`` would say of ``parameter``."""
        return self.run(run).status[self.parameters.index(parameter)]

    def best(self, parameter: str) -> RunPlan | None:
        """The single run that identifies ``parameter`` with the narrowest interval."""
        k = self.parameters.index(parameter)
        ok = [r for r in self.runs if r.status[k] == 'identified']
        return min(ok, key=lambda r: r.rel_ci95[k]) if ok else None

    def verdict(self, parameter: str) -> str:
        """One line: the best run, the others that identify it, or why none does."""
        k = self.parameters.index(parameter)
        best = self.best(parameter)
        if best is not None:
            also = [r.name for r in self.runs if r.status[k] == 'identified' and r is not best]
            text = f'{parameter}: best {best.name} (+-{100 * best.rel_ci95[k]:.2g} %)'
            return text + (f'; also {", ".join(also)}' if also else '')
        if all(r.status[k] == 'not excited' for r in self.runs):
            return f'{parameter}: unidentifiable by these runs (no run excites it)'
        reasons = sorted(
            {
                f'{r.status[k]}' + (f' with {r.partner[k]}' if r.status[k] == 'correlated' else '')
                for r in self.runs
                if r.status[k] != 'not excited'
            }
        )
        together = self.together.status[k]
        text = f'{parameter}: no single run identifies it ({"; ".join(reasons)})'
        if together == 'identified':
            text += f'; all together do (+-{100 * self.together.rel_ci95[k]:.2g} %)'
        else:
            text += f'; all together: {together}: unidentifiable by these runs'
        return text

    def table(self) -> str:
        """The plan as text: a row per run, a column per parameter, then a line each."""
        w = max(9, *(len(n) + 1 for n in self.parameters))
        names = max(14, *(len(r.name[-30:]) for r in self.runs))
        head = f'{"run":<{names}} {"s":>5} {"rank":>5} {"cond":>7} ' + ''.join(
            f'{n:>{w}}' for n in self.parameters
        )
        lines = [
            'planned 95 % intervals (+-% of the value) from the sensitivities, noise '
            + ', '.join(f'{v:g} {u}' for u, v in self.noise.items())
            + '; - not excited, corr correlated, unc. uncertain (> 20 %)',
            head,
        ]
        for r in (*self.runs, self.together):
            cells = []
            for k, st in enumerate(r.status):
                cell = {
                    'identified': f'{100 * r.rel_ci95[k]:.2g}',
                    'not excited': '-',
                    'correlated': 'corr',
                    'uncertain': 'unc.',
                }[st]
                cells.append(f'{cell:>{w}}')
            cond = f'{r.condition:7.3g}' if math.isfinite(r.condition) else f'{"-":>7}'
            lines.append(
                f'{r.name[-30:]:<{names}} {r.duration_s:5.0f} '
                f'{f"{r.rank}/{r.excited}":>5} {cond} ' + ''.join(cells)
            )
        signals = '; '.join(f'{r.name}: {" ".join(r.signals)}' for r in self.runs)
        lines.append(f'signals: {signals}')
        lines += [self.verdict(n) for n in self.parameters]
        return '\n'.join(lines)


def record_scenario(
    config: Config, name: str, duration_s: float | None = None, *, sensors: bool = True
) -> Experiment:
    """One scenario on the configured vehicle (the pure closed loop), as a recorded run.

    :param config: the vehicle and everything else.
    :param name: a scenario of :mod:`quadfloat_ros.sim.scenario`.
    :param duration_s: its length (default its own).
    :param sensors: as the IMU (attitude, rates at the control tick) and the LiDAR (x, y
        at its rate) record it, noise-free; else the ground truth.
    :return: the run.
    :raises ScenarioError: an unknown scenario.
    """
    from quadfloat_ros.sim import closed_loop
    from quadfloat_ros.sim.scenario import build_scenario

    traj = closed_loop.simulate(
        config, build_scenario(name, config.scenario), duration_s=duration_s
    )
    thrust, truth = trajectory_series(list(traj.t_s), traj.states, traj.thrusts_n)
    if not sensors:
        return experiment_from_series(config, thrust, truth=truth, name=name)
    v = truth.values
    imu = Series(
        'imu/data',
        ('roll', 'pitch', 'yaw', 'p', 'q', 'r', 'ax', 'ay', 'az'),
        truth.t_ns,
        np.column_stack([v[:, 3:6], v[:, 9:12], np.zeros((len(v), 3))]),
    )
    every = max(1, round(config.plant.control_rate_hz / config.lidar.rate_hz))
    pose = Series('lidar/pose', ('x', 'y', 'z'), truth.t_ns[::every], v[::every, 0:3])
    return experiment_from_series(config, thrust, imu=imu, pose=pose, name=name)


def _run_plan(
    config: Config,
    names: Sequence[str],
    runs: Sequence[Experiment],
    noise: dict[str, float],
    label: str,
) -> RunPlan:
    values = {n: parameter_value(config, n) for n in names}
    r0 = residuals(config, values, runs)
    jac = log_jacobian(config, names, values, runs, r0)
    sens = np.sqrt(np.mean(jac**2, axis=0))
    # Rows weighted by the sensors' noise (in each signal's range: the rows' unit).
    weight = np.concatenate(
        [np.full(s.measured.size, s.scale / noise[s.unit]) for e in runs for s in e.signals]
    )
    fitted = [n for n, s in zip(names, sens) if s >= MIN_SENSITIVITY]
    idx = [names.index(n) for n in fitted]
    jf = jac[:, idx]
    cond, corr, null_partners = design_rules(jf, fitted)
    rank = 0
    if fitted:
        norms = np.linalg.norm(jf, axis=0)
        sv = np.linalg.svd(jf / np.where(norms > 0, norms, 1.0), compute_uv=False)
        rank = int(np.sum(sv > sv[0] / MAX_CONDITION))
    jw = jf * weight[:, None]
    cov = np.linalg.pinv(jw.T @ jw) if fitted else np.zeros((0, 0))
    rel = np.full(len(names), math.nan)
    status, partner = ['not excited'] * len(names), [''] * len(names)
    for k, n in enumerate(fitted):
        i = names.index(n)
        rel[i] = Z95 * math.sqrt(max(float(cov[k, k]), 0.0))
        status[i], worst = rule_status(k, fitted, corr, null_partners, float(rel[i]))
        partner[i] = worst[1]
    duration = sum((e.grid_ns[-1] - e.t0_ns) / 1e9 for e in runs)
    signals = tuple(dict.fromkeys(s.name for e in runs for s in e.signals))
    return RunPlan(
        label,
        float(duration),
        signals,
        tuple(float(x) for x in sens),
        tuple(float(x) for x in rel),
        tuple(status),
        tuple(partner),
        rank,
        cond,
    )


def plan_runs(
    config: Config,
    runs: Sequence[Experiment],
    parameters: Sequence[str] = DEFAULT_PARAMETERS,
) -> Plan:
    """What each run, and all together, would identify, at the configured values.

    :param config: the vehicle the sensitivities are taken at (and the sensors' noise:
        ``imu.orientation_noise_std_rad`` for angles, ``lidar.noise_std_m`` for positions).
    :param runs: recorded or simulated runs (segmented where they are fitted so).
    :param parameters: names from :data:`~quadfloat_ros.control.identify_result.PARAMETERS`.
    :return: the plan.
    :raises IdentifyError: no runs, an unknown or repeated parameter.
    """
    names = list(parameters)
    if not runs:
        raise IdentifyError('no run to plan from')
    if unknown := [n for n in names if n not in PARAMETERS]:
        raise IdentifyError(f'unknown parameter {unknown[0]!r} (known: {", ".join(PARAMETERS)})')
    if len(set(names)) != len(names) or not names:
        raise IdentifyError(f'parameters {names}: need at least one, each once')
    noise = {'rad': config.imu.orientation_noise_std_rad, 'm': config.lidar.noise_std_m}
    per_run = tuple(_run_plan(config, names, [e], noise, e.name) for e in runs)
    together = _run_plan(config, names, runs, noise, TOGETHER)
    return Plan(tuple(names), per_run, together, noise)


def plan_scenarios(
    config: Config,
    parameters: Sequence[str] = DEFAULT_PARAMETERS,
    scenarios: Sequence[tuple[str, float | None, float | None]] = PLAN_SCENARIOS,
    *,
    sensors: bool = True,
) -> Plan:
    """:func:`plan_runs` on simulated scenarios (no bag needed).

    :param config: the vehicle (the sensitivities are taken at its values).
    :param parameters: see :func:`plan_runs`.
    :param scenarios: ``(name, duration s or None, segment s or None)`` each.
    :param sensors: recorded as the IMU and LiDAR would (the real vehicle), else the
        ground truth (with z).
    :return: the plan.
    """
    runs = []
    for name, duration, segment in scenarios:
        e = record_scenario(config, name, duration, sensors=sensors)
        runs.append(segmented(e, segment) if segment is not None else e)
    return plan_runs(config, runs, parameters)

# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""System identification from recorded runs: the vehicle parameters that fit a bag.

The recorded ``motors/thrust_cmd`` drive the pure plant model
(:func:`quadfloat_ros.analysis.replay.simulate_commands`, the plant's own tick, as
``quadfloat validate`` does) from the recorded initial state; the residual is recorded
minus simulated motion on every signal the run excites (``sim/ground_truth`` x, y, z,
roll, pitch, yaw where present, else the IMU attitude and the LiDAR x, y), each divided
by its recorded range so that metres and radians weigh alike.
:func:`scipy.optimize.least_squares` adjusts the parameters (as factors on the
configuration's values, bounded to [:data:`FACTOR_MIN`, :data:`FACTOR_MAX`]).

Uncertainty: ``cov = s^2 (J^T J)^-1`` from the Jacobian ``J`` at the solution,
``s^2 = SSR / (N - p)``; the 95 % interval is ``+-1.96 sigma``.

Identifiability rule (``docs/identification.md``), per parameter, on ``J`` taken with
respect to the parameter's logarithm (a relative change):

1. **not excited** when its sensitivity, the RMS of its column (the RMS change of the
   normalised residual per 100 % change of the parameter), is below
   :data:`MIN_SENSITIVITY`; such a parameter is held at its configured value and not
   fitted;
2. **correlated** when, among the excited ones, its correlation with another estimate
   (from ``(J^T J)^-1``) exceeds :data:`MAX_CORRELATION` in magnitude, or it weighs more
   than :data:`NULL_WEIGHT` in a right singular vector of ``J`` (with at least one
   other parameter) whose singular value is below ``1 /`` :data:`MAX_CONDITION` of the largest (a
   near-null direction): only a combination is determined;
3. **uncertain** when its 95 % interval is wider than :data:`MAX_REL_CI` of the value;
4. else **identified**.

Only identified values go into :meth:`IdentificationResult.vehicle_section` (the
``vehicle:`` keys of ``config/quadfloat.yaml``, same units).  This module does not
import rclpy.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
import math
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from quadfloat_ros.analysis.replay import (
    MIN_RANGE,
    TOPICS,
    ReplayError,
    Series,
    fit_percent,
    initial_state_from_odometry,
    nrmse,
    read_motion,
    simulate_commands,
    thrust_commands,
)
from quadfloat_ros.bag import BagReader, open_bag
from quadfloat_ros.model.dynamics import PlantModel
from quadfloat_ros.model.geometry import euler_rates_from_body_rates
from quadfloat_ros.model.mixer import Mixer
from quadfloat_ros.params.schema import Config
from quadfloat_ros.sim.schedule import NS_PER_S
from quadfloat_ros.sim.simulator import NonFiniteStateError

__all__ = [
    'IdentifyError',
    'PARAMETERS',
    'DEFAULT_PARAMETERS',
    'Experiment',
    'ParameterEstimate',
    'SignalResidual',
    'IdentificationResult',
    'experiment_from_series',
    'read_experiment',
    'identify',
    'identify_bags',
    'trajectory_series',
    'MIN_SENSITIVITY',
    'MAX_CORRELATION',
    'MAX_CONDITION',
    'NULL_WEIGHT',
    'MAX_REL_CI',
    'SENSOR_MIN_RANGE',
]

FloatArray = NDArray[np.float64]
PathLike = str | Path

#: Rule 1: RMS of a parameter's column of the log-Jacobian below this = not excited
#: (a 10 % error in it would move the signals by less than 1e-4 of their range, RMS).
MIN_SENSITIVITY = 1e-3
#: Rule 2: |correlation| of two estimates above this = only their combination is known.
MAX_CORRELATION = 0.99
#: Rule 2: singular values below 1 / MAX_CONDITION of the largest span near-null
#: directions (a pair correlated at 0.99 alone gives a condition number of only 14)...
MAX_CONDITION = 1e3
#: ... and a parameter weighing more than this in such a direction is not separable.
NULL_WEIGHT = 0.3
#: Rule 3: a 95 % interval wider than this fraction of the value = uncertain.
MAX_REL_CI = 0.2
#: Bounds of the fitted factors on the configured values.
FACTOR_MIN, FACTOR_MAX = 0.1, 10.0
#: Relative finite-difference step of the Jacobian (the model is smooth: RK4, fixed steps).
DIFF_STEP = 1e-6
#: z = 1.96: two-sided 95 % normal quantile.
Z95 = 1.959963984540054

#: Parameter name -> (config key of ``vehicle``, index in it or None, unit).  The thrust
#: gain (actual / commanded thrust) has no config key: it is reported, not written.
PARAMETERS: Mapping[str, tuple[str | None, int | None, str]] = {
    'D_X': ('damping_linear', 0, 'N s/m'),
    'D_Y': ('damping_linear', 1, 'N s/m'),
    'D_Z': ('damping_linear', 2, 'N s/m'),
    'D_K': ('damping_linear', 3, 'N m s/rad'),
    'D_M': ('damping_linear', 4, 'N m s/rad'),
    'D_N': ('damping_linear', 5, 'N m s/rad'),
    'GM_T': ('metacentric_height_transverse_m', None, 'm'),
    'GM_L': ('metacentric_height_longitudinal_m', None, 'm'),
    'I_xx': ('inertia_xx_kg_m2', None, 'kg m^2'),
    'I_yy': ('inertia_yy_kg_m2', None, 'kg m^2'),
    'I_zz': ('inertia_zz_kg_m2', None, 'kg m^2'),
    'thrust_gain': (None, None, '-'),
}
#: Fitted unless asked otherwise: damping of the axes the impulses excite, restoring.
DEFAULT_PARAMETERS: tuple[str, ...] = ('D_X', 'D_Y', 'D_K', 'D_M', 'D_N', 'GM_T', 'GM_L')

#: Smallest recorded range of a *sensor* signal that is compared (IMU attitude, LiDAR
#: position): ten times the sensors' noise (BNO055 orientation 0.002 rad std and a
#: 1/16 deg LSB, VL53L0X 3 mm std), as a still signal already spans about 6 std
#: (0.012 rad, 0.018 m) and would weigh as much as a moving one after the
#: normalisation by its range.  Ground truth uses the MIN_RANGE floor.
SENSOR_MIN_RANGE: Mapping[str, float] = {'m': 0.03, 'rad': 0.02}

_TRUTH_SIGNALS = (
    ('x', 'm', 0),
    ('y', 'm', 1),
    ('z', 'm', 2),
    ('roll', 'rad', 3),
    ('pitch', 'rad', 4),
    ('yaw', 'rad', 5),
)


class IdentifyError(ReplayError):
    """The runs cannot identify what was asked (no commands, unknown parameter...)."""


@dataclass(frozen=True)
class _Signal:
    name: str
    unit: str
    column: int  # state column
    rows: NDArray[np.int64]  # indices into the experiment's grid
    measured: FloatArray
    scale: float  # recorded range (max - min), at least the MIN_RANGE floor


@dataclass(frozen=True)
class Experiment:
    """One recorded run, ready to be simulated.

    :ivar name: where it came from (a bag path).
    :ivar source: ``'ground_truth'`` or ``'sensors'``.
    :ivar cmd_t_ns: command stamps.
    :ivar thrusts: checked thrusts ``(n, 4)``.
    :ivar x0: state at ``t0_ns``.
    :ivar t0_ns: start of the replay.
    :ivar grid_ns: times the state is simulated at.
    :ivar signals: the excited signals compared (a recorded range >= the floor:
        :data:`~quadfloat_ros.analysis.replay.MIN_RANGE` for ground truth,
        :data:`SENSOR_MIN_RANGE` for sensors).
    :ivar skipped: signals left out (hardly moving), one sentence each.
    """

    name: str
    source: str
    cmd_t_ns: NDArray[np.int64]
    thrusts: FloatArray
    x0: FloatArray
    t0_ns: int
    grid_ns: NDArray[np.int64]
    signals: tuple[_Signal, ...]
    skipped: tuple[str, ...]


def _signal(
    name: str,
    unit: str,
    col: int,
    rows: NDArray[np.int64],
    meas: FloatArray,
    skipped: list[str],
    floors: Mapping[str, float] = MIN_RANGE,
) -> _Signal | None:
    if name == 'yaw':
        meas = np.unwrap(meas)
    span = float(np.ptp(meas)) if meas.size else 0.0
    floor = floors[unit]
    if meas.size < 3 or not np.all(np.isfinite(meas)) or span < floor:
        skipped.append(
            f'{name}: varies by {span:.3g} {unit}, below the {floor:g} {unit} floor: not compared'
        )
        return None
    return _Signal(name, unit, col, rows, meas.astype(np.float64), span)


def experiment_from_series(
    config: Config,
    thrust: Series,
    *,
    truth: Series | None = None,
    imu: Series | None = None,
    pose: Series | None = None,
    name: str = 'run',
) -> Experiment:
    """Prepare a run from its series (as :func:`~quadfloat_ros.analysis.replay.validate_model`).

    :param config: gives the motor limit the commands are checked against.
    :param thrust: ``motors/thrust_cmd``.
    :param truth: ``sim/ground_truth`` (preferred).
    :param imu: ``imu/data`` (attitude; without ``truth``).
    :param pose: ``lidar/pose`` (x, y; without ``truth``).
    :param name: for reports.
    :return: the experiment.
    :raises IdentifyError: no commands, no motion, too few samples.
    """
    if len(thrust) == 0:
        raise IdentifyError(f'{name}: topic {thrust.topic} has no thrust command')
    thrusts, _ = thrust_commands(thrust, config.vehicle.motor_thrust_max_n)
    first = int(thrust.t_ns[0])
    skipped: list[str] = []
    signals: list[_Signal | None] = []
    if truth is not None and len(truth):
        keep = truth.t_ns >= first
        if np.count_nonzero(keep) < 3:
            raise IdentifyError(
                f'{name}: {truth.topic}: fewer than 3 samples from the first thrust command on'
            )
        t, rows = truth.t_ns[keep], truth.values[keep]
        grid = t[1:]
        idx = np.arange(grid.size, dtype=np.int64)
        signals = [_signal(n, u, c, idx, rows[1:, c], skipped) for n, u, c in _TRUTH_SIGNALS]
        x0, t0, source = initial_state_from_odometry(rows[0]), int(t[0]), 'ground_truth'
    else:
        if imu is None or len(imu) == 0:
            raise IdentifyError(f'{name}: needs sim/ground_truth or imu/data to compare with')
        keep = imu.t_ns >= first
        if np.count_nonzero(keep) < 3:
            raise IdentifyError(
                f'{name}: {imu.topic}: fewer than 3 samples from the first thrust command on'
            )
        t_imu, att = imu.t_ns[keep], imu.values[keep]
        t0 = int(t_imu[0])
        xy = [0.0, 0.0]
        t_pose, pos = np.zeros(0, dtype=np.int64), np.zeros((0, 3))
        if pose is not None and len(pose):
            pk = pose.t_ns > t0
            t_pose, pos = pose.t_ns[pk], pose.values[pk]
            before = pose.values[pose.t_ns >= t0]
            if before.size:
                xy = [float(v) for v in before[0, 0:2]]
        eta = [float(v) for v in att[0, 0:3]]
        x0 = np.array(
            xy
            + [0.0]
            + eta
            + [0.0, 0.0, 0.0]
            + list(euler_rates_from_body_rates(eta, att[0, 3:6]))
        )
        grid = np.union1d(t_imu[1:], t_pose)
        ii = np.searchsorted(grid, t_imu[1:]).astype(np.int64)
        ip = np.searchsorted(grid, t_pose).astype(np.int64)
        f = SENSOR_MIN_RANGE
        signals = [
            _signal('roll', 'rad', 3, ii, att[1:, 0], skipped, f),
            _signal('pitch', 'rad', 4, ii, att[1:, 1], skipped, f),
            _signal('yaw', 'rad', 5, ii, att[1:, 2], skipped, f),
            _signal('x', 'm', 0, ip, pos[:, 0], skipped, f),
            _signal('y', 'm', 1, ip, pos[:, 1], skipped, f),
        ]
        source = 'sensors'
    kept = tuple(s for s in signals if s is not None)
    if not kept:
        raise IdentifyError(f'{name}: no recorded signal moves: nothing to identify from')
    return Experiment(
        name,
        source,
        thrust.t_ns.astype(np.int64),
        thrusts,
        np.asarray(x0, dtype=np.float64),
        t0,
        grid.astype(np.int64),
        kept,
        tuple(skipped),
    )


def read_experiment(
    bag: PathLike | BagReader,
    config: Config,
    *,
    namespace: str | None = None,
    sensors: bool = False,
) -> Experiment:
    """Read a bag's thrust commands and motion into an :class:`Experiment`.

    :param bag: a bag directory or an open reader.
    :param config: the configuration (motor limit).
    :param namespace: the vehicle's namespace (default: the only one in the bag).
    :param sensors: compare with ``imu/data`` and ``lidar/pose`` even when the bag has
        the ground truth (what the real vehicle records).
    :return: the experiment.
    :raises BagError: the bag cannot be read or lacks ``motors/thrust_cmd``.
    :raises IdentifyError: see :func:`experiment_from_series`.
    """
    owned = not isinstance(bag, BagReader)
    reader = open_bag(Path(bag)) if owned else bag  # type: ignore[arg-type]
    try:
        motion = read_motion(
            reader, namespace=namespace, sensors=sensors, purpose='fit the model to'
        )
        return experiment_from_series(
            config,
            motion['thrust'],
            truth=motion.get('truth'),
            imu=motion.get('imu'),
            pose=motion.get('pose'),
            name=str(bag),
        )
    finally:
        if owned:
            reader.close()


# ----------------------------------------------------------------------------- model
def _value(config: Config, name: str) -> float:
    key, index, _ = PARAMETERS[name]
    if key is None:
        return 1.0
    v = getattr(config.vehicle, key)
    return float(v[index] if index is not None else v)


def _apply(config: Config, values: Mapping[str, float]) -> tuple[Config, float]:
    """Return the configuration with ``values`` set, and the thrust gain."""
    changes: dict[str, Any] = {}
    damping = list(config.vehicle.damping_linear)
    for name, v in values.items():
        key, index, _ = PARAMETERS[name]
        if key == 'damping_linear':
            damping[index] = float(v)  # type: ignore[index]
            changes[key] = damping
        elif key is not None:
            changes[key] = float(v)
    cfg = config.replace('vehicle', **changes) if changes else config
    return cfg, float(values.get('thrust_gain', 1.0))


def _simulate(config: Config, gain: float, e: Experiment) -> FloatArray:
    model = PlantModel(config.vehicle, config.environment)
    mixer = Mixer(config.vehicle, config.mixer.saturation_policy)
    return simulate_commands(
        model,
        mixer,
        e.cmd_t_ns,
        e.thrusts * gain,
        e.x0,
        e.t0_ns,
        e.grid_ns,
        physics_rate_hz=config.plant.physics_rate_hz,
        command_timeout_s=config.plant.command_timeout_s,
    )


def _predictions(config: Config, gain: float, e: Experiment) -> list[FloatArray]:
    states = _simulate(config, gain, e)
    out = []
    for s in e.signals:
        pred = states[s.rows, s.column]
        if s.name == 'yaw':
            pred = np.unwrap(pred)
            pred = pred + 2 * math.pi * np.round((s.measured[0] - pred[0]) / (2 * math.pi))
        out.append(pred)
    return out


def _residuals(
    config: Config, values: Mapping[str, float], experiments: Sequence[Experiment]
) -> FloatArray:
    try:
        cfg, gain = _apply(config, values)
    except ValueError:  # ConfigError: a value the schema refuses
        return np.full(sum(s.measured.size for e in experiments for s in e.signals), 1e3)
    parts = []
    for e in experiments:
        try:
            preds = _predictions(cfg, gain, e)
        except NonFiniteStateError:
            preds = [np.full_like(s.measured, 1e3 * s.scale) for s in e.signals]
        parts += [(s.measured - p) / s.scale for s, p in zip(e.signals, preds)]
    return np.concatenate(parts)


def _yaml_double(value: float) -> str:
    """Six significant digits that YAML and ROS 2 read as a double (``6.0``, not ``6``:
    a ROS parameter array must not mix integers and doubles)."""
    text = f'{value:.6g}'
    return text if any(c in text for c in '.en') else text + '.0'


# ----------------------------------------------------------------------------- results
@dataclass(frozen=True)
class ParameterEstimate:
    """One parameter: configured (start) and identified value, interval, status.

    :ivar name: e.g. ``D_K``.
    :ivar unit: its unit.
    :ivar initial: the configured value the fit started from.
    :ivar value: the identified value (``initial`` when not excited).
    :ivar ci95: half-width of the 95 % interval (nan when not fitted).
    :ivar sensitivity: RMS of its log-Jacobian column (rule 1).
    :ivar max_correlation: largest |correlation| with another fitted estimate, and with
        which (rule 2).
    :ivar status: ``identified``, ``not excited``, ``correlated`` or ``uncertain``.
    """

    name: str
    unit: str
    initial: float
    value: float
    ci95: float
    sensitivity: float
    max_correlation: tuple[float, str]
    status: str

    @property
    def identifiable(self) -> bool:
        """Whether the estimate passed every rule."""
        return self.status == 'identified'

    @property
    def rel_ci95(self) -> float:
        """95 % half-width / |value|."""
        return self.ci95 / abs(self.value) if self.value else math.inf


@dataclass(frozen=True)
class SignalResidual:
    """Fit of one signal of one run, before and after identification.

    :ivar experiment: run name.
    :ivar name: signal.
    :ivar unit: ``m`` or ``rad``.
    :ivar samples: compared samples.
    :ivar fit_before_pct: ``100 (1 - NRMSE)`` with the configured parameters.
    :ivar fit_after_pct: with the identified ones.
    """

    experiment: str
    name: str
    unit: str
    samples: int
    fit_before_pct: float
    fit_after_pct: float


@dataclass(frozen=True)
class IdentificationResult:
    """Outcome of :func:`identify`.

    :ivar estimates: one per parameter asked for.
    :ivar fits: one per compared signal and run.
    :ivar skipped: signals left out, ``run: sentence``.
    :ivar condition_number: of the column-normalised Jacobian of the fitted parameters.
    :ivar residual_std: ``s`` (normalised units), the square root of ``SSR / (N - p)``.
    :ivar evaluations: model evaluations of the fit.
    :ivar base: the configuration the fit started from.
    """

    estimates: tuple[ParameterEstimate, ...]
    fits: tuple[SignalResidual, ...]
    skipped: tuple[str, ...]
    condition_number: float
    residual_std: float
    evaluations: int
    base: Config

    def estimate(self, name: str) -> ParameterEstimate:
        """Return one parameter's estimate.

        :raises KeyError: not asked for.
        """
        for p in self.estimates:
            if p.name == name:
                return p
        raise KeyError(name)

    def vehicle_section(self) -> dict[str, Any]:
        """Return the identified values as ``vehicle:`` keys of the configuration file.

        Only identified parameters change; ``damping_linear`` is written whole (the
        others at their configured values).  The thrust gain has no key.
        """
        values = {
            p.name: p.value
            for p in self.estimates
            if p.identifiable and PARAMETERS[p.name][0] is not None
        }
        cfg, _ = _apply(self.base, values)
        out: dict[str, Any] = {}
        for name in values:
            key = PARAMETERS[name][0]
            assert key is not None
            v = getattr(cfg.vehicle, key)
            out[key] = [float(x) for x in v] if isinstance(v, tuple) else float(v)
        return out

    def yaml_text(self) -> str:
        """Return ``identified.yaml``: ``/**: ros__parameters: vehicle:`` plus comments."""
        lines = [
            '# Identified by quadfloat identify (docs/identification.md); merge into',
            '# the vehicle section of config/quadfloat.yaml. Values as configured there.',
        ]
        for p in self.estimates:
            ci = f' +- {p.ci95:.4g} (95 %)' if math.isfinite(p.ci95) else ''
            lines.append(f'#   {p.name}: {p.value:.6g} {p.unit}{ci}: {p.status}')
        lines += ['/**:', '  ros__parameters:', '    vehicle:']
        section = self.vehicle_section()
        if not section:
            lines[-1] += ' {}'
        for key, v in section.items():
            text = (
                ('[' + ', '.join(_yaml_double(x) for x in v) + ']')
                if isinstance(v, list)
                else _yaml_double(v)
            )
            lines.append(f'      {key}: {text}')
        return '\n'.join(lines) + '\n'

    def table(self) -> str:
        """Return the estimates and the fit per signal as text tables."""
        head = (
            f'{"param":<12} {"unit":<10} {"configured":>11} {"identified":>11} '
            f'{"+-95 %":>10} {"+-%":>7} {"sensitiv.":>9} {"max |corr|":>16}  status'
        )
        lines = [head]
        for p in self.estimates:
            ci = f'{p.ci95:10.4g}' if math.isfinite(p.ci95) else f'{"-":>10}'
            rel = f'{100 * p.rel_ci95:7.2f}' if math.isfinite(p.ci95) else f'{"-":>7}'
            corr = (
                f'{p.max_correlation[0]:.3f} {p.max_correlation[1]}'
                if p.max_correlation[1]
                else '-'
            )
            lines.append(
                f'{p.name:<12} {p.unit:<10} {p.initial:11.5g} {p.value:11.5g} {ci} '
                f'{rel} {p.sensitivity:9.3g} {corr:>16}  {p.status}'
            )
        lines.append(
            f'condition number {self.condition_number:.3g}, residual std '
            f"{self.residual_std:.3g} (fraction of each signal's range), "
            f'{self.evaluations} model evaluations'
        )
        lines.append(
            f'{"run":<30} {"signal":<6} {"samples":>7} {"fit % before":>12} {"fit % after":>11}'
        )
        for f in self.fits:
            lines.append(
                f'{f.experiment[-30:]:<30} {f.name:<6} {f.samples:7d} '
                f'{f.fit_before_pct:12.2f} {f.fit_after_pct:11.2f}'
            )
        lines += [f'skipped: {s}' for s in self.skipped]
        return '\n'.join(lines)


# ----------------------------------------------------------------------------- the fit
def _log_jacobian(
    config: Config,
    names: Sequence[str],
    values: Mapping[str, float],
    experiments: Sequence[Experiment],
    r0: FloatArray,
) -> FloatArray:
    """d residual / d ln(p) by forward differences (relative step DIFF_STEP)."""
    cols = []
    for n in names:
        v = dict(values)
        v[n] = values[n] * (1.0 + DIFF_STEP)
        cols.append((_residuals(config, v, experiments) - r0) / math.log1p(DIFF_STEP))
    return np.column_stack(cols) if cols else np.zeros((r0.size, 0))


def _fits(
    config: Config,
    before: Mapping[str, float],
    after: Mapping[str, float],
    experiments: Sequence[Experiment],
) -> tuple[SignalResidual, ...]:
    cb, gb = _apply(config, before)
    ca, ga = _apply(config, after)
    out = []
    for e in experiments:
        for s, pb, pa in zip(e.signals, _predictions(cb, gb, e), _predictions(ca, ga, e)):
            out.append(
                SignalResidual(
                    e.name,
                    s.name,
                    s.unit,
                    s.measured.size,
                    fit_percent(nrmse(s.measured, pb)),
                    fit_percent(nrmse(s.measured, pa)),
                )
            )
    return tuple(out)


def identify(
    config: Config,
    experiments: Sequence[Experiment],
    parameters: Sequence[str] = DEFAULT_PARAMETERS,
    *,
    max_nfev: int = 60,
) -> IdentificationResult:
    """Fit parameters of the plant model to recorded runs by least squares.

    :param config: the starting values (and everything not fitted).
    :param experiments: runs from :func:`read_experiment` / :func:`experiment_from_series`.
    :param parameters: names from :data:`PARAMETERS`.
    :param max_nfev: cap on the solver's model evaluations.
    :return: estimates with intervals and status, fit per signal.
    :raises IdentifyError: no runs, or an unknown or repeated parameter.
    """
    # scipy is imported here so that the CLI's parser (which lists PARAMETERS) stays fast.
    from scipy.optimize import least_squares

    if not experiments:
        raise IdentifyError('no run to identify from')
    names = list(parameters)
    if unknown := [n for n in names if n not in PARAMETERS]:
        raise IdentifyError(f'unknown parameter {unknown[0]!r} (known: {", ".join(PARAMETERS)})')
    if len(set(names)) != len(names) or not names:
        raise IdentifyError(f'parameters {names}: need at least one, each once')
    start = {n: _value(config, n) for n in names}
    if zero := [n for n in names if not start[n] > 0.0]:
        raise IdentifyError(
            f'{zero[0]} is configured as {start[zero[0]]}: a fit needs a '
            f'value > 0 to start from (its scale)'
        )
    r0 = _residuals(config, start, experiments)
    sens0 = np.sqrt(np.mean(_log_jacobian(config, names, start, experiments, r0) ** 2, axis=0))
    fitted = [n for n, s in zip(names, sens0) if s >= MIN_SENSITIVITY]
    values = dict(start)
    nfev = 1 + len(names)
    if fitted:

        def fun(factors: FloatArray) -> FloatArray:
            v = dict(start)
            v.update({n: start[n] * float(f) for n, f in zip(fitted, factors)})
            return _residuals(config, v, experiments)

        sol = least_squares(
            fun,
            np.ones(len(fitted)),
            bounds=(FACTOR_MIN, FACTOR_MAX),
            method='trf',
            x_scale=1.0,
            diff_step=DIFF_STEP,
            max_nfev=max_nfev,
            xtol=1e-10,
            ftol=1e-10,
            gtol=1e-10,
        )
        values.update({n: start[n] * float(f) for n, f in zip(fitted, sol.x)})
        nfev += int(sol.nfev)
    r = _residuals(config, values, experiments)
    jac = _log_jacobian(config, names, values, experiments, r)
    sens = np.sqrt(np.mean(jac**2, axis=0))
    idx = [names.index(n) for n in fitted]
    jf = jac[:, idx]
    dof = max(r.size - len(fitted), 1)
    s2 = float(r @ r) / dof
    cond = math.nan
    sigma_log = np.full(len(fitted), math.nan)
    corr = np.eye(len(fitted))
    null_partners: dict[str, str] = {}
    if fitted:
        norms = np.linalg.norm(jf, axis=0)
        cond = float(np.linalg.cond(jf / np.where(norms > 0, norms, 1.0)))
        # Near-null directions in ln p (relative changes, not normalised: an exact
        # scaling ambiguity of k parameters is then (1, ..., 1) / sqrt(k)).
        _, sv, vt = np.linalg.svd(jf, full_matrices=False)
        for s_i, v in zip(sv, vt):
            members = [fitted[j] for j in np.flatnonzero(np.abs(v) > NULL_WEIGHT)]
            if s_i < sv[0] / MAX_CONDITION and len(members) > 1:
                for m in members:
                    null_partners[m] = '+'.join(x for x in members if x != m)
        cov_log = s2 * np.linalg.pinv(jf.T @ jf)
        sigma_log = np.sqrt(np.clip(np.diag(cov_log), 0.0, None))
        d = np.where(sigma_log > 0, sigma_log, 1.0)
        corr = cov_log / np.outer(d, d)
    estimates = []
    for i, n in enumerate(names):
        unit = PARAMETERS[n][2]
        if n not in fitted:
            estimates.append(
                ParameterEstimate(
                    n, unit, start[n], start[n], math.nan, float(sens[i]), (0.0, ''), 'not excited'
                )
            )
            continue
        k = fitted.index(n)
        # sigma of ln p -> sigma of p (first order).
        ci = Z95 * float(sigma_log[k]) * values[n]
        others = [(abs(float(corr[k, j])), fitted[j]) for j in range(len(fitted)) if j != k]
        worst = max(others) if others else (0.0, '')
        if n in null_partners:
            status = 'correlated'
            worst = (max(worst[0], MAX_CORRELATION), null_partners[n] or worst[1])
        elif worst[0] > MAX_CORRELATION:
            status = 'correlated'
        elif not ci <= MAX_REL_CI * abs(values[n]):
            status = 'uncertain'
        else:
            status = 'identified'
        estimates.append(
            ParameterEstimate(n, unit, start[n], values[n], ci, float(sens[i]), worst, status)
        )
    skipped = tuple(f'{e.name}: {s}' for e in experiments for s in e.skipped)
    return IdentificationResult(
        tuple(estimates),
        _fits(config, start, values, experiments),
        skipped,
        cond,
        math.sqrt(s2),
        nfev,
        config,
    )


def identify_bags(
    bags: Sequence[PathLike],
    config: Config,
    parameters: Sequence[str] = DEFAULT_PARAMETERS,
    *,
    namespace: str | None = None,
    sensors: bool = False,
) -> IdentificationResult:
    """Read each bag and :func:`identify` from all of them together.

    :param bags: bag directories.
    :param config: starting values and the fixed rest.
    :param parameters: names from :data:`PARAMETERS`.
    :param namespace: the vehicle's namespace in every bag (default: the only one).
    :param sensors: use the IMU and LiDAR even where a bag has the ground truth.
    :return: see :func:`identify`.
    :raises BagError: a bag cannot be read or lacks its thrust commands.
    :raises IdentifyError: see :func:`identify`.
    """
    return identify(
        config,
        [read_experiment(b, config, namespace=namespace, sensors=sensors) for b in bags],
        parameters,
    )


def trajectory_series(
    t_s: Sequence[float], states: FloatArray, thrusts_n: FloatArray, *, prefix: str = ''
) -> tuple[Series, Series]:
    """Return ``(motors/thrust_cmd, sim/ground_truth)`` series of a simulated run.

    The pure closed loop's :class:`~quadfloat_ros.sim.closed_loop.Trajectory` as the
    bag recorder would hold it (for tests and the documentation's figures).

    :param t_s: tick times.
    :param states: (N, 12) states.
    :param thrusts_n: (N, 4) thrusts commanded at each tick.
    :param prefix: namespace of the topics.
    :return: the two series.
    """
    from quadfloat_ros.model.geometry import body_rates_from_euler_rates, rotation_matrix
    from quadfloat_ros.safety.limits import MOTOR_NAMES

    t_ns = np.round(np.asarray(t_s) * NS_PER_S).astype(np.int64)
    rows = []
    for s in np.asarray(states):
        eta = s[3:6]
        v_body = rotation_matrix(*eta).T @ s[6:9]
        omega = body_rates_from_euler_rates(eta, s[9:12])
        rows.append(list(s[0:6]) + list(v_body) + list(omega))
    truth = Series(
        f'{prefix}/{TOPICS["truth"]}',
        ('x', 'y', 'z', 'roll', 'pitch', 'yaw', 'vx_body', 'vy_body', 'vz_body', 'p', 'q', 'r'),
        t_ns,
        np.array(rows),
    )
    thrust = Series(
        f'{prefix}/{TOPICS["thrust"]}',
        tuple(MOTOR_NAMES),
        t_ns,
        np.asarray(thrusts_n, dtype=np.float64),
    )
    return thrust, truth

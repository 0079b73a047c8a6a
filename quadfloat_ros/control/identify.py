# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""System identification from recorded runs: the vehicle parameters that fit a bag.

:func:`identify` fits the plant model driven by the recorded thrusts with
:func:`scipy.optimize.least_squares` and keeps only identified values (docs/identification.md).
Its pieces, importable from here: :mod:`~quadfloat_ros.control.identify_result`,
:mod:`~quadfloat_ros.control.experiment`.  No rclpy.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
import dataclasses
import itertools
import math

import numpy as np
from numpy.typing import NDArray

from quadfloat_ros.analysis.series import fit_percent, nrmse
from quadfloat_ros.analysis.validation import simulate_commands
from quadfloat_ros.control.errors import IdentifyError
from quadfloat_ros.control.experiment import (
    SENSOR_MIN_RANGE,
    Experiment,
    experiment_from_series,
    read_experiment,
    segmented,
    trajectory_series,
)
from quadfloat_ros.control.identify_gate import (
    LEAN_CORRELATION,
    REFUSED,
    SEGMENT_FLOOR,
    WHITE_FLOOR,
    SignalCheck,
    ljung_box,
    refusal,
)
from quadfloat_ros.control.identify_noise import per_signal_covariance
from quadfloat_ros.control.identify_result import (
    DEFAULT_PARAMETERS,
    DELAY,
    DELAY_MAX_S,
    DIFF_STEP,
    FACTOR_MAX,
    FACTOR_MIN,
    MAX_CONDITION,
    MAX_CORRELATION,
    MAX_REL_CI,
    MIN_SENSITIVITY,
    NULL_WEIGHT,
    PARAMETERS,
    Z95,
    FloatArray,
    IdentificationResult,
    ParameterEstimate,
    PathLike,
    SignalResidual,
    parameter_value,
    with_values,
)
from quadfloat_ros.model.dynamics import PlantModel
from quadfloat_ros.model.errors import ModelInputError
from quadfloat_ros.model.mixer import Mixer
from quadfloat_ros.params import Config
from quadfloat_ros.sim.schedule import NS_PER_S, period_ns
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
    'segmented',
    'identify',
    'identify_bags',
    'residuals',
    'log_jacobian',
    'design_rules',
    'rule_status',
    'trajectory_series',
    'MIN_SENSITIVITY',
    'MAX_CORRELATION',
    'MAX_CONDITION',
    'NULL_WEIGHT',
    'MAX_REL_CI',
    'SENSOR_MIN_RANGE',
]


#: The attitude signals (compared first: :func:`_staged_start`).
ATTITUDE = ('roll', 'pitch', 'yaw')
#: Horizon of the first stage, s after a run's start (see :func:`_staged_start`).
STAGE_HORIZON_S = 4.0
#: The stages before the full fit: (horizon, signals compared).
STAGES: tuple[tuple[float | None, tuple[str, ...]], ...] = (
    (STAGE_HORIZON_S, ATTITUDE),
    (None, ATTITUDE),
    (STAGE_HORIZON_S, ('x', 'y', 'z', *ATTITUDE)),
)


# ----------------------------------------------------------------------------- model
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
        resets=e.resets(),
    )


def _segment_of(e: Experiment, rows: NDArray[np.int64]) -> NDArray[np.int64]:
    """The segment of each grid row (a reset row ends its segment: its state is the
    prediction, the reset acts after it)."""
    return np.searchsorted(e.segment_rows, rows, 'left').astype(np.int64)


def _offset_fitted(e: Experiment, signal: str) -> bool:
    """Whether the signal's offset is fitted, one per segment (see :func:`_predictions`)."""
    return signal == 'yaw' or (signal in ('x', 'y') and e.segment_rows.size > 0)


def _predictions(config: Config, gain: float, e: Experiment) -> list[FloatArray]:
    """Simulated signals of ``e``.

    The replay starts at the first recorded sample, whose yaw is off by its noise (the
    BNO055's 0.002 rad std; the synthetic ground truth's 1e-5 rad), and nothing
    restores the yaw: that error offsets the whole simulated yaw.  When the recorded
    yaw's mean is not zero (the yaw PRBS's first 14 bits hold 3 ones) the fit takes the
    offset out through D_N: +14 % from an IMU sample 2.2 mrad off; 5-7 times its
    interval from the ground truth's.  The initial yaw of every run is therefore
    fitted with the parameters, in closed form: the simulated yaw is moved by the mean
    of recorded minus simulated (one degree of freedom per run, counted in
    :func:`identify`), whole turns included.  The yaw dynamics do not depend on the
    yaw (the hull's plan-view bound is a circle); only the world x, y turn with it, by
    the offset times their span.  In a run replayed in segments (:func:`segmented`)
    each segment starts from a recorded sample, and has its own offset of the yaw and
    of x and y (the dynamics do not depend on the position either, away from the
    walls): each reset's noise would otherwise offset its segment (D_Y -0.8 % with a
    +-0.15 % interval on the 60 s y step's ground truth in 1 s segments).
    """
    states = _simulate(config, gain, e)
    out = []
    for s in e.signals:
        pred = states[s.rows, s.column]
        if s.name == 'yaw':
            pred = np.unwrap(pred)
        if _offset_fitted(e, s.name):
            seg = _segment_of(e, s.rows)
            diff = s.measured - pred
            pred = pred + (np.bincount(seg, diff) / np.maximum(np.bincount(seg), 1))[seg]
        out.append(pred)
    return out


def residuals(
    config: Config, values: Mapping[str, float], experiments: Sequence[Experiment]
) -> FloatArray:
    """Recorded minus simulated, each signal over its recorded range, run after run.

    :param config: the fixed rest.
    :param values: parameter name -> value (see :data:`PARAMETERS`).
    :param experiments: the runs.
    :return: the stacked residual (1e3 everywhere a value is refused or diverges).
    """
    try:
        cfg, gain = with_values(config, values)
    except ValueError:  # ConfigError: a value the schema refuses
        return np.full(sum(s.measured.size for e in experiments for s in e.signals), 1e3)
    parts = []
    for e in experiments:
        try:
            preds = _predictions(cfg, gain, e)
        except (NonFiniteStateError, ModelInputError):  # diverged (within an RK4 step)
            preds = [np.full_like(s.measured, 1e3 * s.scale) for s in e.signals]
        parts += [(s.measured - p) / s.scale for s, p in zip(e.signals, preds)]
    return np.concatenate(parts)


# ----------------------------------------------------------------------------- the fit
def _delay_step_s(config: Config) -> float:
    """The delay's resolution: one plant (RK4) step, as the simulator acts a delay."""
    return period_ns(config.plant.physics_rate_hz) / NS_PER_S


def log_jacobian(
    config: Config,
    names: Sequence[str],
    values: Mapping[str, float],
    experiments: Sequence[Experiment],
    r0: FloatArray,
) -> FloatArray:
    """d residual / d ln(p) by forward differences (relative step DIFF_STEP).

    The delay acts in whole plant steps ``h``: its column is the central difference over
    one step each way (forward at zero), times ``max(delay, h)``.
    """
    cols = []
    for n in names:
        if n == DELAY:
            h, d = _delay_step_s(config), values[n]
            up, down = dict(values), dict(values)
            up[n] = d + h
            r_up = residuals(config, up, experiments)
            if d >= h:
                down[n] = d - h
                col = (r_up - residuals(config, down, experiments)) / (2.0 * h)
            else:
                col = (r_up - r0) / h
            cols.append(col * max(d, h))
            continue
        v = dict(values)
        v[n] = values[n] * (1.0 + DIFF_STEP)
        cols.append((residuals(config, v, experiments) - r0) / math.log1p(DIFF_STEP))
    return np.column_stack(cols) if cols else np.zeros((r0.size, 0))


def _solve(
    config: Config,
    start: Mapping[str, float],
    values: Mapping[str, float],
    fitted: Sequence[str],
    experiments: Sequence[Experiment],
    max_nfev: int,
) -> tuple[dict[str, float], int]:
    """Least squares on the factors ``fitted / start`` from ``values`` (the rest held)."""
    from scipy.optimize import least_squares

    if not fitted:
        return dict(values), 0

    def fun(factors: FloatArray) -> FloatArray:
        v = dict(values)
        v.update({n: start[n] * float(f) for n, f in zip(fitted, factors)})
        return residuals(config, v, experiments)

    x0 = np.clip([values[n] / start[n] for n in fitted], FACTOR_MIN, FACTOR_MAX)
    sol = least_squares(
        fun,
        x0,
        bounds=(FACTOR_MIN, FACTOR_MAX),
        method='trf',
        x_scale=1.0,
        diff_step=DIFF_STEP,
        max_nfev=max_nfev,
        xtol=1e-10,
        ftol=1e-10,
        gtol=1e-10,
    )
    out = dict(values)
    out.update({n: start[n] * float(f) for n, f in zip(fitted, sol.x)})
    return out, int(sol.nfev)


def _profile_delay(
    config: Config,
    start: Mapping[str, float],
    values: Mapping[str, float],
    fitted: Sequence[str],
    experiments: Sequence[Experiment],
    max_nfev: int,
) -> tuple[dict[str, float], int]:
    """The delay in whole plant steps minimising the residual, the rest refitted.

    A profile search: ``fitted`` are fitted at the configured delay (as the simulator
    acts it, rounded up to a step), then the delay walks one step at a time, towards
    the lower neighbour, while the sum of squares falls, ``fitted`` refitted at each
    delay tried (warm start from the neighbour): the chosen delay is a local minimum of
    the profile on the step grid within ``[0, DELAY_MAX_S]``.  (A scan with the other
    parameters held does not work: fitted at a wrong delay, the lag absorbs it.)
    """
    h_ns = period_ns(config.plant.physics_rate_hz)
    k_max = -(-int(DELAY_MAX_S * NS_PER_S) // h_ns)
    tried: dict[int, tuple[float, dict[str, float]]] = {}
    nfev = 0

    def ssr(v: Mapping[str, float]) -> float:
        r = residuals(config, v, experiments)
        return float(r @ r)

    def at(k: int, warm: Mapping[str, float]) -> None:
        nonlocal nfev
        v = dict(warm)
        v[DELAY] = k * h_ns / NS_PER_S
        v, n = _solve(config, start, v, fitted, experiments, max_nfev)
        nfev += n + 1
        tried[k] = (ssr(v), v)

    k = min(-(-int(round(values[DELAY] * NS_PER_S)) // h_ns), k_max)
    at(k, values)
    moved = True
    while moved:
        moved = False
        for kk in (k - 1, k + 1):
            if 0 <= kk <= k_max and kk not in tried:
                at(kk, tried[k][1])
            if kk in tried and tried[kk][0] < tried[k][0]:
                k, moved = kk, True
                break
    return tried[k][1], nfev


def _stage(
    experiments: Sequence[Experiment], horizon_s: float | None, names: Sequence[str]
) -> list[Experiment]:
    """The signals ``names`` of each run, up to ``horizon_s`` after its start (all: None)."""
    out = []
    for e in experiments:
        m = e.grid_ns.size
        if horizon_s is not None:
            m = int(np.searchsorted(e.grid_ns, e.t0_ns + int(horizon_s * NS_PER_S), 'right'))
        signals = []
        for s in e.signals:
            keep = s.rows < m
            if s.name in names and np.count_nonzero(keep) >= 3:
                signals.append(
                    dataclasses.replace(s, rows=s.rows[keep], measured=s.measured[keep])
                )
        if signals:
            out.append(
                dataclasses.replace(
                    e,
                    grid_ns=e.grid_ns[:m],
                    signals=tuple(signals),
                    segment_rows=e.segment_rows[e.segment_rows < m - 1],
                )
            )
    return out


def _staged_start(
    config: Config,
    start: Mapping[str, float],
    fitted: Sequence[str],
    experiments: Sequence[Experiment],
    max_nfev: int,
) -> tuple[dict[str, float], int]:
    """A start for the full fit: the attitude first, on a short horizon, then whole.

    Why staged: the attitude of a run is a lightly damped oscillation (roll and pitch
    0.22 s); with the stiffness (GM) 2x off the simulated phase slips by a whole
    period within a few seconds, and the sum of squares over a long run then has a
    minimum at every slip: least squares from the configured values ends in one of
    them.  On the first :data:`STAGE_HORIZON_S` the phase error stays under half a
    period from a start up to 2x off, so that fit lands in the true basin; the fit on
    the whole attitude, then (in :func:`identify`) on every signal, refines it.  The
    position (x, y) comes last because it integrates every attitude error: it
    dominates the sum of squares of a long run while the attitude is wrong.
    """
    values, nfev = dict(start), 0

    def shape(runs: Sequence[Experiment]) -> list[tuple[str, list[tuple[str, int]]]]:
        return [(e.name, [(s.name, s.measured.size) for s in e.signals]) for e in runs]

    # A stage that compares what the one before it (or the full fit) compares is
    # skipped: runs no longer than the horizon need none of the short ones.
    seen = [shape(experiments)]
    for horizon, names in STAGES:
        stage = _stage(experiments, horizon, names)
        if not stage or shape(stage) in seen:
            continue
        seen.append(shape(stage))
        values, used = _solve(config, start, values, fitted, stage, max_nfev)
        nfev += used
    return values, nfev


def _fits(
    config: Config,
    before: Mapping[str, float],
    after: Mapping[str, float],
    experiments: Sequence[Experiment],
    sigma: FloatArray,
) -> tuple[SignalResidual, ...]:
    cb, gb = with_values(config, before)
    ca, ga = with_values(config, after)
    out: list[SignalResidual] = []
    for e in experiments:
        for s, pb, pa in zip(e.signals, _predictions(cb, gb, e), _predictions(ca, ga, e)):
            resid = (s.measured - pa) / s.scale
            q, q_limit = ljung_box(resid)
            out.append(
                SignalResidual(
                    e.name,
                    s.name,
                    s.unit,
                    s.measured.size,
                    fit_percent(nrmse(s.measured, pb)),
                    fit_percent(nrmse(s.measured, pa)),
                    float(sigma[len(out)]),
                    float(np.sqrt(np.mean(resid**2))),
                    q,
                    q_limit,
                )
            )
    return tuple(out)


def design_rules(
    jf: FloatArray, fitted: Sequence[str]
) -> tuple[float, FloatArray, dict[str, str]]:
    """What rule 2 looks at in the Jacobian of the fitted parameters (columns: ln p).

    :param jf: ``(N, p)``, rows the range-normalised residuals.
    :param fitted: the ``p`` names.
    :return: the condition number of the column-normalised ``jf`` (nan without
        columns), the design's correlation ``(J^T J)^-1`` normalised, and each
        parameter weighing more than :data:`NULL_WEIGHT` in a near-null direction
        (singular value below 1 / :data:`MAX_CONDITION` of the largest) with the others
        of it, ``'+'``-joined.
    """
    if not fitted:
        return math.nan, np.eye(0), {}
    norms = np.linalg.norm(jf, axis=0)
    cond = float(np.linalg.cond(jf / np.where(norms > 0, norms, 1.0)))
    # Near-null directions in ln p (relative changes, not normalised: an exact
    # scaling ambiguity of k parameters is then (1, ..., 1) / sqrt(k)).
    null_partners: dict[str, str] = {}
    _, sv, vt = np.linalg.svd(jf, full_matrices=False)
    for s_i, v in zip(sv, vt):
        members = [fitted[int(j)] for j in np.flatnonzero(np.abs(v) > NULL_WEIGHT)]
        if s_i < sv[0] / MAX_CONDITION and len(members) > 1:
            for m in members:
                null_partners[m] = '+'.join(x for x in members if x != m)
    design = np.linalg.pinv(jf.T @ jf)
    d = np.sqrt(np.clip(np.diag(design), 0.0, None))
    d = np.where(d > 0, d, 1.0)
    return cond, design / np.outer(d, d), null_partners


def rule_status(
    k: int,
    fitted: Sequence[str],
    corr: FloatArray,
    null_partners: Mapping[str, str],
    rel_ci95: float,
) -> tuple[str, tuple[float, str]]:
    """Rules 2 and 3 for the fitted parameter ``k``: its status and largest correlation.

    :param k: index in ``fitted``.
    :param fitted: the names.
    :param corr: from :func:`design_rules`.
    :param null_partners: from :func:`design_rules`.
    :param rel_ci95: its 95 % half-width / value.
    :return: ``'correlated'``, ``'uncertain'`` or ``'identified'``, and
        ``(|correlation|, with which)``.
    """
    n = fitted[k]
    others = [(abs(float(corr[k, j])), fitted[j]) for j in range(len(fitted)) if j != k]
    worst = max(others) if others else (0.0, '')
    if n in null_partners:
        return 'correlated', (max(worst[0], MAX_CORRELATION), null_partners[n] or worst[1])
    if worst[0] > MAX_CORRELATION:
        return 'correlated', worst
    if not rel_ci95 <= MAX_REL_CI:
        return 'uncertain', worst
    return 'identified', worst


#: The thrust gain (actual / commanded thrust), the thrust curve's scale.
THRUST_GAIN = 'thrust_gain'
#: |ln thrust gain| the refused signals must ask for before the parameters known only
#: relative to the thrust are refused too (:func:`_thrust_scale_refusals`): 10 %, the
#: recovery target (a thrust that far off moves the yaw's D_N and I_zz by as much).
#: Measured: a thrust 0.8 x commanded asks for -18 %; an unmodelled 3 mm/s current in
#: a closed-loop y step for +5 %; an I_xx 1.5 x not fitted for -0.03 %.
THRUST_SCALE_MIN = 0.1


def _thrust_scale_refusals(
    config: Config,
    values: Mapping[str, float],
    experiments: Sequence[Experiment],
    estimates: list[ParameterEstimate],
    jac: FloatArray,
    names: Sequence[str],
    r: FloatArray,
) -> list[ParameterEstimate]:
    """Refuse, too, an identified parameter that the signals it drives know only
    relative to the thrust curve, once another parameter was refused.

    The fit takes the commanded thrust as the thrust.  One axis's I, D and GM scaled
    with the thrust give the same attitude (a yaw run: I_zz and D_N exactly), so a
    thrust curve 20 % off returns D_N and I_zz 25 % off with a perfect yaw fit; only
    the other axes, where the tilted thrust moves x, y and the heave, show it, as
    refusals.  So when something was refused and one Gauss-Newton step from the
    solution with the thrust gain freed asks for a thrust at least
    :data:`THRUST_SCALE_MIN` off, a parameter whose driven signals' design (its rows of
    the log-Jacobian, the thrust gain's column added) puts it in a near-null direction
    with the thrust gain is refused as well.
    """
    gain = log_jacobian(config, [THRUST_GAIN], {**values, THRUST_GAIN: 1.0}, experiments, r)
    sizes = [s.measured.size for e in experiments for s in e.signals]
    edges = np.concatenate([[0], np.cumsum(sizes)]).astype(int)
    fitted = [p.name for p in estimates if p.status not in ('not excited',)]
    cols = jac[:, [list(names).index(n) for n in fitted]]
    # The thrust the data ask for: one Gauss-Newton step with the thrust gain freed.
    step = -np.linalg.lstsq(np.column_stack([cols, gain]), r, rcond=None)[0]
    asked = math.expm1(float(step[-1]))
    if abs(step[-1]) < THRUST_SCALE_MIN:
        return estimates
    out = []
    for p in estimates:
        if p.status == 'identified':
            k = fitted.index(p.name)
            rows = np.zeros(r.size, dtype=bool)
            for lo, hi in itertools.pairwise(edges):
                if float(np.sqrt(np.mean(cols[lo:hi, k] ** 2))) >= MIN_SENSITIVITY:
                    rows[lo:hi] = True
            sub = np.column_stack([cols[rows], gain[rows]])
            keep = [j for j in range(sub.shape[1]) if np.any(sub[:, j] != 0.0)]
            labels = [(fitted + [THRUST_GAIN])[j] for j in keep]
            _, corr, partners = design_rules(sub[:, keep], labels)
            lean = abs(float(corr[labels.index(p.name), -1])) if THRUST_GAIN in labels else 0.0
            if THRUST_GAIN in partners.get(p.name, '') or lean > MAX_CORRELATION:
                cause = (
                    'known only relative to the thrust curve (a near-null direction with '
                    'thrust_gain in the signals it drives), and the refused signals ask '
                    f'for a thrust {100 * asked:+.0f} % off the commanded: measure the '
                    'thrust curve, or fit thrust_gain where the heave is recorded'
                )
                p = dataclasses.replace(p, status=REFUSED, cause=cause)
        out.append(p)
    return out


def _spread_refusals(
    estimates: list[ParameterEstimate], fitted: Sequence[str], corr: FloatArray
) -> list[ParameterEstimate]:
    """Refuse, too, an identified parameter correlated above :data:`LEAN_CORRELATION`
    with a refused one: its estimate moved with the refused one's error."""
    refused = {p.name for p in estimates if p.status == REFUSED}
    out = []
    for p in estimates:
        if p.status == 'identified' and refused:
            k = fitted.index(p.name)
            lean = max((abs(float(corr[k, fitted.index(r)])), r) for r in refused)
            if lean[0] > LEAN_CORRELATION:
                cause = (
                    f'leans on refused {lean[1]} (correlation {lean[0]:.2f}): '
                    'its estimate moved with that error'
                )
                p = dataclasses.replace(p, status=REFUSED, cause=cause)
        out.append(p)
    return out


def identify(
    config: Config,
    experiments: Sequence[Experiment],
    parameters: Sequence[str] = DEFAULT_PARAMETERS,
    *,
    max_nfev: int = 60,
    segment_s: float | None = None,
) -> IdentificationResult:
    """Fit parameters of the plant model to recorded runs by least squares.

    :param config: the starting values (and everything not fitted).
    :param experiments: runs from :func:`read_experiment` / :func:`experiment_from_series`.
    :param parameters: names from :data:`PARAMETERS`.
    :param max_nfev: cap on the solver's model evaluations.
    :param segment_s: replay every run in segments of this length, each from the
        recorded state (:func:`segmented`: closed-loop and long runs); None: each run
        from its first state only.
    :return: estimates with intervals and status, fit per signal.
    :raises IdentifyError: no runs, an unknown or repeated parameter, a segment
        length that is not > 0.
    """
    if not experiments:
        raise IdentifyError('no run to identify from')
    if segment_s is not None:
        experiments = [segmented(e, segment_s) for e in experiments]
    names = list(parameters)
    if unknown := [n for n in names if n not in PARAMETERS]:
        raise IdentifyError(f'unknown parameter {unknown[0]!r} (known: {", ".join(PARAMETERS)})')
    if len(set(names)) != len(names) or not names:
        raise IdentifyError(f'parameters {names}: need at least one, each once')
    start = {n: parameter_value(config, n) for n in names}
    if zero := [n for n in names if not (start[n] > 0.0 or (n == DELAY and start[n] == 0.0))]:
        raise IdentifyError(
            f'{zero[0]} is configured as {start[zero[0]]}: a fit needs a '
            f'value > 0 to start from (its scale)'
        )
    r0 = residuals(config, start, experiments)
    sens0 = np.sqrt(np.mean(log_jacobian(config, names, start, experiments, r0) ** 2, axis=0))
    fitted = [n for n, s in zip(names, sens0) if s >= MIN_SENSITIVITY]
    continuous = [n for n in fitted if n != DELAY]
    nfev = 1 + len(names)
    warm, used = dict(start), 0
    if segment_s is None:
        warm, used = _staged_start(config, start, continuous, experiments, max_nfev)
    nfev += used
    if DELAY in fitted:
        values, used = _profile_delay(config, start, warm, continuous, experiments, max_nfev)
    else:
        values, used = _solve(config, start, warm, continuous, experiments, max_nfev)
    nfev += used
    r = residuals(config, values, experiments)
    jac = log_jacobian(config, names, values, experiments, r)
    sens = np.sqrt(np.mean(jac**2, axis=0))
    idx = [names.index(n) for n in fitted]
    jf = jac[:, idx]
    # One noise level per run and signal (identify_noise: the sandwich covariance); a
    # run's yaw (segmented: and x, y) has one degree of freedom more per segment, its
    # fitted offset (_predictions).
    signals = [s for e in experiments for s in e.signals]
    offsets = [
        np.unique(_segment_of(e, s.rows)).size if _offset_fitted(e, s.name) else 0
        for e in experiments
        for s in e.signals
    ]
    noise = per_signal_covariance(jf, r, [s.measured.size for s in signals], offsets)
    # The interval: each signal's own noise.  The correlation (rule 2) is the
    # design's, (J^T J)^-1 on the range-normalised signals, whatever their noise.
    sigma_log = np.sqrt(np.clip(np.diag(noise.cov), 0.0, None))
    cond, corr, null_partners = design_rules(jf, fitted)
    fits = _fits(config, start, values, experiments, noise.sigma)
    floors = [
        SEGMENT_FLOOR if e.segment_rows.size else WHITE_FLOOR
        for e in experiments
        for _ in e.signals
    ]
    checks = [
        SignalCheck(
            f'{f.experiment} {f.name}',
            f.fit_before_pct,
            f.fit_after_pct,
            f.rms,
            f.q,
            f.q_limit,
            floor,
        )
        for f, floor in zip(fits, floors)
    ]
    sizes = [s.measured.size for s in signals]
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
        # sigma of ln p -> sigma of p (first order); the delay's resolution is one step.
        ci = Z95 * float(sigma_log[k]) * values[n]
        if n == DELAY:
            ci = max(ci, 0.5 * _delay_step_s(config))
        rel = ci / abs(values[n]) if values[n] else math.inf
        status, worst = rule_status(k, fitted, corr, null_partners, rel)
        # The gate (identify_gate): did the fit find the data's minimum?
        factor = values[n] / start[n] if start[n] else 1.0
        cause = refusal(factor, jac[:, i], sizes, checks) if status == 'identified' else ''
        if cause:
            status = REFUSED
        estimates.append(
            ParameterEstimate(
                n, unit, start[n], values[n], ci, float(sens[i]), worst, status, cause
            )
        )
    estimates = _spread_refusals(estimates, fitted, corr)
    if THRUST_GAIN not in names and any(p.status == REFUSED for p in estimates):
        estimates = _thrust_scale_refusals(config, values, experiments, estimates, jac, names, r)
    skipped = tuple(f'{e.name}: {s}' for e in experiments for s in e.skipped)
    return IdentificationResult(
        tuple(estimates),
        fits,
        skipped,
        cond,
        noise.pooled_sigma,
        nfev,
        config,
        segment_s,
    )


def identify_bags(
    bags: Sequence[PathLike],
    config: Config,
    parameters: Sequence[str] = DEFAULT_PARAMETERS,
    *,
    namespace: str | None = None,
    sensors: bool = False,
    segment_s: float | None = None,
) -> IdentificationResult:
    """Read each bag and :func:`identify` from all of them together.

    :param bags: bag directories.
    :param config: starting values and the fixed rest.
    :param parameters: names from :data:`PARAMETERS`.
    :param namespace: the vehicle's namespace in every bag (default: the only one).
    :param sensors: use the IMU and LiDAR even where a bag has the ground truth.
    :param segment_s: see :func:`identify`.
    :return: see :func:`identify`.
    :raises BagError: a bag cannot be read or lacks its thrust commands.
    :raises IdentifyError: see :func:`identify`.
    """
    return identify(
        config,
        [read_experiment(b, config, namespace=namespace, sensors=sensors) for b in bags],
        parameters,
        segment_s=segment_s,
    )

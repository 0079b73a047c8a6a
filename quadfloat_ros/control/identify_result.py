# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""System identification: the rules' constants, the parameters, and the result records.

The fit is :mod:`quadfloat_ros.control.identify` (its docstring has the method and the
identifiability rules).  This module does not import rclpy.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
import math
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from quadfloat_ros.params import Config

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
    'motor_tau': ('motor_time_constant_s', None, 's'),
    'motor_delay': ('motor_delay_s', None, 's'),
}
#: The transport delay: fitted by a profile search over whole plant steps
#: (:func:`quadfloat_ros.control.identify.identify`), the rest refitted at each.
DELAY = 'motor_delay'
#: Longest delay the profile search tries, s.
DELAY_MAX_S = 0.5
#: Fitted unless asked otherwise: damping of the axes the impulses excite, restoring,
#: and the moments of inertia (what a real hull gets wrong besides: an
#: I_xx 50 % off and not fitted left the roll unfollowable).  With the commanded
#: thrust taken as the true torque (no ``thrust_gain``) each axis's I, D and GM are
#: separately determined by its attitude (I phi'' + D phi' + m g GM phi = tau, tau
#: known); with ``thrust_gain`` fitted too, only their ratios to it are, unless the
#: heave (ground truth z) separates them.
DEFAULT_PARAMETERS: tuple[str, ...] = (
    'D_X',
    'D_Y',
    'D_K',
    'D_M',
    'D_N',
    'GM_T',
    'GM_L',
    'I_xx',
    'I_yy',
    'I_zz',
)


def parameter_value(config: Config, name: str) -> float:
    """The configured value of an identified parameter (1.0 for the thrust gain)."""
    key, index, _ = PARAMETERS[name]
    if key is None:
        return 1.0
    v = getattr(config.vehicle, key)
    return float(v[index] if index is not None else v)


def with_values(config: Config, values: Mapping[str, float]) -> tuple[Config, float]:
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


def yaml_double(value: float) -> str:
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
    :ivar status: ``identified``, ``not excited``, ``correlated``, ``uncertain`` or
        ``refused`` (passed those rules, failed the gate:
        :mod:`~quadfloat_ros.control.identify_gate`).
    :ivar cause: why it was refused (the signals named), else ``''``.
    """

    name: str
    unit: str
    initial: float
    value: float
    ci95: float
    sensitivity: float
    max_correlation: tuple[float, str]
    status: str
    cause: str = ''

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
    :ivar noise_std: its residual std at the solution, as a fraction of its range, over
        its own degrees of freedom (:mod:`~quadfloat_ros.control.identify_noise`).
    :ivar rms: its residual RMS at the solution, as a fraction of its range.
    :ivar q: the Ljung-Box statistic of that residual
        (:func:`~quadfloat_ros.control.identify_gate.ljung_box`).
    :ivar q_limit: its chi-square limit (white below it).
    """

    experiment: str
    name: str
    unit: str
    samples: int
    fit_before_pct: float
    fit_after_pct: float
    noise_std: float = math.nan
    rms: float = math.nan
    q: float = math.nan
    q_limit: float = math.nan


@dataclass(frozen=True)
class IdentificationResult:
    """Outcome of :func:`identify`.

    :ivar estimates: one per parameter asked for.
    :ivar fits: one per compared signal and run.
    :ivar skipped: signals left out, ``run: sentence``.
    :ivar condition_number: of the column-normalised Jacobian of the fitted parameters.
    :ivar residual_std: ``s`` (normalised units), the square root of ``SSR / (N - p - k)``
        pooled over the signals (the intervals use each signal's own: ``fits``).
    :ivar evaluations: model evaluations of the fit.
    :ivar base: the configuration the fit started from.
    :ivar segment_s: the runs were replayed in segments of this length from the
        recorded states (None: each from its first state).
    """

    estimates: tuple[ParameterEstimate, ...]
    fits: tuple[SignalResidual, ...]
    skipped: tuple[str, ...]
    condition_number: float
    residual_std: float
    evaluations: int
    base: Config
    segment_s: float | None = None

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
        cfg, _ = with_values(self.base, values)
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
            cause = f' ({p.cause})' if p.cause else ''
            lines.append(f'#   {p.name}: {p.value:.6g} {p.unit}{ci}: {p.status}{cause}')
        lines += ['/**:', '  ros__parameters:', '    vehicle:']
        section = self.vehicle_section()
        if not section:
            lines[-1] += ' {}'
        for key, v in section.items():
            text = (
                ('[' + ', '.join(yaml_double(x) for x in v) + ']')
                if isinstance(v, list)
                else yaml_double(v)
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
            if p.cause:
                lines.append(f'    {p.name} refused: {p.cause}')
        lines.append(
            f'condition number {self.condition_number:.3g}, residual std '
            f"{self.residual_std:.3g} pooled (fraction of each signal's range), "
            f'{self.evaluations} model evaluations'
            + (
                f', replayed in segments of {self.segment_s:g} s from the recorded states'
                if self.segment_s is not None
                else ''
            )
        )
        lines.append(
            f'{"run":<30} {"signal":<6} {"samples":>7} {"fit % before":>12} '
            f'{"fit % after":>11} {"resid. std":>10} {"Ljung-Box Q":>11} {"limit":>6}'
        )
        for f in self.fits:
            lines.append(
                f'{f.experiment[-30:]:<30} {f.name:<6} {f.samples:7d} '
                f'{f.fit_before_pct:12.2f} {f.fit_after_pct:11.2f} {f.noise_std:10.3g} '
                f'{f.q:11.4g} {f.q_limit:6.3g}'
            )
        lines += [f'skipped: {s}' for s in self.skipped]
        return '\n'.join(lines)

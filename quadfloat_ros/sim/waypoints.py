# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""Waypoint scenarios: a table of ``(t_s, x_m, y_m, psi_rad)`` setpoints and its YAML file.

:func:`waypoints` checks a table and makes it a :class:`~quadfloat_ros.sim.scenario.Scenario`;
:func:`load_waypoints_yaml` reads one (format: docs/control.md).  Errors are
:class:`~quadfloat_ros.sim.scenario.ScenarioError`, naming the file, row and field.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import yaml

from quadfloat_ros.sim.scenario import Scenario, ScenarioError, finite_number, positive_number

_WAYPOINT_FIELDS = ('t_s', 'x_m', 'y_m', 'psi_rad')


def waypoints(
    points: Sequence[Sequence[float]],
    duration_s: float,
    interpolation: str = 'hold',
    name: str = 'waypoints',
) -> Scenario:
    """Setpoints from a table of ``(t_s, x_m, y_m, psi_rad)``.

    :param points: rows with strictly increasing times; the first at 0 s.
    :param duration_s: run length, not before the last waypoint.
    :param interpolation: 'hold' (steps, like the paper) or 'linear' (ramps).
    :param name: scenario name.
    :raises ScenarioError: naming the offending row and field.
    """
    rows = []
    for i, point in enumerate(points):
        if isinstance(point, (str, bytes)) or not isinstance(point, Sequence) or len(point) != 4:
            raise ScenarioError(
                f'{name}: waypoints[{i}] = {point!r}: must be [t_s, x_m, y_m, psi_rad]'
            )
        rows.append(
            tuple(
                finite_number(f'{name}: waypoints[{i}].{f}', v)
                for f, v in zip(_WAYPOINT_FIELDS, point)
            )
        )
    if not rows:
        raise ScenarioError(f'{name}: waypoints: at least one is needed')
    for i in range(1, len(rows)):
        if rows[i][0] <= rows[i - 1][0]:
            raise ScenarioError(
                f'{name}: waypoints[{i}].t_s = {rows[i][0]!r}: times must '
                f'increase (previous {rows[i - 1][0]!r})'
            )
    if rows[0][0] != 0.0:
        raise ScenarioError(
            f'{name}: waypoints[0].t_s = {rows[0][0]!r}: the first waypoint must be at 0 s'
        )
    duration = positive_number(f'{name}: duration_s', duration_s)
    if duration < rows[-1][0]:
        raise ScenarioError(
            f'{name}: duration_s = {duration_s!r}: ends before the last '
            f'waypoint at {rows[-1][0]} s'
        )
    if interpolation not in ('hold', 'linear'):
        raise ScenarioError(f'{name}: interpolation = {interpolation!r}: must be hold or linear')
    return Scenario(
        name=name,
        duration_s=duration,
        kind='setpoint',
        breakpoints=tuple(rows),
        interpolation=interpolation,
        description=f'{len(rows)} waypoints ({interpolation})',
    )


def load_waypoints_yaml(path: Path) -> Scenario:
    """Read a waypoint scenario file.

    Format::

        name: box                     # optional, default: the file stem
        duration_s: 60.0
        interpolation: hold           # optional: hold (default) or linear
        waypoints:                    # [t_s, x_m, y_m, psi_rad] or a mapping of those keys
          - [0.0, 0.0, 0.0, 0.0]
          - {t_s: 10.0, x_m: 0.1, y_m: 0.0, psi_rad: 0.0}

    :param path: the YAML file.
    :return: the scenario.
    :raises ScenarioError: naming the file and the offending key or row.
    """
    path = Path(path)
    try:
        data = yaml.safe_load(path.read_text())
    except OSError as exc:
        raise ScenarioError(f'{path}: cannot read ({exc.strerror})') from None
    except yaml.YAMLError as exc:
        raise ScenarioError(f'{path}: not valid YAML ({exc})') from None
    if not isinstance(data, dict):
        raise ScenarioError(f'{path}: must be a mapping with duration_s and waypoints')
    known = {'name', 'duration_s', 'interpolation', 'waypoints'}
    unknown = sorted(set(data) - known)
    if unknown:
        raise ScenarioError(
            f'{path}: {unknown[0]}: unknown key (known: {", ".join(sorted(known))})'
        )
    for key in ('duration_s', 'waypoints'):
        if key not in data:
            raise ScenarioError(f'{path}: {key}: missing')
    raw = data['waypoints']
    if not isinstance(raw, list):
        raise ScenarioError(f'{path}: waypoints = {raw!r}: must be a list')
    rows = []
    for i, item in enumerate(raw):
        if isinstance(item, dict):
            missing = [f for f in _WAYPOINT_FIELDS if f not in item]
            extra = sorted(set(item) - set(_WAYPOINT_FIELDS))
            if missing or extra:
                bad = f'missing {missing[0]}' if missing else f'unknown key {extra[0]}'
                raise ScenarioError(
                    f'{path}: waypoints[{i}]: {bad} (keys: {", ".join(_WAYPOINT_FIELDS)})'
                )
            rows.append([item[f] for f in _WAYPOINT_FIELDS])
        else:
            rows.append(item)
    name = data.get('name', path.stem)
    if not isinstance(name, str):
        raise ScenarioError(f'{path}: name = {name!r}: must be a string')
    try:
        return waypoints(rows, data['duration_s'], data.get('interpolation', 'hold'), name)
    except ScenarioError as exc:
        raise ScenarioError(f'{path}: {exc}') from None

# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The files of a Monte-Carlo (``quadfloat montecarlo``): per vehicle, summary, worst, figure.

:func:`write_outputs` writes them for a
:class:`~quadfloat_ros.analysis.montecarlo.MonteCarloResult`; docs/montecarlo.md lists
their columns.  No rclpy.
"""

from __future__ import annotations

from collections.abc import Sequence
import csv
import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from quadfloat_ros.analysis.montecarlo import COLUMN_NAMES, PERTURBED, MonteCarloResult
from quadfloat_ros.analysis.paper import METRICS

__all__ = ['summary_rows', 'write_outputs']


def _vehicle_row(result: MonteCarloResult, i: int) -> dict[str, Any]:
    row: dict[str, Any] = {
        'vehicle': i,
        'sensor_seed': result.sensor_seeds[i],
        'status': result.status[i],
    }
    for j, name in enumerate(result.names):
        key, index = PERTURBED[name]
        v = result.vehicles[i]
        if not math.isnan(result.factors[i, j]):
            value = getattr(v, key)
            row[f'{name}_factor'] = round(float(result.factors[i, j]), 6)
            row[name] = float(value if index is None else value[index])
    if result.currents is not None and result.current_factors is not None:
        row['current_speed_m_s_factor'] = round(float(result.current_factors[i]), 6)
        row['current_speed_m_s'] = result.currents[i].current_speed_m_s
        row['current_seed'] = result.currents[i].current_seed
    for m in METRICS:
        row[m] = float(result.values[m][i])
        row[f'{m}_deviation_pct'] = float(result.deviation_pct[m][i])
        row[f'{m}_pass'] = bool(result.passed[m][i])
    row['settled'] = bool(result.settled[i])
    row['all_pass'] = bool(result.all_passed[i])
    row['max_tilt_rad'] = float(result.max_tilt_rad[i])
    return row


def _write_csv(path: Path, rows: Sequence[dict[str, Any]]) -> None:
    with path.open('w', newline='') as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)


def summary_rows(result: MonteCarloResult) -> list[dict[str, Any]]:
    """Per metric: the paper's figure, the distribution and the fraction within tolerance.

    :param result: a Monte-Carlo result.
    :return: one row per metric, then one for all metrics together.
    """
    rows = []
    for m in METRICS:
        v = result.values[m]
        ok = v[np.isfinite(v)]
        q = np.percentile(ok, [5, 50, 95]) if ok.size else [math.nan] * 3
        rows.append(
            {
                'signal': result.signal,
                'metric': m,
                'paper': result.paper_value(m),
                'column': result.column,
                'n': result.n,
                'defined': int(ok.size),
                'min': float(ok.min()) if ok.size else math.nan,
                'p5': float(q[0]),
                'median': float(q[1]),
                'p95': float(q[2]),
                'max': float(ok.max()) if ok.size else math.nan,
                'fraction_within': float(result.passed[m].mean()),
            }
        )
    rows.append(
        {
            'signal': result.signal,
            'metric': 'all',
            'paper': math.nan,
            'column': result.column,
            'n': result.n,
            'defined': int(sum(s == 'ok' for s in result.status)),
            'min': math.nan,
            'p5': math.nan,
            'median': math.nan,
            'p95': math.nan,
            'max': math.nan,
            'fraction_within': float(result.all_passed.mean()),
        }
    )
    return rows


def write_outputs(result: MonteCarloResult, out: Path) -> list[Path]:
    """Write ``vehicles.csv``, ``summary.csv``, ``worst.csv``, ``worst.json`` and the
    histogram figure (``histograms.png`` and its SVG twin) into ``out``.

    :param result: a Monte-Carlo result.
    :param out: the directory (created).
    :return: the files written.
    """
    from quadfloat_ros.analysis.plotting import draw_montecarlo, save

    out.mkdir(parents=True, exist_ok=True)
    rows = [_vehicle_row(result, i) for i in range(result.n)]
    files = [out / 'vehicles.csv', out / 'summary.csv', out / 'worst.csv', out / 'worst.json']
    _write_csv(files[0], rows)
    _write_csv(files[1], summary_rows(result))
    worst = [rows[i] for i in result.worst()]
    _write_csv(files[2], worst)
    meta = {
        'scenario': result.scenario,
        'n': result.n,
        'spread_pct': result.spread_pct,
        'tolerance_pct': result.tolerance_pct,
        'column': result.column,
        'seed': result.seed,
        'run_time_s': result.run_time_s,
        'worst': worst,
    }
    files[3].write_text(json.dumps(meta, indent=2, allow_nan=True) + '\n')
    drawn = draw_montecarlo(
        {m: result.values[m] for m in METRICS},
        {m: result.paper_value(m) for m in METRICS},
        {m: float(result.passed[m].mean()) for m in METRICS},
        signal=result.signal,
        tolerance_pct=result.tolerance_pct,
        reference=COLUMN_NAMES[result.column],
        title=(
            f'Monte-Carlo {result.scenario}: {result.n} vehicles, parameters within '
            f'±{result.spread_pct:g} %\n{result.all_passed.mean():.1%} of them within '
            f'±{result.tolerance_pct:g} % of the {COLUMN_NAMES[result.column]} on every metric'
        ),
    )
    files += save(drawn, out / 'histograms.png')
    return files

# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""Monte-Carlo of Table 1: N vehicles with parameters drawn within +-PCT, one batch run.

:func:`run_montecarlo` draws the fleet (one seeded generator), runs it on
:func:`~quadfloat_ros.sim.batch.simulate_batch` and measures each vehicle with Table 1's
definitions and pass rule (:mod:`~quadfloat_ros.analysis.paper`); what is drawn and why:
docs/montecarlo.md.  Ours: the draws and the bookkeeping (the files:
:mod:`~quadfloat_ros.analysis.montecarlo_report`).  No rclpy.
"""

from __future__ import annotations

from collections.abc import Sequence
import concurrent.futures
import dataclasses
from dataclasses import dataclass
import itertools
import math
import time

import numpy as np
import numpy.typing as npt

from quadfloat_ros.analysis.errors import MonteCarloError
from quadfloat_ros.analysis.metrics import StepMetrics
from quadfloat_ros.analysis.paper import (
    METRICS,
    TABLE_1,
    TOLERANCE_PCT,
    Table1Metrics,
    compare,
    psi_stair_metrics,
    y_step_metrics,
)
from quadfloat_ros.model.current import water_current
from quadfloat_ros.params import Config, EnvironmentParams, VehicleParams, build_section
from quadfloat_ros.sim.batch import BatchRun, simulate_batch
from quadfloat_ros.sim.scenario import build_scenario

__all__ = [
    'MonteCarloError',
    'MonteCarloResult',
    'PERTURBED',
    'SCENARIO_SIGNALS',
    'draw_vehicles',
    'run_montecarlo',
    'uniform_factors',
    'COLUMNS',
    'COLUMN_NAMES',
    'WORST_COUNT',
]

FloatArray = npt.NDArray[np.float64]

#: The scenarios a Monte-Carlo runs, and the Table 1 signal each measures.
SCENARIO_SIGNALS = {'y-step': 'y', 'psi-staircase': 'psi'}
#: Perturbed parameters: name -> (vehicle key, index in a tuple-valued key or None).
PERTURBED: dict[str, tuple[str, int | None]] = {
    'mass_kg': ('mass_kg', None),
    'inertia_xx_kg_m2': ('inertia_xx_kg_m2', None),
    'inertia_yy_kg_m2': ('inertia_yy_kg_m2', None),
    'inertia_zz_kg_m2': ('inertia_zz_kg_m2', None),
    'damping_x': ('damping_linear', 0),
    'damping_y': ('damping_linear', 1),
    'damping_roll': ('damping_linear', 3),
    'damping_pitch': ('damping_linear', 4),
    'damping_yaw': ('damping_linear', 5),
    'metacentric_height_transverse_m': ('metacentric_height_transverse_m', None),
    'metacentric_height_longitudinal_m': ('metacentric_height_longitudinal_m', None),
    'motor_time_constant_s': ('motor_time_constant_s', None),
    'motor_delay_s': ('motor_delay_s', None),
}
#: Table 1's columns a fleet is compared with, and the configuration each one is for:
#: 'sim' the paper's simulation (``paper_sim.paper_sim_config``: motors off, the first
#: calibration), 'exp' its experiment (the configuration as loaded: the vehicle's).
COLUMNS = ('sim', 'exp')
#: How the figures and files name each column.
COLUMN_NAMES = {'sim': "paper's simulation", 'exp': "paper's experiment"}
#: How many worst vehicles are written out.
WORST_COUNT = 10


def _perturbed(vehicle: VehicleParams) -> list[str]:
    """The names of :data:`PERTURBED` this vehicle section has."""
    return [name for name, (key, _) in PERTURBED.items() if hasattr(vehicle, key)]


def uniform_factors(
    name: str, spread_pct: float, rng: np.random.Generator, size: int | tuple[int, int]
) -> FloatArray:
    """Factors drawn uniformly within 1 +- spread_pct / 100 (the draws' one rule).

    :raises MonteCarloError: naming ``name`` when the spread is not in [0, 100).
    """
    if not (math.isfinite(spread_pct) and 0.0 <= spread_pct < 100.0):
        raise MonteCarloError(f'{name} = {spread_pct!r} %: must be in [0, 100)')
    return 1.0 + spread_pct / 100.0 * rng.uniform(-1.0, 1.0, size=size)


def draw_vehicles(
    vehicle: VehicleParams, n: int, spread_pct: float, rng: np.random.Generator
) -> tuple[list[VehicleParams], FloatArray]:
    """N vehicle sections with each parameter of :data:`PERTURBED` scaled at random.

    :param vehicle: the nominal section.
    :param n: number of vehicles (>= 1).
    :param spread_pct: half-width of the uniform factor, percent (0 <= PCT < 100).
    :param rng: the generator (the same state gives the same fleet).
    :return: the validated sections and the factors (n, len(PERTURBED)) (NaN for a
        parameter the section lacks).
    :raises MonteCarloError: on a bad count or spread, or a drawn vehicle the schema
        rejects (naming its parameter).
    """
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise MonteCarloError(f'n = {n!r}: must be an integer >= 1')
    names = list(PERTURBED)
    factors = uniform_factors('spread', spread_pct, rng, (n, len(names)))
    present = set(_perturbed(vehicle))
    nominal = dataclasses.asdict(vehicle)
    out = []
    for i in range(n):
        values = dict(nominal)
        for j, name in enumerate(names):
            key, index = PERTURBED[name]
            if (
                name not in present
                or (nominal[key] if index is None else nominal[key][index]) == 0
            ):
                factors[i, j] = math.nan  # absent, or zero (a factor leaves it zero)
                continue
            if index is None:
                values[key] = nominal[key] * factors[i, j]
            else:
                row = list(values[key])
                row[index] = nominal[key][index] * factors[i, j]
                values[key] = row
        # The draft m / (rho A_wp) stays: the waterplane area scales with the mass.
        j_mass = names.index('mass_kg')
        values['waterplane_area_m2'] = nominal['waterplane_area_m2'] * factors[i, j_mass]
        try:
            out.append(build_section(VehicleParams, values, 'vehicle'))
        except ValueError as exc:
            raise MonteCarloError(f'vehicle {i} of the draw: {exc}') from None
    return out, factors


def draw_currents(
    environment: EnvironmentParams, n: int, spread_pct: float, rng: np.random.Generator
) -> tuple[list[EnvironmentParams], FloatArray]:
    """N environment sections whose current speed is scaled at random, each with gusts
    of its own (``current_seed`` drawn); the direction and the rest as configured.

    :param environment: the nominal section (with a current).
    :param n: number of vehicles (>= 1).
    :param spread_pct: half-width of the uniform factor on the speed, percent (0 <= PCT < 100).
    :param rng: the generator.
    :return: the validated sections and the (n,) speed factors.
    :raises MonteCarloError: on a bad spread, or a drawn section the schema rejects.
    """
    factors = uniform_factors('current spread', spread_pct, rng, n)
    seeds = rng.integers(0, 2**31 - 2, size=n)
    nominal = dataclasses.asdict(environment)
    out = []
    for i in range(n):
        values = {
            **nominal,
            'current_speed_m_s': nominal['current_speed_m_s'] * float(factors[i]),
            'current_seed': int(seeds[i]),
        }
        try:
            out.append(build_section(EnvironmentParams, values, 'environment'))
        except ValueError as exc:
            raise MonteCarloError(f'current {i} of the draw: {exc}') from None
    return out, factors


@dataclass(frozen=True)
class MonteCarloResult:
    """The fleet, its run and its Table 1 metrics.

    :ivar scenario: the scenario name.
    :ivar signal: Table 1's signal it measures ('y' or 'psi').
    :ivar spread_pct: the draws' half-width.
    :ivar tolerance_pct: the pass band around the paper's column.
    :ivar column: the column compared with, 'sim' or 'exp' (:data:`COLUMNS`).
    :ivar seed: the generator's seed.
    :ivar names: the perturbed parameters (columns of ``factors``).
    :ivar factors: (N, P) factor of each parameter on each vehicle.
    :ivar vehicles: the drawn sections.
    :ivar sensor_seeds: (N,) each vehicle's sensor seed.
    :ivar status: per vehicle 'ok', 'wall' or 'diverged' (:class:`BatchRun`).
    :ivar values: metric -> (N,) our figure (NaN where undefined or failed).
    :ivar settled: (N,) whether the settling time is a settled one.
    :ivar deviation_pct: metric -> (N,) deviation from the paper's simulation column.
    :ivar passed: metric -> (N,) within tolerance (compare()'s rule).
    :ivar max_tilt_rad: (N,) largest |phi|, |theta| after the step.
    :ivar run_time_s: wall time of the batch simulation (with several jobs: of the
        slowest chunk).
    :ivar metrics_time_s: wall time of measuring the runs (likewise).
    :ivar currents: each vehicle's water current (its ``environment`` section), or
        None in still water.
    :ivar current_factors: (N,) the factor on each vehicle's current speed (None:
        still water).
    :ivar current_spread_pct: the half-width of the current speed's draw.
    """

    scenario: str
    signal: str
    spread_pct: float
    tolerance_pct: float
    column: str
    seed: int
    names: tuple[str, ...]
    factors: FloatArray
    vehicles: tuple[VehicleParams, ...]
    sensor_seeds: tuple[int, ...]
    status: tuple[str, ...]
    values: dict[str, FloatArray]
    settled: npt.NDArray[np.bool_]
    deviation_pct: dict[str, FloatArray]
    passed: dict[str, npt.NDArray[np.bool_]]
    max_tilt_rad: FloatArray
    run_time_s: float
    metrics_time_s: float
    currents: tuple[EnvironmentParams, ...] | None = None
    current_factors: FloatArray | None = None
    current_spread_pct: float = 0.0

    @property
    def n(self) -> int:
        """Number of vehicles."""
        return len(self.status)

    @property
    def all_passed(self) -> npt.NDArray[np.bool_]:
        """(N,) every metric within tolerance."""
        return np.logical_and.reduce([self.passed[m] for m in METRICS])

    def paper_value(self, metric: str) -> float:
        """The paper's figure of one metric of this signal, in the column compared with."""
        row = next(r for r in TABLE_1 if r.signal == self.signal and r.metric == metric)
        return row.paper_sim if self.column == 'sim' else row.paper_exp

    def worst(self, count: int = WORST_COUNT) -> list[int]:
        """Indices of the ``count`` worst vehicles: failures first, then by the largest
        deviation over the metrics (an undefined metric counts as infinite)."""
        dev = np.column_stack([self.deviation_pct[m] for m in METRICS])
        dev = np.where(np.isnan(dev), math.inf, dev)
        key = dev.max(axis=1)
        failed = np.array([s != 'ok' for s in self.status])
        order = np.lexsort((-key, ~failed))
        return [int(i) for i in order[:count]]


def _measure(run: BatchRun, i: int, signal: str) -> StepMetrics:
    traj = run.trajectory(i)
    return y_step_metrics(traj) if signal == 'y' else psi_stair_metrics(traj)


@dataclass(frozen=True)
class _Part:
    """The metrics of one chunk of the fleet (what a worker process sends back)."""

    status: tuple[str, ...]
    values: dict[str, FloatArray]
    deviation: dict[str, FloatArray]
    passed: dict[str, npt.NDArray[np.bool_]]
    settled: npt.NDArray[np.bool_]
    max_tilt_rad: FloatArray
    run_time_s: float
    metrics_time_s: float


def _run_chunk(
    config: Config,
    vehicles: Sequence[VehicleParams],
    seeds: Sequence[int],
    scenario: str,
    duration_s: float | None,
    step_s: float,
    tolerance_pct: float,
    column: str,
    currents: Sequence[EnvironmentParams] | None,
) -> _Part:
    """Run and measure one chunk of the fleet (in this process or a worker)."""
    signal = SCENARIO_SIGNALS[scenario]
    n = len(vehicles)
    t0 = time.perf_counter()
    run = simulate_batch(
        config,
        vehicles,
        build_scenario(scenario, config.scenario),
        duration_s=duration_s,
        sensors='models',
        seeds=seeds,
        record=(signal,),
        tilt_from_s=step_s,
        currents=currents,
    )
    run_time = time.perf_counter() - t0
    t0 = time.perf_counter()
    values = {m: np.full(n, math.nan) for m in METRICS}
    deviation = {m: np.full(n, math.nan) for m in METRICS}
    passed = {m: np.zeros(n, dtype=bool) for m in METRICS}
    settled = np.zeros(n, dtype=bool)
    for i in range(n):
        if run.status[i] != 'ok':
            continue
        m = _measure(run, i, signal)
        # Table 1's reading and deviations; the other signal's cells are not used.
        cells = Table1Metrics(y=m, psi=m, max_tilt_y_step_rad=math.nan)
        for row in compare(cells, tolerance_pct, experiment=cells):
            if row.signal != signal:
                continue
            values[row.metric][i] = row.ours
            if column == 'sim':  # compare()'s own pass rule
                deviation[row.metric][i] = row.deviation_pct
                passed[row.metric][i] = row.passed
            else:  # the same against the experiment, whose settling never settled
                dev = row.deviation_exp_pct
                deviation[row.metric][i] = dev
                passed[row.metric][i] = bool(
                    math.isfinite(dev)
                    and dev <= tolerance_pct
                    and (row.ours_settled or not row.paper_exp_settled)
                )
        settled[i] = m.settled
    return _Part(
        run.status,
        values,
        deviation,
        passed,
        settled,
        np.array(run.max_tilt_rad),
        run_time,
        time.perf_counter() - t0,
    )


def run_montecarlo(
    config: Config,
    n: int,
    spread_pct: float,
    *,
    seed: int = 0,
    scenario: str = 'y-step',
    duration_s: float | None = None,
    tolerance_pct: float = TOLERANCE_PCT,
    jobs: int = 1,
    column: str = 'sim',
    current_spread_pct: float | None = None,
) -> MonteCarloResult:
    """Draw N vehicles, run the scenario on all of them at once and measure each.

    :param config: the configuration (its vehicle section is the nominal one).
    :param n: number of vehicles.
    :param spread_pct: parameters drawn within +-spread_pct % of the nominal.
    :param seed: seed of the draws and of the sensor seeds.
    :param scenario: a key of :data:`SCENARIO_SIGNALS`.
    :param duration_s: run length (default the scenario's: 200 s for the y step).
    :param tolerance_pct: the pass band around the paper's column.
    :param column: 'sim' or 'exp': the column of Table 1 compared with (pass the
        configuration that goes with it, see :data:`COLUMNS`).
    :param jobs: processes the fleet is split over (the same result for any count).
    :param current_spread_pct: with a current in ``config.environment``, each vehicle's
        current speed is drawn within +-this % (default ``spread_pct``), its gusts seeded
        apart (:func:`draw_currents`); drawn after everything else, so a fleet in still
        water is the fleet it was.
    :return: the result.
    :raises MonteCarloError: on a bad argument.
    """
    if column not in COLUMNS:
        raise MonteCarloError(f'column = {column!r}: must be one of {", ".join(COLUMNS)}')
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise MonteCarloError(f'jobs = {jobs!r}: must be an integer >= 1')
    if scenario not in SCENARIO_SIGNALS:
        raise MonteCarloError(
            f'scenario = {scenario!r}: must be one of {", ".join(SCENARIO_SIGNALS)}'
        )
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise MonteCarloError(f'seed = {seed!r}: must be an integer >= 0')
    signal = SCENARIO_SIGNALS[scenario]
    rng = np.random.default_rng(seed)
    vehicles, factors = draw_vehicles(config.vehicle, n, spread_pct, rng)
    sensor_seeds = tuple(int(s) for s in rng.integers(0, 2**31 - 2, size=n))
    current_spread = spread_pct if current_spread_pct is None else current_spread_pct
    currents: list[EnvironmentParams] | None = None
    current_factors = None
    if water_current(config.environment) is not None:
        currents, current_factors = draw_currents(config.environment, n, current_spread, rng)
    sc = build_scenario(scenario, config.scenario)
    step_s = sc.change_times_s[0] if sc.change_times_s else 0.0
    bounds = np.linspace(0, n, min(jobs, n) + 1).astype(int)
    chunks = [
        (
            config,
            vehicles[a:b],
            sensor_seeds[a:b],
            scenario,
            duration_s,
            step_s,
            tolerance_pct,
            column,
            None if currents is None else currents[a:b],
        )
        for a, b in itertools.pairwise(bounds)
    ]
    if len(chunks) == 1:
        parts = [_run_chunk(*chunks[0])]
    else:
        # Each vehicle's run depends on its own parameters and seeds only, so the
        # chunks' results are those of one batch, whatever the split.
        with concurrent.futures.ProcessPoolExecutor(len(chunks)) as pool:
            parts = list(pool.map(_run_chunk, *zip(*chunks)))
    values = {m: np.concatenate([p.values[m] for p in parts]) for m in METRICS}
    deviation = {m: np.concatenate([p.deviation[m] for p in parts]) for m in METRICS}
    passed = {m: np.concatenate([p.passed[m] for p in parts]) for m in METRICS}
    settled = np.concatenate([p.settled for p in parts])
    status = tuple(s for p in parts for s in p.status)
    tilt = np.concatenate([p.max_tilt_rad for p in parts])
    run_time = max(p.run_time_s for p in parts)
    metrics_time = max(p.metrics_time_s for p in parts)
    return MonteCarloResult(
        scenario=scenario,
        signal=signal,
        spread_pct=float(spread_pct),
        tolerance_pct=float(tolerance_pct),
        column=column,
        seed=seed,
        names=tuple(PERTURBED),
        factors=factors,
        vehicles=tuple(vehicles),
        sensor_seeds=sensor_seeds,
        status=status,
        values=values,
        settled=settled,
        deviation_pct=deviation,
        passed=passed,
        max_tilt_rad=tilt,
        run_time_s=run_time,
        metrics_time_s=metrics_time,
        currents=None if currents is None else tuple(currents),
        current_factors=current_factors,
        current_spread_pct=float(current_spread) if currents is not None else 0.0,
    )

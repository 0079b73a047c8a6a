# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The report of ``quadfloat tune``: the margins and the robust design as tables and plots.

The computation is :mod:`quadfloat_ros.control.robustness`; this module formats it, runs
python-control's cross-check and draws the figures (matplotlib, Agg).
"""

from __future__ import annotations

from collections.abc import Mapping
import math
from pathlib import Path
from typing import Any

import control
import numpy as np

from quadfloat_ros.analysis import paper, plotting
from quadfloat_ros.analysis.montecarlo import draw_vehicles
from quadfloat_ros.cli.errors import ExitCode
from quadfloat_ros.control import estimator_loop, robustness, tuning
from quadfloat_ros.control.margins import gain_margin_interval
from quadfloat_ros.control.robustness import LoopMargins, RobustTarget
from quadfloat_ros.control.tuning import ActuatorModel
from quadfloat_ros.params import Config

__all__ = [
    'TuneResult',
    'compute',
    'margins_table',
    'feedforward_table',
    'plant_set_table',
    'worst_figures',
    'gains_table',
    'table1_table',
    'write_plots',
    'run_tune',
    'AXIS_LABELS',
]

AXIS_LABELS = {'x': 'x', 'y': 'y', 'yaw': 'psi'}
#: The plant set of the margins with the estimator: vehicles drawn as the Monte-Carlo
#: draws them (every perturbed parameter within the spread), seed 0.
PLANT_SET_SIZE = 8
PLANT_SET_SPREAD_PCT = 10.0
_METRIC_LABELS = {
    'rise_time_0_100_s': 'rise time 0-100 %',
    'peak_time_s': 'peak time',
    'peak': 'peak',
    'settling_time_2pct_s': 'settling 2 %',
}
_STEP_SIZE = {'y': robustness.Y_STEP_M, 'psi': robustness.PSI_STAIR_RAD}
_SIGNAL_AXIS = {'y': 'y', 'psi': 'yaw'}


class TuneResult:
    """Everything ``quadfloat tune`` prints and plots."""

    def __init__(
        self, config: Config, actuators: Mapping[str, ActuatorModel], target: RobustTarget
    ) -> None:
        self.config = config
        self.actuators = dict(actuators)
        self.target = target
        self.plants = {
            axis: tuning.loop_plant(axis, config.vehicle, config.controller.base_thrust_n)
            for axis in tuning.LOOP_AXES
        }
        self.configured = robustness.configured_gains(config.controller)
        self.report = robustness.robustness_report(
            config.vehicle, config.controller, self.actuators
        )
        self.robust_params, self.designs = robustness.robust_controller(
            config.vehicle, config.controller, self.actuators, target
        )
        self.robust_gains = {a: (d.kp, d.ki) for a, d in self.designs.items()}
        #: With the feed-forward on: ``{(which, axis, with_actuator): (PI alone, with the
        #: estimator)}``, each as (margins, the gain factors' stable range).
        self.feedforward: dict[tuple[str, str, bool], tuple[Any, Any]] = {}
        if config.controller.disturbance_feedforward:
            order = self._order = next(iter(self.actuators.values())).pade_order
            self.paths = {
                axis: estimator_loop.estimator_path(config, axis, order)
                for axis in tuning.LOOP_AXES
            }
            for which in ('configured', 'robust'):
                for axis in tuning.LOOP_AXES:
                    for with_act in (False, True):
                        self.feedforward[(which, axis, with_act)] = self._feedforward(
                            which, axis, with_act
                        )
            self.plant_set = self._plant_set()

    def _plant_set(self) -> dict[tuple[str, str], tuple[dict[str, Any], dict[str, Any]]]:
        """The worst figures over the drawn plant set, PI alone and with the estimator
        (which keeps the configured vehicle's model): ``{(which, axis): (pi, est)}``."""
        vehicles, _ = draw_vehicles(
            self.config.vehicle, PLANT_SET_SIZE, PLANT_SET_SPREAD_PCT, np.random.default_rng(0)
        )
        nominal = tuning.vehicle_actuator(self.config.vehicle, self._order)
        out = {}
        for which in ('configured', 'robust'):
            for axis in tuning.LOOP_AXES:
                kp, ki = self.gains(which)[axis]
                pis, ests = [], []
                for v in vehicles:
                    plant = tuning.loop_plant(axis, v, self.config.controller.base_thrust_n)
                    # Each vehicle's own motors where the report has the vehicle's.
                    act = self.actuators[axis]
                    if act == nominal:
                        act = tuning.vehicle_actuator(v, self._order)
                    pis.append(
                        (
                            robustness.loop_margins(plant, kp, ki, act),
                            gain_margin_interval(robustness.loop_response(plant, kp, ki, act)),
                        )
                    )
                    path = self.paths[axis]
                    ests.append(
                        (
                            estimator_loop.feedforward_margins(plant, kp, ki, act, path),
                            gain_margin_interval(
                                estimator_loop.loop_gain(plant, kp, ki, act, path)
                            ),
                        )
                    )
                out[(which, axis)] = (worst_figures(pis), worst_figures(ests))
        return out

    def loop_gain(
        self, which: str, axis: str, with_actuator: bool, estimator: bool
    ) -> estimator_loop.ComplexResponse:
        """``L(j w)`` of one loop, PI alone or with the estimator's feed-forward."""
        kp, ki = self.gains(which)[axis]
        act = self.actuators[axis] if with_actuator else None
        if estimator:
            return estimator_loop.loop_gain(self.plants[axis], kp, ki, act, self.paths[axis])
        return robustness.loop_response(self.plants[axis], kp, ki, act)

    def _feedforward(self, which: str, axis: str, with_act: bool) -> tuple[Any, Any]:
        kp, ki = self.gains(which)[axis]
        act = self.actuators[axis] if with_act else None
        pi = self.margins(which, axis, with_act)
        est = estimator_loop.feedforward_margins(self.plants[axis], kp, ki, act, self.paths[axis])
        return (
            (pi, gain_margin_interval(self.loop_gain(which, axis, with_act, False))),
            (est, gain_margin_interval(self.loop_gain(which, axis, with_act, True))),
        )

    def margins(self, which: str, axis: str, with_actuator: bool) -> LoopMargins:
        """Margins of the 'configured' or 'robust' gains of one loop."""
        if which == 'configured':
            rep = next(r for r in self.report if r.axis == axis)
            return rep.with_actuator if with_actuator else rep.ideal
        d = self.designs[axis]
        return d.margins if with_actuator else d.margins_ideal

    def gains(self, which: str) -> dict[str, tuple[float, float]]:
        """``{axis: (kp, ki)}`` of 'configured' or 'robust'."""
        return self.configured if which == 'configured' else self.robust_gains

    def prediction(
        self, which: str, signal: str, with_actuator: bool
    ) -> robustness.StepPrediction:
        """Table 1's figures of the linear model for 'y' or 'psi'."""
        axis = _SIGNAL_AXIS[signal]
        kp, ki = self.gains(which)[axis]
        return robustness.predict_table1(
            self.plants[axis],
            kp,
            ki,
            self.actuators[axis] if with_actuator else None,
            _STEP_SIZE[signal],
        )

    def python_control_difference(self) -> float:
        """Largest relative difference of our margins from python-control's (rational
        loop: the delay as its Pade approximant, our margins of that same loop)."""
        worst = 0.0
        for which in ('configured', 'robust'):
            for axis in tuning.LOOP_AXES:
                kp, ki = self.gains(which)[axis]
                act = self.actuators[axis]
                rational = tuning.with_actuator(self.plants[axis], act)
                ours = robustness.loop_margins(rational, kp, ki, None)
                theirs = robustness.python_control_margins(self.plants[axis], kp, ki, act)
                pairs = [
                    (ours.gain_margin, theirs['gain_margin']),
                    (ours.phase_margin_deg, theirs['phase_margin_deg']),
                    (ours.max_sensitivity, theirs['max_sensitivity']),
                    (ours.disk_margin, theirs['disk_margin']),
                ]
                if ours.stable:
                    pairs.append((ours.delay_margin_s, theirs['delay_margin_s']))
                for a, b in pairs:
                    if math.isinf(a) and math.isinf(b):
                        continue
                    worst = max(worst, abs(a - b) / max(abs(b), 1e-12))
        return worst


def compute(
    config: Config, actuators: Mapping[str, ActuatorModel], target: RobustTarget
) -> TuneResult:
    """Report and design for one configuration (raises ``DesignError``)."""
    return TuneResult(config, actuators, target)


def _f(value: float | None, digits: int = 3) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return '-'
    if math.isinf(value):
        return 'inf'
    return f'{value:.{digits}g}'


def margins_table(result: TuneResult) -> str:
    """Markdown table: margins of the configured and robust gains, without/with motors."""
    lines = [
        '| gains | loop | actuator | closed loop | GM | PM deg | wc rad/s | DM s '
        '| disk alpha | disk GM | disk PM deg | Ms |',
        '|---|---|---|---|---|---|---|---|---|---|---|---|',
    ]
    for which in ('configured', 'robust'):
        for axis in tuning.LOOP_AXES:
            for with_act in (False, True):
                m = result.margins(which, axis, with_act)
                act = result.actuators[axis].describe() if with_act else 'none'
                # Disk margins and Ms describe a stable loop only: '-' otherwise.
                robust_cells = (
                    [
                        _f(m.delay_margin_s),
                        _f(m.disk_margin),
                        _f(m.disk_gain_margin),
                        f'{m.disk_phase_margin_deg:.1f}',
                        _f(m.max_sensitivity),
                    ]
                    if m.stable
                    else ['-'] * 5
                )
                lines.append(
                    f'| {which} | {AXIS_LABELS[axis]} | {act} | '
                    f'{"stable" if m.stable else "UNSTABLE"} | {_f(m.gain_margin)} | '
                    f'{m.phase_margin_deg:.1f} | {_f(m.gain_crossover_rad_s)} | '
                    + ' | '.join(robust_cells)
                    + ' |'
                )
    return '\n'.join(lines)


#: The figures the feed-forward table compares, and whether larger is better.
_FEEDFORWARD_FIGURES = (
    ('GM', True),
    ('PM', True),
    ('DM', True),
    ('disk', True),
    ('Ms', False),
)


def _figures(m: LoopMargins, interval: tuple[float, float]) -> dict[str, float]:
    lower, upper = interval
    # The gain factor's distance from 1 to the nearer end of its stable range.
    gm = min(upper, 1.0 / lower if lower > 0.0 else math.inf)
    return {
        'GM': gm,
        'PM': m.phase_margin_deg,
        'DM': m.delay_margin_s,
        'disk': m.disk_margin,
        'Ms': m.max_sensitivity,
    }


def feedforward_table(result: TuneResult) -> str:
    """Markdown table: each loop's margins, PI alone / with the estimator's feed-forward
    (the loop broken at the plant input), and the figures the estimator worsens."""
    lines = [
        '| gains | loop | actuator | closed loop | gain range | PM deg | wc rad/s | DM s '
        '| disk alpha | Ms | worse with the estimator |',
        '|---|---|---|---|---|---|---|---|---|---|---|',
    ]
    for (which, axis, with_act), pair in result.feedforward.items():
        act = result.actuators[axis].describe() if with_act else 'none'
        (pi, pi_range), (est, est_range) = pair

        def cell(
            get: Any,
            digits: int = 3,
            pi: LoopMargins = pi,
            est: LoopMargins = est,
        ) -> str:
            return ' / '.join(
                _f(get(m), digits) if m.stable or get is _pm else '-' for m in (pi, est)
            )

        ranges = ' / '.join(
            f'{_f(lo)}-{_f(hi)}' if m.stable else '-'
            for m, (lo, hi) in ((pi, pi_range), (est, est_range))
        )
        if pi.stable and est.stable:
            a, b = _figures(pi, pi_range), _figures(est, est_range)
            worse = [
                name
                for name, larger in _FEEDFORWARD_FIGURES
                if (b[name] < a[name] if larger else b[name] > a[name])
            ]
            verdict = ', '.join(worse) or 'none'
        else:
            verdict = 'unstable' if not est.stable else '-'
        lines.append(
            f'| {which} | {AXIS_LABELS[axis]} | {act} | '
            f'{"stable" if pi.stable else "UNSTABLE"} / '
            f'{"stable" if est.stable else "UNSTABLE"} | {ranges} | '
            f'{cell(_pm, 3)} | {cell(lambda m: m.gain_crossover_rad_s)} | '
            f'{cell(lambda m: m.delay_margin_s)} | {cell(lambda m: m.disk_margin)} | '
            f'{cell(lambda m: m.max_sensitivity)} | {verdict} |'
        )
    return '\n'.join(lines)


def _pm(m: LoopMargins) -> float:
    return m.phase_margin_deg


def worst_figures(pairs: list[tuple[LoopMargins, tuple[float, float]]]) -> dict[str, Any]:
    """The worst of each figure over stable loops, and how many were stable."""
    stable = [_figures(m, r) for m, r in pairs if m.stable]
    worst: dict[str, Any] = {'stable': len(stable), 'of': len(pairs)}
    for name, larger in _FEEDFORWARD_FIGURES:
        values = [f[name] for f in stable]
        worst[name] = (min if larger else max)(values) if values else math.nan
    return worst


def plant_set_table(result: TuneResult) -> str:
    """Markdown table: the worst of each figure over the drawn plant set (the motor
    model in the loop), PI alone / with the estimator."""
    lines = [
        '| gains | loop | stable | GM | PM deg | DM s | disk alpha | Ms '
        '| worse with the estimator |',
        '|---|---|---|---|---|---|---|---|---|',
    ]
    for (which, axis), (pi, est) in result.plant_set.items():
        cells = [' / '.join(_f(w[name], 3) for w in (pi, est)) for name, _ in _FEEDFORWARD_FIGURES]
        worse = [
            name
            for name, larger in _FEEDFORWARD_FIGURES
            if (est[name] < pi[name] if larger else est[name] > pi[name])
        ]
        lines.append(
            f'| {which} | {AXIS_LABELS[axis]} | {pi["stable"]} / {est["stable"]} of '
            f'{pi["of"]} | ' + ' | '.join(cells) + f' | {", ".join(worse) or "none"} |'
        )
    return '\n'.join(lines)


def gains_table(result: TuneResult) -> str:
    """Markdown table: configured and robust gains per loop."""
    lines = [
        '| loop | configured kp | configured ki | robust kp | robust ki | robust wc rad/s '
        '| robust ki/(kp wc) |',
        '|---|---|---|---|---|---|---|',
    ]
    for axis in tuning.LOOP_AXES:
        (kp0, ki0), d = result.configured[axis], result.designs[axis]
        lines.append(
            f'| {AXIS_LABELS[axis]} | {kp0:.5g} | {ki0:.5g} | {d.kp:.5g} | '
            f'{d.ki:.5g} | {d.margins.gain_crossover_rad_s:.4g} | '
            f'{d.ki / (d.kp * d.margins.gain_crossover_rad_s):.3g} |'
        )
    return '\n'.join(lines)


def table1_table(result: TuneResult) -> str:
    """Markdown table: Table 1 against the linear predictions of the three cases."""
    lines = [
        '| signal | metric | paper sim | paper exp | configured, no actuator | '
        'configured, with actuator | robust, with actuator |',
        '|---|---|---|---|---|---|---|',
    ]
    cases = [('configured', False), ('configured', True), ('robust', True)]
    preds = {(s, w, a): result.prediction(w, s, a) for s in paper.SIGNALS for w, a in cases}
    for row in paper.TABLE_1:
        unit = f' {row.unit}'
        exp = f'{row.paper_exp:g}' if row.paper_exp_settled else f'({row.paper_exp:g})'
        cells = []
        for w, a in cases:
            v = preds[(row.signal, w, a)].value(row.metric)
            cells.append(
                'unstable'
                if preds[(row.signal, w, a)].peak is None
                else (_f(v, 4) + unit if v is not None else 'not settled')
            )
        lines.append(
            f'| {AXIS_LABELS.get(row.signal, row.signal)} | '
            f'{_METRIC_LABELS[row.metric]} | {row.paper_sim:g}{unit} | {exp}{unit} | '
            + ' | '.join(cells)
            + ' |'
        )
    return '\n'.join(lines)


def _sensitivity(
    result: TuneResult, which: str, axis: str, with_act: bool, w: np.ndarray
) -> np.ndarray:
    kp, ki = result.gains(which)[axis]
    loop = robustness.loop_response(
        result.plants[axis], kp, ki, result.actuators[axis] if with_act else None
    )
    return np.abs(1.0 / (1.0 + loop(w)))


def write_plots(result: TuneResult, out: Path) -> list[Path]:
    """Write ``sensitivity.png`` and ``tradeoff.png`` (each with its SVG twin) into
    ``out`` in the shared figure style (:mod:`quadfloat_ros.analysis.plotting`); return the PNGs.
    """

    out.mkdir(parents=True, exist_ok=True)
    names = ['sensitivity.png', 'tradeoff.png']
    with plotting.styled() as plt:
        figs = [_draw_sensitivity(result, plt), _draw_tradeoff(result, plt)]
        if result.feedforward:
            figs.append(_draw_feedforward_sensitivity(result, plt))
            names.append('sensitivity_feedforward.png')
    return [plotting.save(fig, out / name)[0] for fig, name in zip(figs, names)]


def _draw_feedforward_sensitivity(result: TuneResult, plt: Any) -> Any:
    """|S| of each loop with the motor model, PI alone and with the estimator."""
    w = np.logspace(-3.0, 2.0, 3000)
    ms_db = 20.0 * math.log10(result.target.max_sensitivity)
    fig, axes = plt.subplots(1, 3, figsize=(13, 6.0))
    for ax, axis in zip(axes, tuning.LOOP_AXES):
        curves = [
            ('configured', False, 'configured gains, PI alone', 'tab:red', '--'),
            ('configured', True, 'configured gains, with the estimator', 'tab:red', '-'),
            ('robust', False, 'robust gains, PI alone', 'tab:blue', '--'),
            ('robust', True, 'robust gains, with the estimator', 'tab:blue', '-'),
        ]
        for which, estimator, label, colour, style in curves:
            pair = result.feedforward[(which, axis, True)]
            m = pair[1 if estimator else 0][0]
            tag = (
                f'PM {m.phase_margin_deg:.1f} deg, Ms {m.max_sensitivity:.2f}'
                if m.stable
                else 'unstable, |S| for reference'
            )
            loop = result.loop_gain(which, axis, True, estimator)
            ax.semilogx(
                w,
                20.0 * np.log10(np.abs(1.0 / (1.0 + loop(w)))),
                style if m.stable else ':',
                color=colour,
                lw=1.6,
                label=f'{label} ({tag})',
            )
        _finish_sensitivity_panel(ax, result, axis, ms_db)
    fig.suptitle(
        "Sensitivity with the disturbance estimator's feed-forward in the loop "
        '(broken at the plant input), linear loop models'
    )
    return fig


def _finish_sensitivity_panel(ax: Any, result: TuneResult, axis: str, ms_db: float) -> None:
    """One sensitivity panel's target line, title, axes and legend (under the panel)."""
    ax.axhline(
        ms_db,
        color='k',
        ls=':',
        lw=1.0,
        label=f'target Ms = {result.target.max_sensitivity:g} ({ms_db:.1f} dB)',
    )
    ax.set_title(f'{plotting.SYMBOLS[axis]} loop, motor model {result.actuators[axis].describe()}')
    ax.set_xlabel('frequency ω (rad/s)')
    ax.set_ylabel('|S(jω)| (dB)')
    ax.set_ylim(-40.0, 25.0)
    ax.grid(True, which='both', alpha=0.3)
    ax.legend(loc='upper center', bbox_to_anchor=(0.5, -0.16))


def _draw_sensitivity(result: TuneResult, plt: Any) -> Any:
    w = np.logspace(-3.0, 2.0, 3000)
    ms_db = 20.0 * math.log10(result.target.max_sensitivity)
    fig, axes = plt.subplots(1, 3, figsize=(13, 6.0))
    for ax, axis in zip(axes, tuning.LOOP_AXES):
        curves = [
            ('configured', False, 'configured gains, ideal motors', '0.45', '--'),
            ('configured', True, 'configured gains, with motor delay', 'tab:red', '-'),
            ('robust', True, 'robust gains, with motor delay', 'tab:blue', '-'),
        ]
        for which, with_act, label, colour, style in curves:
            m = result.margins(which, axis, with_act)
            tag = (
                f'PM {m.phase_margin_deg:.1f} deg, Ms {m.max_sensitivity:.2f}'
                if m.stable
                else 'closed loop unstable'
            )
            if not m.stable:  # |S| of an unstable loop bounds nothing: drawn faint
                style, tag = ':', 'unstable, |S| for reference'
            ax.semilogx(
                w,
                20.0 * np.log10(_sensitivity(result, which, axis, with_act, w)),
                style,
                color=colour,
                lw=1.6,
                label=f'{label} ({tag})',
            )
        _finish_sensitivity_panel(ax, result, axis, ms_db)
    fig.suptitle(
        'Sensitivity S = 1 / (1 + L) of each PI loop before (configured) and '
        'after (robust design), linear loop models'
    )
    return fig


def _draw_tradeoff(result: TuneResult, plt: Any) -> Any:
    fig, axes = plt.subplots(1, 3, figsize=(13, 6.8))
    rise = {r.signal: r.paper_sim for r in paper.TABLE_1 if r.metric == 'rise_time_0_100_s'}
    paper_rise = {'x': rise['y'], 'y': rise['y'], 'yaw': rise['psi']}  # Table 1, sim.
    for ax, axis in zip(axes, tuning.LOOP_AXES):
        _draw_grid(ax, result, axis)
        _draw_designs(ax, result, axis, paper_rise[axis])
        ax.set_yscale('log')
        ax.set_xlim(0.0, max(80.0, result.target.phase_margin_deg + 5.0))
        ax.set_xlabel(f'phase margin with motor {result.actuators[axis].describe()} (°)')
        ax.set_ylabel('rise time $t_r$, 0-100 %, linear (s)')
        ax.set_title(f'{plotting.SYMBOLS[axis]} loop: rise time against phase margin')
        ax.grid(True, which='both', alpha=0.3)
        ax.legend(loc='upper center', bbox_to_anchor=(0.5, -0.16))  # under the panel
    fig.suptitle(
        'Speed against robustness: PI grid (crossover x integral ratio) with the '
        'motor delay in the loop'
    )
    return fig


def _draw_grid(ax: Any, result: TuneResult, axis: str) -> None:
    """The PI grid of one loop, within the target's Ms and not, and its fastest front."""
    ms = result.target.max_sensitivity
    cands = [c for c in result.designs[axis].candidates if c.margins.stable and c.rise_time_s]
    ok = [c for c in cands if c.margins.max_sensitivity <= ms]
    bad = [c for c in cands if c.margins.max_sensitivity > ms]
    ax.scatter(
        [c.margins.phase_margin_deg for c in bad],
        [c.rise_time_s for c in bad],
        s=9,
        color='0.7',
        label=f'grid PI, Ms > {ms:g}',
    )
    ax.scatter(
        [c.margins.phase_margin_deg for c in ok],
        [c.rise_time_s for c in ok],
        s=12,
        color='tab:cyan',
        label=f'grid PI, Ms <= {ms:g}',
    )
    thresholds = np.arange(5.0, max(80.0, result.target.phase_margin_deg + 5.0), 2.5)
    front = [
        (
            p,
            min(
                (
                    c.rise_time_s
                    for c in ok
                    if c.rise_time_s is not None and c.margins.phase_margin_deg >= p
                ),
                default=math.nan,
            ),
        )
        for p in thresholds
    ]
    ax.plot(
        [p for p, _ in front],
        [r for _, r in front],
        '-',
        color='tab:blue',
        lw=1.4,
        drawstyle='steps-post',
        label=f'fastest rise with PM >= abscissa, Ms <= {ms:g}',
    )


def _draw_designs(ax: Any, result: TuneResult, axis: str, paper_rise_s: float) -> None:
    """The target PM, Table 1's rise, the robust design and the configured gains."""
    d = result.designs[axis]
    ax.axvline(
        result.target.phase_margin_deg,
        color='k',
        ls=':',
        lw=1.0,
        label=f'target PM {result.target.phase_margin_deg:g} deg',
    )
    ax.axhline(
        paper_rise_s,
        color='tab:green',
        ls='--',
        lw=1.0,
        label=f'Table 1 {"ψ" if axis == "yaw" else "y"} rise {paper_rise_s} s (paper sim)',
    )
    ax.plot(
        [d.margins.phase_margin_deg],
        [d.step.rise_time_100_s],
        '*',
        ms=15,
        color='tab:blue',
        mec='k',
        label=f'robust design: PM {d.margins.phase_margin_deg:.1f} deg, rise '
        f'{d.step.rise_time_100_s:.3g} s',
    )
    mc = result.margins('configured', axis, True)
    if mc.stable:
        rise_c = robustness.predict_table1(
            result.plants[axis], *result.configured[axis], result.actuators[axis], 1.0
        ).rise_time_0_100_s
        ax.plot(
            [mc.phase_margin_deg],
            [rise_c],
            'X',
            ms=11,
            color='tab:red',
            mec='k',
            label=f'configured gains: PM {mc.phase_margin_deg:.1f} deg, rise {_f(rise_c)} s',
        )
    else:
        ax.plot(
            [],
            [],
            'X',
            ms=11,
            color='tab:red',
            mec='k',
            label=f'configured gains: unstable with the delay (PM {mc.phase_margin_deg:.0f} deg)',
        )


def run_tune(
    config: Config,
    actuators: Mapping[str, ActuatorModel],
    target: RobustTarget,
    out: Path | None,
    config_name: str,
) -> int:
    """Print the report, the design and the Table 1 trade-off; write the plots."""
    result = compute(config, actuators, target)
    acts = ', '.join(f'{AXIS_LABELS[a]} {m.describe()}' for a, m in actuators.items())
    order = next(iter(actuators.values())).pade_order
    print(
        f'quadfloat tune: {config_name}; motor model per loop: {acts} (exact in the '
        f'margins, Pade order {order} for stability and steps); target PM >= '
        f'{target.phase_margin_deg:g} deg and Ms <= {target.max_sensitivity:g} with '
        'the motor model'
    )
    print()
    print(
        'Margins (linear loop models; DM = extra delay to instability; disk = balanced '
        'disk margin, skew 0, disk GM its upper gain factor)'
    )
    print(margins_table(result))
    print()
    if result.feedforward:
        print(
            "With the disturbance estimator's feed-forward (controller.disturbance_feedforward; "
            'the loop broken at the plant input, PI alone / with the estimator; gain range: '
            'the factors on the plant that keep it stable; worse: of GM (nearer end of the '
            'range), PM, DM, disk alpha, Ms)'
        )
        print(feedforward_table(result))
        print()
        print(
            f'Over the plant set: {PLANT_SET_SIZE} vehicles drawn within ±'
            f"{PLANT_SET_SPREAD_PCT:g} % (quadfloat montecarlo's draw, seed 0; each its own "
            "motors), the estimator keeping the configured vehicle's model; the worst of "
            'each figure, PI alone / with the estimator'
        )
        print(plant_set_table(result))
        print()
    print('Robust gains: the fastest 0-100 % rise on the PI grid that meets the target')
    print(gains_table(result))
    print()
    print(
        f'Trade-off against Table 1 (linear closed-loop steps: y step '
        f'{robustness.Y_STEP_M} m, psi stair {robustness.PSI_STAIR_RAD} rad)'
    )
    print(table1_table(result))
    print()
    print(
        f'python-control {control.__version__} (stability_margins, disk_margins) on the '
        'same rational loops: largest relative difference '
        f'{result.python_control_difference():.1e}'
    )
    if out is not None:
        for path in write_plots(result, out):
            print(f'wrote {path}')
    return ExitCode.OK

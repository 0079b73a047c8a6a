# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""How every figure looks: rcParams, symbols, colours, line styles, marks, and saving.

The one style of :mod:`quadfloat_ros.analysis.plotting`: the figure modules beside this
one (and ``quadfloat tune``, the view's render) draw with :func:`styled`, label axes with
:func:`axis_label`, mark Table 1's metrics with :func:`metric_marker` and write with
:func:`save`.  matplotlib is imported on first use, on the Agg backend.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping, Sequence
import contextlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

__all__ = [
    'PNG_DPI',
    'VECTOR_FORMAT',
    'STYLE',
    'SYMBOLS',
    'COLOURS',
    'LINESTYLES',
    'ANGLE_ORDER',
    'REFERENCE_STYLE',
    'MODEL_STYLE',
    'METRIC_COLOURS',
    'SOURCE_MARKERS',
    'STATE_COLUMN',
    'plot_states',
    'UNITS',
    'Drawn',
    'pyplot',
    'styled',
    'axis_label',
    'save',
    'metric_marker',
]

#: Raster resolution: print quality (a 3.5 in column at 300 dpi).
PNG_DPI = 300
#: The vector twin written beside every PNG.
VECTOR_FORMAT = 'svg'

#: The SVGs' id salt: matplotlib salts element ids with a random value unless given one,
#: and dates the file; with both fixed a figure is the same byte for byte, as its PNG.
SVG_HASH_SALT = 'quadfloat'

#: rcParams of every figure: fonts legible when a 7 in wide figure is printed.
STYLE: Mapping[str, Any] = {
    'font.size': 10.0,
    'axes.titlesize': 10.5,
    'axes.labelsize': 10.0,
    'legend.fontsize': 8.5,
    'xtick.labelsize': 9.0,
    'ytick.labelsize': 9.0,
    'figure.titlesize': 11.5,
    'axes.grid': True,
    'axes.grid.which': 'major',
    'grid.alpha': 0.35,
    'grid.linewidth': 0.6,
    'lines.linewidth': 1.5,
    'legend.framealpha': 0.9,
    'figure.constrained_layout.use': True,
    'svg.fonttype': 'path',
    'savefig.dpi': PNG_DPI,
}

#: Signal names as the figures print them.
SYMBOLS: Mapping[str, str] = {
    'x': 'x',
    'y': 'y',
    'z': 'z',
    'roll': 'φ',
    'pitch': 'θ',
    'yaw': 'ψ',
    'phi': 'φ',
    'theta': 'θ',
    'psi': 'ψ',
}
#: One colour per signal (Okabe-Ito, safe for colour-blind readers and in grey print).
COLOURS: Mapping[str, str] = {
    'x': '#0072B2',
    'y': '#D55E00',
    'z': '#999999',
    'roll': '#0072B2',
    'pitch': '#E69F00',
    'yaw': '#009E73',
    'phi': '#0072B2',
    'theta': '#E69F00',
    'psi': '#009E73',
}
#: One line style per signal, so curves on top of each other (an axis at rest) stay
#: distinguishable, in grey print too.
LINESTYLES: Mapping[str, Any] = {
    'x': '-',
    'y': (0, (5, 2)),
    'z': ':',
    'roll': '-',
    'pitch': (0, (5, 2)),
    'yaw': (0, (6, 2, 1.5, 2)),
    'phi': '-',
    'theta': (0, (5, 2)),
    'psi': (0, (6, 2, 1.5, 2)),
}
#: Attitude angles in the order every figure draws them.
ANGLE_ORDER = ('roll', 'pitch', 'yaw')
#: Line style of a reference (setpoint) and of a model prediction.
REFERENCE_STYLE: Mapping[str, Any] = {'color': 'k', 'ls': '--', 'lw': 1.1}
MODEL_STYLE: Mapping[str, Any] = {'color': '#CC79A7', 'ls': '--', 'lw': 1.3}
#: Table 1 marks: one colour per metric, one marker per source.
METRIC_COLOURS: Mapping[str, str] = {'rise': '#009E73', 'peak': '#D55E00', 'settling': '#CC79A7'}
SOURCE_MARKERS: Mapping[str, tuple[str, bool]] = {
    'ours': ('o', True),
    'sim.': ('D', False),
    'exp.': ('s', False),
}
#: Column of each signal in a Trajectory's ``states``.
STATE_COLUMN = {'x': 0, 'y': 1, 'z': 2, 'roll': 3, 'pitch': 4, 'yaw': 5}
#: Each signal's own unit.
UNITS = {'x': 'm', 'y': 'm', 'z': 'm', 'roll': 'rad', 'pitch': 'rad', 'yaw': 'rad'}


def plot_states(ax: Any, traj: Any, names: Sequence[str]) -> None:
    """Draw the trajectory's state columns ``names`` (``STATE_COLUMN`` keys) on ``ax``,
    each in its own colour, line style and symbol."""
    for name in names:
        ax.plot(
            traj.t_s,
            traj.states[:, STATE_COLUMN[name]],
            color=COLOURS[name],
            ls=LINESTYLES[name],
            label=SYMBOLS[name],
        )


@dataclass
class Drawn:
    """A drawn figure and what it marked.

    :ivar figure: the matplotlib figure.
    :ivar marks: ``{kind: [artist, ...]}``, e.g. ``'stair'`` holds one annotation per
        marked stair of the psi staircase.
    """

    figure: Any
    marks: dict[str, list[Any]] = field(default_factory=dict)

    def mark(self, kind: str, artist: Any) -> Any:
        """Record ``artist`` under ``kind`` and return it."""
        self.marks.setdefault(kind, []).append(artist)
        return artist


def pyplot() -> Any:
    """Return ``matplotlib.pyplot`` on the Agg backend (no display needed)."""
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    return plt


@contextlib.contextmanager
def styled() -> Iterator[Any]:
    """Draw inside this context to get the shared style; yields ``pyplot``."""
    plt = pyplot()
    with plt.rc_context(dict(STYLE)):
        yield plt


def axis_label(signal: str, unit: str | None = None) -> str:
    """``'φ (rad)'`` for ``('roll', 'rad')``: the symbol, then the unit in parentheses.

    :param signal: a key of :data:`SYMBOLS` or any text.
    :param unit: the unit; default the signal's own (m for positions, rad for angles).
    :return: the label.
    """
    unit = unit if unit is not None else UNITS.get(signal, '')
    name = SYMBOLS.get(signal, signal)
    return f'{name} ({unit})' if unit else name


def save(drawn: Any, path: Path) -> list[Path]:
    """Write a figure as PNG (:data:`PNG_DPI`) and its vector twin; close it.

    :param drawn: a :class:`Drawn` or a matplotlib figure.
    :param path: the PNG file; the twin gets the same name with :data:`VECTOR_FORMAT`.
    :return: ``[png, vector]``.
    """
    fig = drawn.figure if isinstance(drawn, Drawn) else drawn
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    twin = path.with_suffix(f'.{VECTOR_FORMAT}')
    plt = pyplot()
    with plt.rc_context({'svg.hashsalt': SVG_HASH_SALT}):
        fig.savefig(path, dpi=PNG_DPI)
        fig.savefig(twin, metadata={'Date': None})
    plt.close(fig)
    return [path, twin]


def metric_marker(ax: Any, t: float, v: float, metric: str, source: str, label: str | None) -> Any:
    """One Table 1 mark at ``(t, v)``: the metric's colour, the source's marker."""
    shape, filled = SOURCE_MARKERS[source]
    colour = METRIC_COLOURS[metric]
    # clip_on=False: a mark at the edge of the axes is drawn whole, not cut in half.
    return ax.plot(
        [t],
        [v],
        shape,
        ms=7 if filled else 8,
        color=colour,
        mfc=colour if filled else 'none',
        mew=1.5,
        clip_on=False,
        zorder=5,
        ls='none',
        label=label,
    )[0]

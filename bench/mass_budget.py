# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The Quad-float's parts list: mass, centre of gravity, inertia and hydrostatics.

Step 1 of ``bench/calibrate.py`` (``docs/calibration.md``, "The vehicle: derived from
its parts, not fitted"): each part is a box, rod or foam solid at its place; the mass,
CG and inertia about the CG come from sampling the solids, the waterplane of the X
pontoon is rasterised at 1 mm.  Run ``bench/calibrate.py`` to print the budget.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
import math

import numpy as np

RHO = 1000.0
G = 9.81


# --------------------------------------------------------------------------------------
# 1. Mass budget
# --------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Part:
    """One item of the mass budget.

    Heights ``z`` are above the keel (bottom of the pontoon); x forward, y left, from
    the frame centre.  ``kind``: 'box' (solid box of size ``size``), 'rods' (four rods
    along the X diagonals from ``size[0]`` to ``size[1]`` m from the centre, mass
    shared), 'quad' (four boxes of size ``size`` at the rotor positions (+-a, +-a),
    ``a = xy[0]``, mass shared), 'pontoon' (the foam X, see :data:`PONTOON`).
    """

    name: str
    mass_kg: float
    kind: str
    xy: tuple[float, float]
    z: float
    size: tuple[float, float, float]
    source: str


@dataclass(frozen=True)
class Pontoon:
    """The 50 mm Styrofoam sheet cut to the X frame: two crossed bars on the diagonals.

    :ivar bar_length_m: tip to tip of one bar.
    :ivar bar_width_m: width of a bar.
    :ivar thickness_m: sheet thickness (the paper: 50 mm).
    :ivar density_kg_m3: extruded polystyrene.
    """

    bar_length_m: float = 0.34
    bar_width_m: float = 0.08
    thickness_m: float = 0.05
    density_kg_m3: float = 33.0

    def inside(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Mask of footprint points (x, y) inside the X."""
        u = (x + y) / math.sqrt(2.0)  # along the front-left / rear-right diagonal
        v = (x - y) / math.sqrt(2.0)  # along the front-right / rear-left diagonal
        half_l, half_w = 0.5 * self.bar_length_m, 0.5 * self.bar_width_m
        bar_a = (np.abs(u) <= half_l) & (np.abs(v) <= half_w)
        bar_b = (np.abs(v) <= half_l) & (np.abs(u) <= half_w)
        return bar_a | bar_b


PONTOON = Pontoon()
#: Rotor positions (+-a, +-a): arm_lx_m = arm_ly_m = 2 a = 0.16 m, a 226 mm X frame.
ROTOR_A_M = 0.08
#: The mass budget.  Masses are datasheet or weighed-typical values of the named parts.
PARTS: tuple[Part, ...] = (
    Part(
        'pontoon (XPS foam, 33 kg/m^3)',
        0.0,
        'pontoon',
        (0.0, 0.0),
        0.025,
        (0.0, 0.0, 0.05),
        'volume of the X x density (computed)',
    ),
    Part(
        'pontoon coating + glue',
        0.025,
        'pontoon',
        (0.0, 0.0),
        0.025,
        (0.0, 0.0, 0.05),
        'epoxy skin, ~10 g/dm^2 of top face',
    ),
    Part(
        'frame bottom plate (3 mm carbon)',
        0.035,
        'box',
        (0.0, 0.0),
        0.0515,
        (0.09, 0.09, 0.003),
        '225 mm class 5" frame',
    ),
    Part(
        'frame arms (5 mm carbon)',
        0.056,
        'rods',
        (0.0, 0.0),
        0.0555,
        (0.03, 0.125, 0.0),
        '4 x 14 g',
    ),
    Part('standoffs, screws', 0.015, 'box', (0.0, 0.0), 0.068, (0.08, 0.08, 0.03), ''),
    Part(
        'frame top plate (2 mm carbon)', 0.020, 'box', (0.0, 0.0), 0.083, (0.09, 0.09, 0.002), ''
    ),
    Part(
        'motors Emax RS2205-2600KV',
        0.120,
        'quad',
        (ROTOR_A_M, ROTOR_A_M),
        0.069,
        (0.028, 0.028, 0.030),
        '4 x 30 g (datasheet)',
    ),
    Part(
        'propellers 5"',
        0.018,
        'quad',
        (ROTOR_A_M, ROTOR_A_M),
        0.089,
        (0.11, 0.11, 0.008),
        '4 x 4.5 g; 0.11 m square = inertia of a 5" disc',
    ),
    Part(
        'ESC Airbot Typhoon 32 v2 4x35 A',
        0.014,
        'box',
        (0.0, 0.0),
        0.058,
        (0.036, 0.036, 0.008),
        '4-in-1 board',
    ),
    Part(
        'electronics compartment (ABS box, gasket, glands)',
        0.045,
        'box',
        (0.0, 0.0),
        0.0675,
        (0.09, 0.07, 0.025),
        'between the frame plates',
    ),
    Part(
        'Teensy 3.6 (K66), carrier, regulators, BNO055, 2x VL53L0X, wiring',
        0.034,
        'box',
        (0.0, 0.0),
        0.0675,
        (0.07, 0.05, 0.015),
        '5 + 12 + 3 + 2x2 + 10 g',
    ),
    Part(
        'battery compartment (ABS box, lid)',
        0.060,
        'box',
        (0.0, 0.0),
        0.1065,
        (0.115, 0.05, 0.045),
        'on the top plate',
    ),
    Part(
        'battery LiPo 4S 2200 mAh',
        0.255,
        'box',
        (0.0, 0.0),
        0.1065,
        (0.105, 0.035, 0.035),
        'typical 4S 2200 mAh 45C pack',
    ),
    Part(
        'sensor brackets, mounts (printed PETG)',
        0.015,
        'box',
        (0.0, 0.0),
        0.07,
        (0.2, 0.2, 0.01),
        'LiDAR and IMU mounts at the box edges',
    ),
    Part('power wiring, XT60, straps', 0.040, 'box', (0.0, 0.0), 0.07, (0.10, 0.10, 0.03), ''),
)


def _box_points(centre: Sequence[float], size: Sequence[float], n: int = 6) -> np.ndarray:
    """Points filling a box uniformly (cell centres of an n x n x n grid)."""
    axes = [c + s * ((np.arange(n) + 0.5) / n - 0.5) for c, s in zip(centre, size)]
    grid = np.meshgrid(*axes, indexing='ij')
    return np.stack([g.ravel() for g in grid], axis=1)


def _pontoon_points(p: Pontoon, z_centre: float, step: float = 0.002) -> tuple[np.ndarray, float]:
    """Points of the foam X (2 mm cells, 5 layers) and its volume in m^3."""
    half = 0.5 * p.bar_length_m
    ax = np.arange(-half + 0.5 * step, half, step)
    x, y = np.meshgrid(ax, ax, indexing='ij')
    mask = p.inside(x, y)
    xs, ys = x[mask], y[mask]
    layers = z_centre + p.thickness_m * ((np.arange(5) + 0.5) / 5 - 0.5)
    pts = np.concatenate([np.stack([xs, ys, np.full(xs.shape, zl)], axis=1) for zl in layers])
    return pts, float(mask.sum()) * step * step * p.thickness_m


def _part_points(part: Part) -> tuple[np.ndarray, float]:
    """Sample points of a part and its mass (mass spread evenly over the points)."""
    if part.kind == 'box':
        return _box_points((part.xy[0], part.xy[1], part.z), part.size), part.mass_kg
    if part.kind == 'quad':
        a, b = part.xy
        pts = [
            _box_points((sx * a, sy * b, part.z), part.size) for sx in (1, -1) for sy in (1, -1)
        ]
        return np.concatenate(pts), part.mass_kg
    if part.kind == 'rods':
        r = np.linspace(part.size[0], part.size[1], 40)
        pts = [
            np.stack(
                [sx * r / math.sqrt(2), sy * r / math.sqrt(2), np.full(r.shape, part.z)], axis=1
            )
            for sx in (1, -1)
            for sy in (1, -1)
        ]
        return np.concatenate(pts), part.mass_kg
    if part.kind == 'pontoon':
        pontoon_pts, volume = _pontoon_points(PONTOON, part.z)
        mass = part.mass_kg if part.mass_kg > 0.0 else volume * PONTOON.density_kg_m3
        return pontoon_pts, mass
    raise ValueError(f'part {part.name!r}: kind = {part.kind!r}: unknown')


@dataclass(frozen=True)
class MassProperties:
    """What the mass budget and the pontoon shape give.

    :ivar masses: (name, kg) per part.
    """

    mass_kg: float
    kg_m: float  # CG height above the keel
    inertia_kg_m2: tuple[float, float, float]
    waterplane_area_m2: float
    iwp_m4: tuple[float, float]  # second moments of the waterplane about x, y
    draft_m: float
    kb_m: float
    bm_m: tuple[float, float]
    gm_m: tuple[float, float]
    masses: tuple[tuple[str, float], ...]


def mass_properties(parts: Sequence[Part] = PARTS, pontoon: Pontoon = PONTOON) -> MassProperties:
    """Mass, CG, inertia about the CG and the hydrostatics of the pontoon.

    :param parts: the mass budget.
    :param pontoon: the foam X.
    :return: the properties; GM = KB + BM - KG per axis.
    """
    all_pts, all_w, masses = [], [], []
    for part in parts:
        pts, mass = _part_points(part)
        all_pts.append(pts)
        all_w.append(np.full(len(pts), mass / len(pts)))
        masses.append((part.name, mass))
    pts = np.concatenate(all_pts)
    w = np.concatenate(all_w)
    m = float(w.sum())
    cg = (w[:, None] * pts).sum(axis=0) / m
    d = pts - cg
    ixx = float((w * (d[:, 1] ** 2 + d[:, 2] ** 2)).sum())
    iyy = float((w * (d[:, 0] ** 2 + d[:, 2] ** 2)).sum())
    izz = float((w * (d[:, 0] ** 2 + d[:, 1] ** 2)).sum())
    # Waterplane of the wall-sided X (2 mm cells).
    step = 0.001
    half = 0.5 * pontoon.bar_length_m
    ax = np.arange(-half + 0.5 * step, half, step)
    x, y = np.meshgrid(ax, ax, indexing='ij')
    mask = pontoon.inside(x, y)
    da = step * step
    area = float(mask.sum()) * da
    iwp_x = float((y[mask] ** 2).sum()) * da  # about the x axis (roll)
    iwp_y = float((x[mask] ** 2).sum()) * da  # about the y axis (pitch)
    nabla = m / RHO
    draft = nabla / area
    kb = 0.5 * draft
    bm = (iwp_x / nabla, iwp_y / nabla)
    gm = (kb + bm[0] - float(cg[2]), kb + bm[1] - float(cg[2]))
    return MassProperties(
        mass_kg=m,
        kg_m=float(cg[2]),
        inertia_kg_m2=(ixx, iyy, izz),
        waterplane_area_m2=area,
        iwp_m4=(iwp_x, iwp_y),
        draft_m=draft,
        kb_m=kb,
        bm_m=bm,
        gm_m=gm,
        masses=tuple(masses),
    )


def print_mass_budget(mp: MassProperties) -> None:
    """Print the mass budget and the derived vehicle values."""
    print('Mass budget')
    for name, mass in mp.masses:
        print(f'  {1000 * mass:7.1f} g  {name}')
    print(f'  {1000 * mp.mass_kg:7.1f} g  total')
    print(
        f'KG {1000 * mp.kg_m:.1f} mm above the keel; inertia about the CG '
        f'(kg m^2): {mp.inertia_kg_m2[0]:.4g} {mp.inertia_kg_m2[1]:.4g} '
        f'{mp.inertia_kg_m2[2]:.4g}'
    )
    print(
        f'A_wp {mp.waterplane_area_m2:.4f} m^2, I_wp {mp.iwp_m4[0]:.4g} / '
        f'{mp.iwp_m4[1]:.4g} m^4, draft {1000 * mp.draft_m:.1f} mm, '
        f'KB {1000 * mp.kb_m:.1f} mm, BM {mp.bm_m[0]:.4f} m, GM_T {mp.gm_m[0]:.4f} m, '
        f'GM_L {mp.gm_m[1]:.4f} m'
    )

# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The Teensy's BATTERY frame as the fields of a ``sensor_msgs/BatteryState``.

Only the pack's voltage and the ESC power are measured, so every other quantity is NaN
as the message definition asks (one NaN per cell in ``cell_voltage``); the supervisor
reads ``voltage`` and ``present``.  The constants are the message's (a test compares
them); no rclpy, no message import here.
"""

from __future__ import annotations

from dataclasses import dataclass
import math

__all__ = [
    'POWER_SUPPLY_STATUS_UNKNOWN',
    'POWER_SUPPLY_STATUS_DISCHARGING',
    'POWER_SUPPLY_HEALTH_UNKNOWN',
    'POWER_SUPPLY_TECHNOLOGY_LIPO',
    'BatteryReading',
    'battery_reading',
]

# sensor_msgs/msg/BatteryState constants.
POWER_SUPPLY_STATUS_UNKNOWN = 0
POWER_SUPPLY_STATUS_DISCHARGING = 2
POWER_SUPPLY_HEALTH_UNKNOWN = 0
POWER_SUPPLY_TECHNOLOGY_LIPO = 3


@dataclass(frozen=True)
class BatteryReading:
    """What a BatteryState carries for one BATTERY frame (fields not listed: NaN)."""

    voltage_v: float
    present: bool
    cell_voltage_v: tuple[float, ...]
    power_supply_status: int
    power_supply_health: int = POWER_SUPPLY_HEALTH_UNKNOWN
    power_supply_technology: int = POWER_SUPPLY_TECHNOLOGY_LIPO


def battery_reading(voltage_v: float, esc_power_present: bool, cells: int) -> BatteryReading:
    """The BatteryState fields of one BATTERY frame.

    :param voltage_v: the pack's voltage (the frame's ``voltage_mv`` / 1000).
    :param esc_power_present: the frame's flag bit 0.
    :param cells: cells in series (``supervisor.battery_cells``).
    :raises ValueError: a cell count below 1 or a non-finite voltage.
    """
    if isinstance(cells, bool) or not isinstance(cells, int) or cells < 1:
        raise ValueError(f'cells = {cells!r}: must be an integer >= 1')
    volts = float(voltage_v)
    if not math.isfinite(volts):
        raise ValueError(f'voltage {voltage_v!r} V: must be finite')
    present = bool(esc_power_present)
    return BatteryReading(
        voltage_v=volts,
        present=present,
        cell_voltage_v=(math.nan,) * cells,
        power_supply_status=(
            POWER_SUPPLY_STATUS_DISCHARGING if present else POWER_SUPPLY_STATUS_UNKNOWN
        ),
    )

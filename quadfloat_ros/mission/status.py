# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The mission's status of one tick as a diagnostic entry, and back (``mission/status``).

One ``DiagnosticStatus`` named ``mission`` (the interface in docs/mission.md, The
mission on the graph): its level OK while running or done, WARN in ``hold``, ERROR in
``stopped``; its message the phase; its values, all strings, :data:`STATUS_KEYS`.  The
``mission`` node publishes it every control tick; whoever reads it (the supervisor, the
report from a bag, ``quadfloat mission``) reads it with :func:`status_from_entry`.
Pure: the node turns the entry into the message (``ros.diagnostics_pub.entry_to_msg``).
"""

from __future__ import annotations

from dataclasses import dataclass

from quadfloat_ros.mission.errors import MissionLogicError
from quadfloat_ros.mission.logic import PHASES
from quadfloat_ros.safety.diagnostics import ERROR, OK, WARN, DiagnosticEntry

__all__ = [
    'STATUS_NAME',
    'STATUS_KEYS',
    'FINAL_PHASES',
    'MissionStatus',
    'status_level',
    'status_entry',
    'status_from_entry',
]

#: The entry's ``name``.
STATUS_NAME = 'mission'
#: Its values, in this order.
STATUS_KEYS = (
    'phase',
    'station',
    'heading_setpoint_deg',
    'setpoint_x_m',
    'setpoint_y_m',
    'along_std_m',
    'current_estimate_m_s',
    'face_fix',
    'cause',
    'detail',
)
#: The phases a mission ends in.
FINAL_PHASES = ('done', 'stopped')


@dataclass(frozen=True)
class MissionStatus:
    """One tick's status, as :func:`status_from_entry` reads it.

    :ivar mission: the mission's name (the entry's ``hardware_id``).
    :ivar phase: one of :data:`~quadfloat_ros.mission.logic.PHASES`.
    :ivar station: the station's index, -1 none.
    :ivar heading_setpoint_deg: the setpoint's heading.
    :ivar setpoint_x_m, setpoint_y_m: the setpoint's position in odom.
    :ivar along_std_m: the along-pipe 1-sigma.
    :ivar current_estimate_m_s: the current along x the dead reckoning has.
    :ivar face_fix: a face fix was taken this tick.
    :ivar cause: the failsafe's cause, or ''.
    :ivar detail: the trip's detail, or ''.
    """

    mission: str
    phase: str
    station: int
    heading_setpoint_deg: float
    setpoint_x_m: float
    setpoint_y_m: float
    along_std_m: float
    current_estimate_m_s: float
    face_fix: bool
    cause: str = ''
    detail: str = ''

    @property
    def level(self) -> int:
        """The entry's level (:func:`status_level`)."""
        return status_level(self.phase)

    @property
    def final(self) -> bool:
        """The mission has ended (done or stopped)."""
        return self.phase in FINAL_PHASES


def status_level(phase: str) -> int:
    """OK while running or done, WARN in ``hold``, ERROR in ``stopped``.

    :raises MissionLogicError: a phase that is not one.
    """
    if phase not in PHASES:
        raise MissionLogicError(f'phase {phase!r}: not one of {", ".join(PHASES)}')
    return ERROR if phase == 'stopped' else WARN if phase == 'hold' else OK


def _number(value: float) -> str:
    # repr: the shortest text that reads back to the same double.
    return repr(float(value))


def status_entry(status: MissionStatus) -> DiagnosticEntry:
    """The status as the one ``DiagnosticStatus`` of ``mission/status``.

    :raises MissionLogicError: an unknown phase.
    """
    values = (
        ('phase', status.phase),
        ('station', str(int(status.station))),
        ('heading_setpoint_deg', _number(status.heading_setpoint_deg)),
        ('setpoint_x_m', _number(status.setpoint_x_m)),
        ('setpoint_y_m', _number(status.setpoint_y_m)),
        ('along_std_m', _number(status.along_std_m)),
        ('current_estimate_m_s', _number(status.current_estimate_m_s)),
        ('face_fix', '1' if status.face_fix else '0'),
        ('cause', status.cause),
        ('detail', status.detail),
    )
    return DiagnosticEntry(
        name=STATUS_NAME,
        level=status_level(status.phase),
        message=status.phase,
        hardware_id=status.mission,
        values=values,
    )


def status_from_entry(entry: DiagnosticEntry) -> MissionStatus:
    """Read a ``mission/status`` entry back.

    :raises MissionLogicError: not the mission's entry, a key missing, a value that does
        not read, or a level that is not its phase's.
    """
    if entry.name != STATUS_NAME:
        raise MissionLogicError(f'diagnostic {entry.name!r}: not the {STATUS_NAME!r} status')
    values = dict(entry.values)
    missing = [k for k in STATUS_KEYS if k not in values]
    if missing:
        raise MissionLogicError(f'mission status: no value {missing[0]!r}')
    try:
        status = MissionStatus(
            mission=entry.hardware_id,
            phase=values['phase'],
            station=int(values['station']),
            heading_setpoint_deg=float(values['heading_setpoint_deg']),
            setpoint_x_m=float(values['setpoint_x_m']),
            setpoint_y_m=float(values['setpoint_y_m']),
            along_std_m=float(values['along_std_m']),
            current_estimate_m_s=float(values['current_estimate_m_s']),
            face_fix=values['face_fix'] == '1',
            cause=values['cause'],
            detail=values['detail'],
        )
    except ValueError as exc:
        raise MissionLogicError(f'mission status: {exc}') from None
    if status.level != entry.level:
        raise MissionLogicError(
            f'mission status: level {entry.level} in phase {status.phase!r} '
            f'(must be {status.level})'
        )
    return status

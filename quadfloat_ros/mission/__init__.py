# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The pipe inspection mission, pure: its file, positioning in a pipe, its logic, its report."""

from quadfloat_ros.lazy import lazy_face

__all__, __getattr__, __dir__ = lazy_face(
    __name__,
    {
        'errors': [
            'MissionFileError',
            'PositioningInputError',
            'MissionLogicError',
            'MissionReportError',
        ],
        'pipe_positioning': [
            'RANGERS',
            'LateralFix',
            'FaceFix',
            'AlongPipeFilter',
            'PipePose',
            'PipeLocaliser',
            'wall_half_width_m',
            'lateral_fix',
            'face_fix',
        ],
        'logic': [
            'PHASES',
            'MISSION_CAUSES',
            'MissionState',
            'MissionOutput',
            'FailsafeVerdict',
            'MissionFailsafes',
            'MissionLogic',
            'mission_start',
            'mission_step',
            'active_causes',
        ],
        'closed_loop': ['MissionCore', 'MissionTick', 'MissionRun', 'simulate_mission'],
        'status': [
            'STATUS_NAME',
            'STATUS_KEYS',
            'FINAL_PHASES',
            'MissionStatus',
            'status_level',
            'status_entry',
            'status_from_entry',
        ],
        'report': ['MissionSeries', 'mission_report', 'report_markdown'],
        'file': [
            'Mission',
            'PipeParams',
            'CurrentParams',
            'StationParams',
            'load_mission',
            'mission_from_mapping',
            'mission_from_text',
            'free_surface_half_width_m',
        ],
    },
)

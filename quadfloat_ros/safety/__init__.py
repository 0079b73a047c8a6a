# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""What may reach the motors and how healthy each node is: the supervisor, limits, diagnostics."""

from quadfloat_ros.lazy import lazy_face

__all__, __getattr__, __dir__ = lazy_face(
    __name__,
    {
        'errors': ['SupervisorError', 'CommandRejected', 'DiagnosticsError'],
        'supervisor': ['Supervisor', 'Bounds', 'ARMED', 'DISARMED', 'ESTOP', 'FAILSAFE'],
        'limits': ['check_thrust_command', 'check_wrench'],
        'diagnostics': [
            'OK',
            'WARN',
            'ERROR',
            'STALE',
            'DiagnosticEntry',
            'Threshold',
            'Metric',
            'RateMeter',
            'status_from_metrics',
        ],
        'health': ['HealthThresholds', 'NodeHealth'],
    },
)

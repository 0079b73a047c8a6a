# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""Control of the vehicle: the PI loops, position estimation, tuning, robustness, identifying."""

from quadfloat_ros.lazy import lazy_face

__all__, __getattr__, __dir__ = lazy_face(
    __name__,
    {
        'errors': [
            'ControlError',
            'DesignError',
            'EstimationInputError',
            'IdentifyError',
            'ObserverInputError',
        ],
        'disturbance_observer': [
            'AxisObserver',
            'AxisTuning',
            'DisturbanceEstimate',
            'DisturbanceObserver',
        ],
        'controllers': [
            'PI',
            'PIGains',
            'PIState',
            'PoseController',
            'PoseControllerState',
            'ControlLoop',
            'ControlOutput',
            'Wrench',
        ],
        'batch': ['BatchControlLoop'],
        'estimation': ['PositionEstimate', 'estimate_planar_position', 'naive_planar_position'],
        'lidar_pairing': ['LidarPairing', 'PairedRanges'],
        'tuning': [
            'LinearPlant',
            'ActuatorModel',
            'DesignTargets',
            'ControllerDesign',
            'design_controller',
            'design_pi',
        ],
        'robustness': ['LoopMargins', 'RobustTarget', 'RobustDesign', 'robust_design'],
        'identify': ['Experiment', 'IdentificationResult', 'identify', 'identify_bags'],
        'identify_plan': ['Plan', 'plan_runs', 'plan_scenarios'],
    },
)

# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""Simulation without ROS: the tick-by-tick simulator, closed loops, batches, scenarios."""

from quadfloat_ros.lazy import lazy_face

__all__, __getattr__, __dir__ = lazy_face(
    __name__,
    {
        'errors': [
            'ScenarioError',
            'SimulatorError',
            'NonFiniteStateError',
            'ClosedLoopError',
            'BatchSensorError',
        ],
        'simulator': ['Simulator'],
        'closed_loop': ['Trajectory', 'simulate'],
        'batch': ['BatchRun', 'FleetPlant', 'simulate_batch'],
        'batch_sensors': ['BatchSensors'],
        'scenario': ['Scenario', 'SCENARIOS', 'build_scenario'],
        'schedule': ['NS_PER_S', 'period_ns', 'LidarSchedule'],
        'waypoints': ['waypoints', 'load_waypoints_yaml'],
    },
)

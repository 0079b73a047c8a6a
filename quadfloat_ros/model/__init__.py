# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The vehicle model: plant dynamics, mixer, motors, sensors, environment, frames, rotations."""

from quadfloat_ros.lazy import lazy_face

__all__, __getattr__, __dir__ = lazy_face(
    __name__,
    {
        'errors': [
            'GeometryError',
            'GimbalLockError',
            'FrameError',
            'ModelInputError',
            'SensorInputError',
            'EnvironmentInputError',
            'ActuatorError',
            'CurrentError',
            'MixerError',
            'WaveError',
        ],
        'dynamics': ['PlantModel', 'STATE_SIZE', 'STATE_NAMES', 'WRENCH_SIZE', 'WRENCH_NAMES'],
        'mixer': ['Mixer', 'MixResult', 'MOTOR_NAMES', 'SPIN_DIRECTIONS', 'POLICIES'],
        'actuator': ['MotorDynamics', 'BatchMotorDynamics'],
        'sensors': [
            'ImuModel',
            'ImuSample',
            'CorrectedImu',
            'correct_imu',
            'LidarModel',
            'LidarReading',
            'LidarRay',
            'lidar_beams',
            'lidar_rays',
            'quantise',
        ],
        'environment': ['Environment', 'RayHit', 'StartPose'],
        'current': ['WaterCurrent', 'water_current'],
        'frames': [
            'Transform',
            'ODOM',
            'BASE_LINK',
            'IMU_LINK',
            'LIDAR_FRONT',
            'LIDAR_LEFT',
            'check_prefix',
            'frame_id',
            'odom_to_base',
            'odom_to_base_from_state',
            'static_transforms',
            'compose',
        ],
        'geometry': [
            'rotation_matrix',
            'euler_from_rotation_matrix',
            'quaternion_from_euler',
            'euler_from_quaternion',
            'rotation_matrix_from_quaternion',
            'quaternion_from_rotation_matrix',
            'quaternion_multiply',
            'quaternion_conjugate',
            'normalize_quaternion',
            'wrap_angle',
        ],
        'euler_rates': [
            'euler_rate_matrix',
            'body_rates_from_euler_rates',
            'euler_rates_from_body_rates',
        ],
        'urdf': ['HullGeometry', 'hull_geometry', 'robot_description'],
        'waves': ['PoolWaves', 'SloshingMode', 'WaveSettings', 'sloshing_modes'],
    },
)

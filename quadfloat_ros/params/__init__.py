# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The configuration of the stack: its sections, their rules, and loading them from YAML."""

from quadfloat_ros.params.config import (
    Config,
    default_config_path,
    default_parameters,
    load_config,
    load_yaml_parameters,
)
from quadfloat_ros.params.control import (
    ControllerParams,
    DisturbanceEstimatorParams,
    MixerParams,
    ScenarioParams,
    SupervisorParams,
    estimator_runs,
)
from quadfloat_ros.params.interfaces import (
    DiagnosticsParams,
    FramesParams,
    TeensyParams,
    ViewParams,
)
from quadfloat_ros.params.sensors import ImuParams, LidarParams
from quadfloat_ros.params.spec import (
    ConfigError,
    MissingKeyError,
    ParamSpec,
    build_section,
    check_value,
    param,
    require,
    section_specs,
)
from quadfloat_ros.params.vehicle import (
    WALL_CONTACT_MAX_RATE_DT,
    EnvironmentParams,
    PlantParams,
    VehicleParams,
    check_wall_contact,
)

__all__ = [
    'Config',
    'load_config',
    'load_yaml_parameters',
    'default_config_path',
    'default_parameters',
    'VehicleParams',
    'EnvironmentParams',
    'PlantParams',
    'ImuParams',
    'LidarParams',
    'ControllerParams',
    'DisturbanceEstimatorParams',
    'estimator_runs',
    'MixerParams',
    'ScenarioParams',
    'SupervisorParams',
    'DiagnosticsParams',
    'ViewParams',
    'TeensyParams',
    'FramesParams',
    'ConfigError',
    'MissingKeyError',
    'ParamSpec',
    'param',
    'build_section',
    'check_value',
    'section_specs',
    'require',
    'check_wall_contact',
    'WALL_CONTACT_MAX_RATE_DT',
]

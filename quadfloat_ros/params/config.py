# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The whole configuration (:class:`Config`, every section) and how it is loaded from YAML.

A file in ``config/`` is at the same time a ROS 2 parameters file (``/**: ros__parameters:
{section: {key: value}}``), so ``--params-file`` feeds the nodes and :func:`load_config`
feeds the pure-Python core from the very same text.  This module does not import rclpy.
"""

from __future__ import annotations

from collections.abc import Mapping
import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from quadfloat_ros.params.control import (
    ControllerParams,
    DisturbanceEstimatorParams,
    MixerParams,
    ScenarioParams,
    SupervisorParams,
)
from quadfloat_ros.params.interfaces import (
    DiagnosticsParams,
    FramesParams,
    TeensyParams,
    ViewParams,
)
from quadfloat_ros.params.sensors import ImuParams, LidarParams
from quadfloat_ros.params.spec import ConfigError, MissingKeyError, build_section
from quadfloat_ros.params.vehicle import (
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
]

_SECTIONS = {
    'vehicle': VehicleParams,
    'environment': EnvironmentParams,
    'imu': ImuParams,
    'lidar': LidarParams,
    'plant': PlantParams,
    'controller': ControllerParams,
    'disturbance_estimator': DisturbanceEstimatorParams,
    'mixer': MixerParams,
    'scenario': ScenarioParams,
    'supervisor': SupervisorParams,
    'diagnostics': DiagnosticsParams,
    'view': ViewParams,
    'teensy': TeensyParams,
    'frames': FramesParams,
}


@dataclass(frozen=True, kw_only=True)
class Config:
    """All sections of one configuration file."""

    vehicle: VehicleParams
    environment: EnvironmentParams
    imu: ImuParams
    lidar: LidarParams
    plant: PlantParams
    controller: ControllerParams
    mixer: MixerParams
    scenario: ScenarioParams
    supervisor: SupervisorParams
    diagnostics: DiagnosticsParams = dataclasses.field(default_factory=DiagnosticsParams)
    view: ViewParams = dataclasses.field(default_factory=ViewParams)
    teensy: TeensyParams = dataclasses.field(default_factory=TeensyParams)
    frames: FramesParams = dataclasses.field(default_factory=FramesParams)
    disturbance_estimator: DisturbanceEstimatorParams = dataclasses.field(
        default_factory=DisturbanceEstimatorParams
    )

    def __post_init__(self) -> None:
        # Rules that span sections.
        check_wall_contact(self.vehicle, self.environment, self.plant)

    @staticmethod
    def sections() -> Mapping[str, type[Any]]:
        """Return ``{section name: section dataclass}``."""
        return dict(_SECTIONS)

    @classmethod
    def from_mapping(cls, raw: Mapping[str, Any], source: str = 'configuration') -> Config:
        """Build and validate from ``{section: {key: value}}``.

        Sections that are absent take their defaults (which fails for a section with
        required keys, naming the first missing one).
        """
        if not isinstance(raw, Mapping):
            raise ConfigError(f'{source}: must map section names to mappings')
        unknown = sorted(set(raw) - set(_SECTIONS))
        if unknown:
            raise ConfigError(
                f'{source}: unknown section {unknown[0]!r} (known: {", ".join(_SECTIONS)})'
            )
        built: dict[str, Any] = {}
        for name, section_cls in _SECTIONS.items():
            built[name] = build_section(section_cls, raw.get(name) or {}, name)
        return cls(**built)

    def replace(self, section: str, **changes: Any) -> Config:
        """Return a copy with some keys of one section changed, validated again."""
        current = dataclasses.asdict(getattr(self, section))
        current.update(changes)
        new_section: Any = build_section(_SECTIONS[section], current, section)
        return dataclasses.replace(self, **{section: new_section})


def default_config_path() -> Path:
    """Path of the package's default configuration file.

    The installed copy comes first, found through the ament index as ``ros2 run`` and
    ``ros2 launch`` would (``share/quadfloat_ros/config/quadfloat.yaml``, installed by
    setup.py's data_files); without one (a pip install, which has no ament index entry
    for this package), the source tree's ``config/quadfloat.yaml``.

    :raises ConfigError: when neither exists, naming both places.
    """
    source = Path(__file__).resolve().parent.parent.parent / 'config' / 'quadfloat.yaml'
    try:
        from ament_index_python.packages import get_package_share_directory

        share: Path | None = Path(
            get_package_share_directory('quadfloat_ros', print_warning=False)
        )
        where = f'{share}/config'
    except ImportError:
        share, where = None, 'the ament index (ament_index_python is not installed)'
    except (LookupError, OSError, ValueError) as exc:  # not indexed, AMENT_PREFIX_PATH unset
        share, where = None, f'the ament index ({exc})'
    if share is not None and (share / 'config' / 'quadfloat.yaml').is_file():
        return share / 'config' / 'quadfloat.yaml'
    if source.is_file():
        return source
    raise ConfigError(f'default configuration quadfloat.yaml not found in {where} nor at {source}')


def load_yaml_parameters(path: Path) -> Mapping[str, Any]:
    """Read a ROS 2 parameters file and return ``{section: {key: value}}``.

    Accepts the ``/**: ros__parameters:`` wrapper (what ``--params-file`` takes) or a
    plain mapping of sections.
    """
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise ConfigError(f'{path}: cannot read configuration ({exc.strerror})') from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ConfigError(f'{path}: not valid YAML ({exc})') from None
    if not isinstance(data, dict):
        raise ConfigError(f'{path}: must be a mapping')
    if '/**' in data:
        inner = data['/**']
        if not isinstance(inner, dict) or 'ros__parameters' not in inner:
            raise ConfigError(f'{path}: "/**" must hold "ros__parameters"')
        data = inner['ros__parameters']
    return data


def load_config(path: Path | None = None) -> Config:
    """Load and validate a configuration file (default: ``config/quadfloat.yaml``).

    :raises ConfigError: naming the file and the offending key.
    """
    path = Path(path) if path is not None else default_config_path()
    raw = load_yaml_parameters(path)
    try:
        return Config.from_mapping(raw, source=str(path))
    except ConfigError as exc:
        hint = ''
        if isinstance(exc, MissingKeyError):  # a partial file, e.g. the paper-sim overlay
            hint = (
                f'; a configuration file must be complete: copy {default_config_path().name}'
                ' and change the copy (an overlay such as paper-sim.yaml is applied on it'
                ' by quadfloat paper)'
            )
        raise ConfigError(f'{path}: {exc}{hint}') from None


def default_parameters() -> tuple[Path, Mapping[str, Any]]:
    """Return the default configuration file and its ``{section: {key: value}}``.

    Every node takes these values as the defaults of its parameters, so it starts with
    no parameters file; a ``--params-file`` or ``-p`` overrides them.

    :raises ConfigError: the file is missing or not a parameters file (named).
    """
    path = default_config_path()
    return path, load_yaml_parameters(path)

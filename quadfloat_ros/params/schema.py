# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The one place where configuration is defined, loaded and validated.

Every tunable value of the stack lives in a YAML file in ``config/`` that is at the
same time a ROS 2 parameters file (``/**: ros__parameters: {section: {key: value}}``),
so ``--ros-args --params-file config/quadfloat.yaml`` feeds the nodes and
:func:`load_config` feeds the pure-Python core from the very same text.

Each section is a frozen dataclass.  Each field is declared with :func:`param`, which
records its unit, a one-line description and its range; :func:`build_section` checks a
mapping of raw values against that schema and raises :class:`ConfigError` naming the
key, the value and the rule that failed.  Nodes declare their ROS parameters from the
same schema (see ``quadfloat_ros.params.ros``), so a range written here is enforced
everywhere.

This module does not import rclpy.
"""

from __future__ import annotations

from collections.abc import Mapping
import dataclasses
from dataclasses import dataclass
import math
from pathlib import Path
from typing import Any

import yaml

from quadfloat_ros.params.sensors import ImuParams, LidarParams
from quadfloat_ros.params.spec import (
    ConfigError,
    ParamSpec,
    _rule,
    build_section,
    check_value,
    param,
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
    'ConfigError',
    'param',
    'ParamSpec',
    'build_section',
    'check_value',
    'section_specs',
    'VehicleParams',
    'EnvironmentParams',
    'ImuParams',
    'LidarParams',
    'PlantParams',
    'ControllerParams',
    'MixerParams',
    'ScenarioParams',
    'Config',
    'load_config',
    'load_yaml_parameters',
    'default_config_path',
    'check_wall_contact',
    'WALL_CONTACT_MAX_RATE_DT',
    'default_parameters',
    'SupervisorParams',
    'DiagnosticsParams',
]


@dataclass(frozen=True, kw_only=True)
class ControllerParams:
    """x, y, yaw PI loops (eq. control_eta with K_* = PI)."""

    rate_hz: float = param(
        100.0, unit='Hz', min=1.0, max=1000.0, doc='controller rate when not driven by samples'
    )
    base_thrust_n: float = param(
        2.0,
        unit='N',
        min=0.0,
        read_only=False,
        doc='T_tot held while sailing; tilting it gives F_x, F_y',
    )
    kp_x: float = param(
        0.0,
        min=0.0,
        unit='N m/m',
        read_only=False,
        doc='proportional gain, x error -> pitch torque',
    )
    ki_x: float = param(
        0.0,
        min=0.0,
        unit='N m/(m s)',
        read_only=False,
        doc='integral gain, x error -> pitch torque',
    )
    kp_y: float = param(
        0.0,
        min=0.0,
        unit='N m/m',
        read_only=False,
        doc='proportional gain, y error -> roll torque',
    )
    ki_y: float = param(
        0.0,
        min=0.0,
        unit='N m/(m s)',
        read_only=False,
        doc='integral gain, y error -> roll torque',
    )
    kp_yaw: float = param(
        0.0,
        min=0.0,
        unit='N m/rad',
        read_only=False,
        doc='proportional gain, yaw error -> yaw torque',
    )
    ki_yaw: float = param(
        0.0,
        min=0.0,
        unit='N m/(rad s)',
        read_only=False,
        doc='integral gain, yaw error -> yaw torque',
    )
    torque_limit_roll_pitch_n_m: float = param(
        0.3,
        unit='N m',
        min=0.0,
        min_exclusive=True,
        read_only=False,
        doc='output limit of the x and y loops',
    )
    torque_limit_yaw_n_m: float = param(
        0.05,
        unit='N m',
        min=0.0,
        min_exclusive=True,
        read_only=False,
        doc='output limit of the yaw loop',
    )
    sensor_timeout_s: float = param(
        0.2,
        unit='s',
        min=0.0,
        min_exclusive=True,
        doc='sim time without a pose before the output is zero torque',
    )


@dataclass(frozen=True, kw_only=True)
class MixerParams:
    """Allocation of (T_tot, tau) to the four motors."""

    saturation_policy: str = param(
        'prioritise_attitude',
        unit='-',
        choices=('prioritise_attitude', 'scale_all'),
        doc='what gives way at a motor limit (docs/model.md)',
    )


@dataclass(frozen=True, kw_only=True)
class ScenarioParams:
    """Reference signals of the paper's experiments (eqs. y_step, psi_step, validation).

    ``quadfloat_ros.sim.scenario`` builds the named scenarios from these values.
    """

    y_step_time_s: float = param(5.0, unit='s', min=0.0, doc='t_step of eq. y_step')
    y_step_size_m: float = param(0.1, unit='m', doc='y_d after t_step (paper: 0.1 m)')
    y_step_duration_s: float = param(
        200.0,
        unit='s',
        min=0.0,
        min_exclusive=True,
        doc='length of the y-step run (paper settles at 148 s)',
    )
    psi_stair_rad: float = param(0.1745, unit='rad', doc='stair height of eq. psi_step')
    psi_stair_period_s: float = param(
        5.0,
        unit='s',
        min=0.0,
        min_exclusive=True,
        doc='time on each stair of eq. psi_step (paper: 5 s)',
    )
    psi_n_stairs: int = param(
        4, unit='-', min=1, max=1000, doc='number of stairs climbed after the first 0 rad stair'
    )
    impulse_start_s: float = param(
        1.0, unit='s', min=0.0, doc='start of the open-loop torque pulse'
    )
    impulse_duration_s: float = param(
        1.5, unit='s', min=0.0, min_exclusive=True, doc='length of the torque pulse (paper: 1.5 s)'
    )
    impulse_roll_torque_n_m: float = param(
        0.1, unit='N m', doc='tau_phi pulse of the roll validation (0.1)'
    )
    impulse_pitch_torque_n_m: float = param(
        0.1, unit='N m', doc='tau_theta pulse of the pitch validation (0.1)'
    )
    impulse_yaw_torque_n_m: float = param(
        0.005, unit='N m', doc='tau_psi pulse of the yaw validation (0.005)'
    )
    impulse_thrust_n: float = param(
        2.0,
        unit='N',
        min=0.0,
        doc='T_tot held during the open-loop runs, so the motors can make a torque of either sign',
    )
    impulse_run_duration_s: float = param(
        10.0, unit='s', min=0.0, min_exclusive=True, doc='length of each open-loop validation run'
    )
    hold_duration_s: float = param(
        30.0, unit='s', min=0.0, min_exclusive=True, doc='length of the hold-position run'
    )


@dataclass(frozen=True, kw_only=True)
class SupervisorParams:
    """Arming, e-stop and failsafes between the mixer and the motors.

    ``quadfloat_ros.safety.supervisor`` applies them; ``docs/supervisor.md`` has the state
    diagram, the failsafe table and the arming checks.  Times are sim time.
    """

    auto_arm: bool = param(
        True,
        unit='-',
        doc='arm once, as soon as the pre-arm checks first pass (the sim '
        'bringup); never again after a disarm, failsafe or e-stop; '
        'false: only the arm service arms (the vehicle)',
    )
    max_tilt_rad: float = param(
        0.3,
        unit='rad',
        min=0.0,
        min_exclusive=True,
        max=0.5 * math.pi,
        doc='tilt acos(cos roll cos pitch) beyond which the motors go '
        'off on that very IMU sample (paper: unstable above '
        '0.3 rad)',
    )
    arm_max_tilt_rad: float = param(
        0.1,
        unit='rad',
        min=0.0,
        min_exclusive=True,
        max=0.5 * math.pi,
        doc='pre-arm: largest tilt at which arming is accepted (at most max_tilt_rad)',
    )
    imu_timeout_s: float = param(
        0.1,
        unit='s',
        min=0.0,
        min_exclusive=True,
        doc='no finite IMU sample for longer than this: motors off; '
        'also the pre-arm freshness of the IMU',
    )
    lidar_timeout_s: float = param(
        0.2,
        unit='s',
        min=0.0,
        min_exclusive=True,
        doc='no valid LiDAR position for longer than this: position '
        'loop off (roll and pitch torque 0, thrust and yaw '
        'kept); also the pre-arm freshness of both LiDARs '
        '(= controller.sensor_timeout_s)',
    )
    lidar_motors_off_timeout_s: float = param(
        2.0,
        unit='s',
        min=0.0,
        min_exclusive=True,
        doc='no valid LiDAR position for longer than this: motors off (> lidar_timeout_s)',
    )
    bounds_margin_m: float = param(
        0.02,
        unit='m',
        min=0.0,
        doc='how far the hull (vehicle.hull_radius_m) may reach past '
        'the pool or pipe wall in the position estimate before '
        'it counts as outside (contact, LiDAR noise)',
    )
    bounds_timeout_s: float = param(
        0.1,
        unit='s',
        min=0.0,
        doc='outside the bounds for at least this long: motors off '
        '(0: on the first position outside)',
    )
    command_timeout_s: float = param(
        0.1,
        unit='s',
        min=0.0,
        min_exclusive=True,
        doc='a thrust command older than this when it reaches the supervisor gives zero thrust',
    )

    def __post_init__(self) -> None:
        _rule(
            self.arm_max_tilt_rad <= self.max_tilt_rad,
            'supervisor.arm_max_tilt_rad',
            self.arm_max_tilt_rad,
            f'must not exceed supervisor.max_tilt_rad = {self.max_tilt_rad}',
        )
        _rule(
            self.lidar_motors_off_timeout_s > self.lidar_timeout_s,
            'supervisor.lidar_motors_off_timeout_s',
            self.lidar_motors_off_timeout_s,
            f'must exceed supervisor.lidar_timeout_s = {self.lidar_timeout_s}',
        )


@dataclass(frozen=True, kw_only=True)
class DiagnosticsParams:
    """What every node publishes on ``/diagnostics`` and when its entry turns WARN or ERROR.

    ``quadfloat_ros.safety.health`` applies them; ``docs/supervisor.md`` lists the keys.
    """

    period_s: float = param(
        1.0,
        unit='s',
        min=0.05,
        doc='wall time between two DiagnosticArray messages of a node (not sim time: '
        'a lockstep run is faster than real time)',
    )
    window_s: float = param(
        1.0,
        unit='s',
        min=0.0,
        min_exclusive=True,
        doc='sim time over which rates and fault rates are measured',
    )
    rate_warn_fraction: float = param(
        0.9,
        unit='-',
        min=0.0,
        max=1.0,
        doc='a topic at or below this fraction of its expected rate: WARN',
    )
    rate_error_fraction: float = param(
        0.5,
        unit='-',
        min=0.0,
        max=1.0,
        doc='a topic at or below this fraction of its expected rate: ERROR',
    )
    fault_warn_per_s: float = param(
        1.0,
        unit='1/s',
        min=0.0,
        doc='faults (deadline misses, rejected or clamped commands, estimator '
        'rejections) at or above this rate over the window: WARN',
    )
    fault_error_per_s: float = param(
        10.0,
        unit='1/s',
        min=0.0,
        doc='faults at or above this rate over the window: ERROR',
    )

    def __post_init__(self) -> None:
        _rule(
            self.rate_error_fraction <= self.rate_warn_fraction,
            'diagnostics.rate_error_fraction',
            self.rate_error_fraction,
            f'must not exceed diagnostics.rate_warn_fraction = {self.rate_warn_fraction}',
        )
        _rule(
            self.fault_error_per_s >= self.fault_warn_per_s,
            'diagnostics.fault_error_per_s',
            self.fault_error_per_s,
            f'must not be below diagnostics.fault_warn_per_s = {self.fault_warn_per_s}',
        )


@dataclass(frozen=True, kw_only=True)
class ViewParams:
    """The live Foxglove view (``quadfloat view``, docs/view.md)."""

    host: str = param(
        '127.0.0.1',
        unit='-',
        doc='address the WebSocket server listens on (127.0.0.1: this machine only; '
        '0.0.0.0: every interface)',
    )
    port: int = param(
        8765, unit='-', min=0, max=65535, doc='TCP port of the server (0: any free port)'
    )
    scene_rate_hz: float = param(
        20.0,
        unit='Hz',
        min=0.0,
        min_exclusive=True,
        doc='wall-clock rate of the 3D scene and transforms sent to a client',
    )
    thrust_arrow_m_per_n: float = param(
        0.1, unit='m/N', min=0.0, min_exclusive=True, doc='length of a thrust arrow per N'
    )
    max_rate_hz: float = param(
        50.0,
        unit='Hz',
        min=0.0,
        doc="wall-clock rate above which a topic's messages are not all forwarded to the "
        'clients (a lockstep graph runs several times faster than real time; the bag has '
        'them all); 0: forward every message',
    )


@dataclass(frozen=True, kw_only=True)
class TeensyParams:
    """The Teensy serial bridge (``teensy_bridge``, docs/teensy_protocol.md)."""

    port: str = param(
        '/dev/ttyACM0',
        unit='-',
        doc="the Teensy's serial device (a stable /dev/serial/by-id/... path is best)",
    )
    baud: int = param(
        115200,
        unit='baud',
        min=1200,
        max=4000000,
        doc="line rate (the Teensy 3.6's USB serial ignores it; a UART would not)",
    )
    link_timeout_s: float = param(
        0.3,
        unit='s',
        min=0.0,
        min_exclusive=True,
        doc='no valid frame for this long: link down, nothing published',
    )
    heartbeat_period_s: float = param(
        0.1, unit='s', min=0.0, min_exclusive=True, doc="period of the host's HEARTBEAT"
    )
    hello_period_s: float = param(
        1.0, unit='s', min=0.0, min_exclusive=True, doc='HELLO repeat while waiting for the Teensy'
    )
    reconnect_period_s: float = param(
        0.5, unit='s', min=0.0, min_exclusive=True, doc='retry of a port that is gone'
    )
    clock_window_s: float = param(
        20.0,
        unit='s',
        min=1.0,
        doc='Teensy time the clock offset/drift fit looks back over',
    )
    clock_bin_s: float = param(
        0.5,
        unit='s',
        min=0.01,
        doc='bin of which the least-delayed sample enters the clock fit',
    )


_SECTIONS = {
    'vehicle': VehicleParams,
    'environment': EnvironmentParams,
    'imu': ImuParams,
    'lidar': LidarParams,
    'plant': PlantParams,
    'controller': ControllerParams,
    'mixer': MixerParams,
    'scenario': ScenarioParams,
    'supervisor': SupervisorParams,
    'diagnostics': DiagnosticsParams,
    'view': ViewParams,
    'teensy': TeensyParams,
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
        raise ConfigError(f'{path}: {exc}') from None


def default_parameters() -> tuple[Path, Mapping[str, Any]]:
    """Return the default configuration file and its ``{section: {key: value}}``.

    Every node takes these values as the defaults of its parameters, so it starts with
    no parameters file; a ``--params-file`` or ``-p`` overrides them.

    :raises ConfigError: the file is missing or not a parameters file (named).
    """
    path = default_config_path()
    return path, load_yaml_parameters(path)

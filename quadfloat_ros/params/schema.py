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

The sections are defined in :mod:`~quadfloat_ros.params.vehicle` (``vehicle``,
``environment``, ``plant``), :mod:`~quadfloat_ros.params.sensors` (``imu``, ``lidar``),
:mod:`~quadfloat_ros.params.control` (``controller``, ``mixer``, ``scenario``,
``supervisor``) and here (``diagnostics``, ``view``, ``teensy``); :class:`Config` holds
them all, and every one can be imported from here.

This module does not import rclpy.
"""

from __future__ import annotations

from collections.abc import Mapping
import dataclasses
from dataclasses import dataclass
import itertools
from pathlib import Path
import re
from typing import Any

import yaml

from quadfloat_ros.params.control import (
    ControllerParams,
    MixerParams,
    ScenarioParams,
    SupervisorParams,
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
        require(
            self.rate_error_fraction <= self.rate_warn_fraction,
            'diagnostics.rate_error_fraction',
            self.rate_error_fraction,
            f'must not exceed diagnostics.rate_warn_fraction = {self.rate_warn_fraction}',
        )
        require(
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
    handshake_timeout_s: float = param(
        3.0,
        unit='s',
        min=0.0,
        min_exclusive=True,
        doc="configure: the Teensy's HELLO must come within this (it repeats it at 1 Hz)",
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
    # ---- H2: sent to the Teensy at the handshake (THRUST_CURVE, SENSOR_CONFIG) ----
    thrust_curve_pulse_us: tuple[float, ...] = param(
        [1000.0, 1100.0, 1200.0, 1300.0, 1400.0, 1500.0, 1600.0, 1700.0, 1800.0, 1900.0, 2000.0],
        unit='us',
        min=1000.0,
        max=2000.0,
        length=11,
        doc='ESC pulse of each thrust-curve point: whole us, strictly increasing from 1000 '
        '(stop); from `quadfloat teensy fit-curve` (docs/teensy_protocol.md 3.3)',
    )
    thrust_curve_thrust_n: tuple[float, ...] = param(
        [0.0, 0.08, 0.32, 0.72, 1.28, 2.0, 2.88, 3.92, 5.12, 6.48, 8.0],
        unit='N',
        min=0.0,
        max=65.535,
        length=11,
        doc='static thrust of one motor at each pulse above: strictly increasing from 0; '
        'the default is the model T = 8 N x^2 (x the throttle), not a measurement',
    )
    imu_fusion: str = param(
        'ndof',
        unit='-',
        choices=('ndof', 'imuplus'),
        doc='BNO055 fusion mode the Teensy is told to use: ndof (with the magnetometer) or '
        'imuplus (gyro + accelerometer: no magnetometer near ESC currents and steel)',
    )

    def __post_init__(self) -> None:
        pulses, thrusts = self.thrust_curve_pulse_us, self.thrust_curve_thrust_n
        key = 'teensy.thrust_curve_pulse_us'
        require(all(u == int(u) for u in pulses), key, pulses, 'must be whole microseconds')
        require(pulses[0] == 1000.0, key, pulses, 'must start at 1000 us (the stop pulse)')
        require(
            all(b > a for a, b in itertools.pairwise(pulses)),
            key,
            pulses,
            'must increase strictly',
        )
        key = 'teensy.thrust_curve_thrust_n'
        require(thrusts[0] == 0.0, key, thrusts, 'must start at 0 N (the stop pulse)')
        # 1 mN apart at least: the wire's resolution (mN), so the firmware sees them
        # increase (compared in whole mN, as the firmware does).
        mn = [round(v * 1000.0) for v in thrusts]
        rising = all(b > a for a, b in itertools.pairwise(mn))
        require(rising, key, thrusts, 'must increase strictly, by 1 mN at least between points')

    # ---- end H2 ----


@dataclass(frozen=True, kw_only=True)
class FramesParams:
    """The frame ids of the graph (REP 105 names, ``quadfloat_ros.model.frames``)."""

    prefix: str = param(
        '',
        unit='-',
        doc="prefix of every frame id the node writes and of its transforms (e.g. 'qf1/'; "
        "quadfloat sim --namespace /qf1 sets 'qf1/'), so two vehicles never share a frame",
    )

    def __post_init__(self) -> None:
        # The rule of model.frames.check_prefix (imported there, which imports this).
        if not re.fullmatch(r'([A-Za-z0-9_]+/)*', self.prefix):
            raise ConfigError(
                f'frames.prefix = {self.prefix!r}: must be empty or names of letters, digits '
                "and '_', each followed by '/' (e.g. 'qf1/'), without a leading '/'"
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

# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The host side of the Teensy link: wire protocol, link, bring-up, emulator, thrust curve."""

from quadfloat_ros.lazy import lazy_face

__all__, __getattr__, __dir__ = lazy_face(
    __name__,
    {
        'errors': [
            'ProtocolError',
            'BringupError',
            'CurveError',
            'FirmwareBuildError',
            'CrossBuildUnavailable',
            'CrossBuildError',
        ],
        'link': [
            'Link',
            'LinkParams',
            'LinkState',
            'LinkEvent',
            'ImuOut',
            'LidarOut',
            'BatteryOut',
        ],
        'bringup': ['BringupSession', 'motor_test_request', 'esc_calibration_request'],
        'emulator': ['Emulator', 'build_firmware'],
        'firmware_build': ['CrossBuild', 'cross_build'],
        'thrust_curve': ['CurveFit', 'fit_thrust_curve', 'read_stand_csv', 'write_curve'],
        'relay': ['FaultRelay'],
    },
)

# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""Test isolation: a ROS domain and a log directory of this run's own."""

import atexit
import os
import tempfile

import pytest

from quadfloat_ros.ros.domains import claim_domain

# Claimed at import, before any test (or rclpy) reads the environment.
_SESSION_DOMAIN, _SESSION_LOCK = claim_domain()
atexit.register(_SESSION_LOCK.close)
os.environ['ROS_DOMAIN_ID'] = str(_SESSION_DOMAIN)
_LOG_DIR = tempfile.mkdtemp(prefix='quadfloat_test_logs_')
os.environ['ROS_LOG_DIR'] = _LOG_DIR
os.environ.setdefault('RCUTILS_COLORIZED_OUTPUT', '0')


@pytest.fixture
def domain_id():
    """A ROS_DOMAIN_ID of this test alone, released when the test ends."""
    domain, lock = claim_domain()
    try:
        yield domain
    finally:
        lock.close()


@pytest.fixture
def ros_env(domain_id, tmp_path):
    """Environment for a subprocess: its own domain and log directory."""
    env = dict(os.environ)
    env['ROS_DOMAIN_ID'] = str(domain_id)
    env['ROS_LOG_DIR'] = str(tmp_path / 'ros_log')
    env['PYTHONUNBUFFERED'] = '1'
    return env


@pytest.fixture
def ros(domain_id):
    """A RosHarness (own rclpy context on this test's domain), closed after the test."""
    from rosprobe import RosHarness

    harness = RosHarness(domain_id)
    try:
        yield harness
    finally:
        harness.close()

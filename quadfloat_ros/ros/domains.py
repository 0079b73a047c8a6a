# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""Allocate a ROS_DOMAIN_ID nobody else on this machine is using.

Concurrent runs (tests, CI, a developer's shell) must never talk to each other, so each
claims a domain by holding an exclusive lock on a file for as long as it uses it.  The
lock dies with the process, so a crash frees the domain.
"""

from __future__ import annotations

import fcntl
import os
from pathlib import Path
import tempfile
from typing import IO

# Fast DDS maps a domain to UDP ports 7400 + 250 * id: ids above 101 collide with the
# Linux ephemeral range, so stay within 1..101 (0 is left to interactive use).
FIRST_DOMAIN_ID = 1
LAST_DOMAIN_ID = 101
#: The largest ROS_DOMAIN_ID Fast DDS can map to a port at all (ROS 2's documented limit).
MAX_DOMAIN_ID = 232

_LOCK_DIR = Path(tempfile.gettempdir()) / 'quadfloat_ros_domains'


def claim_domain(start: int | None = None) -> tuple[int, IO[bytes]]:
    """Claim a free domain id; keep the returned file open while it is in use.

    :param start: first id to try (default: spread by process id).
    :raises RuntimeError: when every domain in 1..101 is taken.
    """
    _LOCK_DIR.mkdir(exist_ok=True)
    span = LAST_DOMAIN_ID - FIRST_DOMAIN_ID + 1
    first = start if start is not None else FIRST_DOMAIN_ID + os.getpid() % span
    for i in range(span):
        domain = FIRST_DOMAIN_ID + (first - FIRST_DOMAIN_ID + i) % span
        handle = open(_LOCK_DIR / f'{domain}.lock', 'wb')
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            handle.close()
            continue
        return domain, handle
    raise RuntimeError(f'no free ROS_DOMAIN_ID in {FIRST_DOMAIN_ID}..{LAST_DOMAIN_ID}')

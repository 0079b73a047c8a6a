# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The ``quadfloat`` command: a module per verb, one parser built from their table."""

from quadfloat_ros.lazy import lazy_face

__all__, __getattr__, __dir__ = lazy_face(
    __name__,
    {
        'main': ['build_parser', 'run', 'VERBS'],
        'errors': ['JobError', 'UsageError', 'is_bad_input'],
    },
)

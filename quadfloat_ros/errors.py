# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The root of every error quadfloat_ros raises on purpose.

``except QuadfloatError`` catches ours and nothing else; each subpackage with errors of
its own defines them in its ``errors.py``, derived from :class:`QuadfloatError` (and
from the built-in they refine, e.g. ``ValueError``, so existing handlers still work).
"""

from __future__ import annotations

__all__ = ['QuadfloatError']


class QuadfloatError(Exception):
    """An error quadfloat_ros raises on purpose, with a message naming what was wrong."""

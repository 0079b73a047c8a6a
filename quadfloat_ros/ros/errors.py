# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The errors of the ros package, each a :class:`~quadfloat_ros.errors.QuadfloatError`."""

from __future__ import annotations

from quadfloat_ros.errors import QuadfloatError

__all__ = ['CdrError', 'MessageError', 'MessageTypeImportError', 'IncompatibleQos']


class CdrError(QuadfloatError, ValueError):
    """The bytes are not a well-formed CDR message of the expected type."""


class MessageError(QuadfloatError, ValueError):
    """A message field holds a value the stack cannot use; the text names the field."""


class MessageTypeImportError(QuadfloatError, ValueError):
    """A topic's type cannot be imported in this Python (package not installed)."""


class IncompatibleQos(QuadfloatError, RuntimeError):
    """A lockstep subscription that no publisher of its topic can ever reach."""

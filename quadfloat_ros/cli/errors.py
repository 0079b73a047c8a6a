# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The exit codes of ``quadfloat``, the errors its verbs raise, and which errors are bad input.

Not where errors are caught: that is :func:`quadfloat_ros.cli.main.run`, the one place.
"""

from __future__ import annotations

from collections.abc import Iterator
import contextlib
import sys
import warnings

from quadfloat_ros.errors import ExitCode, QuadfloatError

# The replay layer loads scipy: bag_warnings_as_lines imports it, so that --help does not.

__all__ = [
    'ExitCode',
    'JobError',
    'UsageError',
    'bag_warnings_as_lines',
    'is_bad_input',
]


class UsageError(QuadfloatError, ValueError):
    """Bad input that a verb finds itself (an option argparse cannot check)."""


class JobError(QuadfloatError, RuntimeError):
    """A job could not be done (a scenario's graph failed, a recording is incomplete)."""


def is_bad_input(exc: BaseException) -> bool:
    """Whether ``exc`` is the user's input (one line, :attr:`ExitCode.USAGE`), not a bug.

    :param exc: an error a verb let through.
    :return: True for the package's own errors and for files that cannot be read or
        written (``OSError``, a serial port's too); False for anything else.
    """
    return isinstance(exc, (QuadfloatError, OSError))


@contextlib.contextmanager
def bag_warnings_as_lines(command: str) -> Iterator[None]:
    """Print the bag layer's warnings (a damaged or foreign bag) as one line each.

    Each distinct warning once, as ``quadfloat COMMAND: warning: TEXT`` on stderr, when
    the block ends; other warnings are shown as Python shows them.
    """
    from quadfloat_ros.analysis.series import ReplayWarning
    from quadfloat_ros.bag import BagWarning

    ours = (BagWarning, ReplayWarning)
    caught: list[warnings.WarningMessage] = []
    try:
        with warnings.catch_warnings(record=True) as recorded:
            caught = recorded
            for category in ours:
                warnings.simplefilter('always', category)
            yield
    finally:
        # Outside the recording: shown there, a warning not ours would be recorded again.
        seen = set()
        for w in caught:
            text = str(w.message)
            if not issubclass(w.category, ours):
                warnings.showwarning(w.message, w.category, w.filename, w.lineno)
            elif text not in seen:
                seen.add(text)
                print(f'quadfloat {command}: warning: {text}', file=sys.stderr)

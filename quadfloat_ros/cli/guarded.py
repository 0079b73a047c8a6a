# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""One-line errors for the ``quadfloat`` verbs that read bags and configurations.

:func:`guarded` wraps a subcommand: bad input (a missing, corrupt or foreign bag, a missing
topic, a bad configuration, a file that cannot be read or written) ends with one line on
stderr and exit code 2, never a traceback; the bag layer's warnings about a damaged or
foreign bag are printed as one line each (``quadfloat X: warning: ...``).
"""

from __future__ import annotations

import argparse
from collections.abc import Callable, Iterator
import contextlib
import sys
import warnings

EXIT_BAD_INPUT = 2


@contextlib.contextmanager
def _reported(command: str) -> Iterator[None]:
    """Print the bag layer's warnings as one line each (``quadfloat X: warning: ...``)."""
    from quadfloat_ros.analysis.series import ReplayWarning
    from quadfloat_ros.bag import BagWarning

    ours = (BagWarning, ReplayWarning)
    with warnings.catch_warnings(record=True) as caught:
        for category in ours:
            warnings.simplefilter('always', category)
        try:
            yield
        finally:
            seen = set()
            for w in caught:
                text = str(w.message)
                if not issubclass(w.category, ours):
                    warnings.showwarning(w.message, w.category, w.filename, w.lineno)
                elif text not in seen:
                    seen.add(text)
                    print(f'quadfloat {command}: warning: {text}', file=sys.stderr)


def guarded(
    command: str, func: Callable[[argparse.Namespace], int]
) -> Callable[[argparse.Namespace], int]:
    """Wrap a subcommand: bad input becomes one line and exit code 2."""

    def run(args: argparse.Namespace) -> int:
        from quadfloat_ros.analysis.errors import ReplayError
        from quadfloat_ros.analysis.metrics import StepMetricsError
        from quadfloat_ros.bag import BagError
        from quadfloat_ros.params import ConfigError

        try:
            with _reported(command):
                return func(args)
        except (BagError, ReplayError, StepMetricsError, ConfigError) as exc:
            print(f'quadfloat {command}: error: {exc}', file=sys.stderr)
            return EXIT_BAD_INPUT
        except OSError as exc:
            print(f'quadfloat {command}: error: {exc}', file=sys.stderr)
            return EXIT_BAD_INPUT

    return run


__all__: list[str] = ['EXIT_BAD_INPUT', 'guarded']

# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The collector frozen after start-up, and its pauses timed (quadfloat_ros/ros/gc_pauses.py)."""

from __future__ import annotations

import gc
import subprocess
import sys
import textwrap

from quadfloat_ros.ros.gc_pauses import GC_FREEZE_ENV, GcPauses


def _in_a_fresh_process(code: str, env: dict[str, str] | None = None) -> str:
    import os

    out = subprocess.run(
        [sys.executable, '-c', textwrap.dedent(code)],
        capture_output=True,
        text=True,
        timeout=120,
        env={**os.environ, **(env or {})},
    )
    assert out.returncode == 0, out.stderr
    return out.stdout


FREEZE = """
    import gc, time
    import numpy, yaml
    from quadfloat_ros.ros.gc_pauses import freeze_after_start_up
    before = len(gc.get_objects())
    frozen = freeze_after_start_up()
    print(frozen, before, gc.get_freeze_count(), len(gc.get_objects()))
"""


def test_start_up_is_frozen_out_of_the_collectors_walks():
    frozen, before, freeze_count, walked = _in_a_fresh_process(FREEZE).split()
    assert frozen == 'True'
    # Every object start-up made is frozen; a full collection walks none of them.
    assert int(freeze_count) > 0.9 * int(before) > 10000
    assert int(walked) < 100


def test_quadfloat_gc_freeze_0_leaves_the_collector_as_python_sets_it():
    frozen, before, freeze_count, walked = _in_a_fresh_process(
        FREEZE, {GC_FREEZE_ENV: '0'}
    ).split()
    assert frozen == 'False' and freeze_count == '0' and int(walked) >= int(before) - 100


def test_every_collection_is_timed_by_generation():
    pauses = GcPauses(long_ms=0.0).start()
    try:
        gc.collect(0)
        gc.collect(2)
        gc.collect(2)
    finally:
        pauses.stop()
    counted = list(pauses.collections)
    gc.collect(1)
    assert pauses.collections == counted  # after stop: not counted
    assert pauses.collections[0] >= 1 and pauses.collections[2] >= 2
    assert pauses.long_pauses == sum(pauses.collections)  # every pause is >= 0 ms
    assert all(ms >= 0.0 for ms in pauses.longest_ms)
    assert pauses.summary().startswith('gc: gen 0 ')
    assert pauses._callback not in gc.callbacks

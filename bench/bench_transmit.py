#!/usr/bin/env python3
# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The protocol document's transmit table: what the Teensy's transmit path loses.

The firmware's host build (the model of Teensy 3's USB transmit rules: 64-byte packets, a
bounded queue, the 5 ms flush, ``send_now()``) on a pty against the bridge's ``Link``, a
loop pass every 100 us, for ``--seconds`` per row: today's path (a queue and one
``send_now()`` a pass) and protocol 1's (a frame written only if it fits the current
packet), nominal and with both VL53L0X failed.  Prints one row per case; exits 1 if
today's path lost a frame.  The rig is the tests' (test/test_teensy_failsafe.py).
"""

from __future__ import annotations

import argparse
from pathlib import Path
import sys
import tempfile

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / 'test'))
from test_teensy_failsafe import Rig, run_traffic  # type: ignore[import-not-found]

from quadfloat_ros.bridge.emulator import build_firmware


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--seconds', type=float, default=10.0, help='traffic per row [s]')
    args = parser.parse_args()
    lost_today = False
    with tempfile.TemporaryDirectory() as work:
        exe = build_firmware(Path(work))
        rigs: list[Rig] = []

        def rig(*rig_args: str, **kw) -> Rig:
            rigs.append(Rig(exe, *rig_args, **kw))
            return rigs[-1]

        try:
            for label, extra in (('queue + send_now', []), ('protocol 1', ['--tx-direct'])):
                for failed in (False, True):
                    s = run_traffic(rig, args.seconds, '--loop-period-us', '100', *extra,
                                    rangers_failed=failed)  # fmt: skip

                    def share(k: str, total: str, s: dict[str, int] = s) -> str:
                        return f'{1.0 - s[f"usb_{k}"] / max(1, s[total]):.0%}'

                    case = 'rangers failed' if failed else 'nominal'
                    print(
                        f'{label:18} {case:15} frames {s["frames_sent"]:6}'
                        f' dropped {s["tx_dropped"]:6}'
                        f' lost ARMING {share("arming", "arming_frames")}'
                        f' FAULT {share("fault", "fault_frames")}'
                        f' IMU {share("imu", "imu_samples")};'
                        f' IMU latency median {s["imu_latency_p50_us"] / 1000:.2f}'
                        f' p99 {s["imu_latency_p99_us"] / 1000:.2f} ms; resends {s["resends"]}',
                        flush=True,
                    )
                    if not extra and (s['tx_dropped'] or s['usb_lost']):
                        lost_today = True
                    while rigs:
                        rigs.pop().close()
        finally:
            for r in rigs:
                r.close()
    return 1 if lost_today else 0


if __name__ == '__main__':
    sys.exit(main())

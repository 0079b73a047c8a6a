# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""Two "hosts" on one machine: network namespaces joined by a veth pair, and faults.

:class:`VethLink` creates two namespaces (``plant`` and ``graph``) whose only
interfaces are loopback and one end each of a veth pair, addressed ``10.213.X.1/24``
and ``10.213.X.2/24``.  The names carry this process's id and a counter, so parallel
test runs never collide; the addresses need not be unique at all (each pair lives in
namespaces of its own), but are spread anyway to keep packet captures readable.

Faults on the link come from nftables inside the plant's namespace (the kernel may lack
``tc netem``): a table with an input and an output chain that drop UDP on the veth, at
random (``numgen random mod 100 < P``) or entirely, and count what they drop.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
import itertools
import json
import os
import re
import shutil
import subprocess
import time

PREFIX = 'qf2h'
TABLE = 'qf2h_fault'
RUNNING_TIMEOUT_S = 10.0
_SBIN = '/usr/sbin:/sbin'
_counter = itertools.count(1)


class LinkUnavailable(RuntimeError):
    """The machine cannot make the link (the message says why: a test skips with it)."""


def tool(name: str) -> str | None:
    """Path of ``name`` on PATH or in the sbin directories (root's tools), or None."""
    return shutil.which(name) or shutil.which(name, path=_SBIN)


def missing_requirement(need_nft: bool) -> str | None:
    """Why this machine cannot run the two-namespace tests, or None when it can."""
    if os.geteuid() != 0:
        return f'network namespaces and veth pairs need root (running as uid {os.geteuid()})'
    if tool('ip') is None:
        return '`ip` (iproute2) is not installed'
    if need_nft and tool('nft') is None:
        return '`nft` (the nftables package) is not installed: `apt-get install nftables`'
    return None


def _run(argv: Sequence[str], check: bool = True) -> subprocess.CompletedProcess:
    return subprocess.run(
        list(argv),
        capture_output=True,
        text=True,
        check=check,
        stdin=subprocess.DEVNULL,
        timeout=30,
    )


@dataclass(frozen=True)
class Side:
    """One end of the link: its namespace, interface and address."""

    netns: str
    dev: str
    ip: str

    def exec_argv(self, argv: Sequence[str]) -> list[str]:
        """``argv`` run inside this namespace (``ip netns exec`` execs it: same pid)."""
        return [tool('ip') or 'ip', 'netns', 'exec', self.netns, *argv]

    def running(self) -> bool:
        """Whether this end is operationally up (IFF_RUNNING)."""
        out = _run(
            [tool('ip') or 'ip', '-n', self.netns, '-j', 'link', 'show', 'dev', self.dev]
        ).stdout
        return json.loads(out)[0].get('operstate') == 'UP'

    def socket_owners(self) -> dict:
        """{pid: bound to this end's address?} for every process with a UDP socket here.

        A DDS participant that missed the interface at its start has no socket on it
        (it then announces no address on the link): the signature of a failed discovery.
        """
        out = _run(self.exec_argv([tool('ss') or 'ss', '-uanp'])).stdout
        owners: dict = {}
        for line in out.splitlines()[1:]:
            fields = line.split()
            if len(fields) < 5:
                continue
            on_link = fields[3].startswith(self.ip + ':')
            for pid in re.findall(r'pid=(\d+)', line):
                owners[int(pid)] = owners.get(int(pid), False) or on_link
        return owners

    def counters(self) -> dict:
        """rx/tx bytes and packets of this side's veth end."""
        out = _run(
            [tool('ip') or 'ip', '-n', self.netns, '-j', '-s', 'link', 'show', 'dev', self.dev]
        ).stdout
        stats = json.loads(out)[0]['stats64']
        return {
            'rx_bytes': stats['rx']['bytes'],
            'tx_bytes': stats['tx']['bytes'],
            'rx_packets': stats['rx']['packets'],
            'tx_packets': stats['tx']['packets'],
        }


class VethLink:
    """Namespaces ``plant`` and ``graph`` joined by a veth pair; :meth:`close` removes all.

    :raises LinkUnavailable: when a namespace or the veth pair cannot be made.
    """

    def __init__(self) -> None:
        pid, n = os.getpid(), next(_counter)
        subnet = (pid * 7 + n) % 254 + 1
        self.name = f'{PREFIX}-{pid}-{n}'
        self.plant = Side(f'{self.name}-plant', f'qf{pid}x{n}p', f'10.213.{subnet}.1')
        self.graph = Side(f'{self.name}-graph', f'qf{pid}x{n}g', f'10.213.{subnet}.2')
        self._made: list[str] = []
        self._ip = tool('ip') or 'ip'
        try:
            self._create()
        except (subprocess.CalledProcessError, subprocess.TimeoutExpired, OSError) as exc:
            detail = getattr(exc, 'stderr', '') or str(exc)
            self.close()
            raise LinkUnavailable(
                f'cannot create the network namespaces / veth pair: {str(detail).strip()}'
            ) from None

    def _create(self) -> None:
        ip = self._ip
        for side in (self.plant, self.graph):
            _run([ip, 'netns', 'add', side.netns])
            self._made.append(side.netns)
        # Created in the plant's namespace, the peer moved to the graph's: no interface
        # of the pair ever exists in the machine's own namespace.
        _run(
            [
                ip,
                '-n',
                self.plant.netns,
                'link',
                'add',
                self.plant.dev,
                'type',
                'veth',
                'peer',
                'name',
                self.graph.dev,
                'netns',
                self.graph.netns,
            ]
        )
        for side in (self.plant, self.graph):
            _run([ip, '-n', side.netns, 'addr', 'add', f'{side.ip}/24', 'dev', side.dev])
            _run([ip, '-n', side.netns, 'link', 'set', 'lo', 'up'])
            _run([ip, '-n', side.netns, 'link', 'set', side.dev, 'up'])
        # Fast DDS uses only interfaces that are RUNNING when a participant starts (the
        # kernel sets it a little after "up", from a work queue): wait for it.
        deadline = time.monotonic() + RUNNING_TIMEOUT_S
        while not all(side.running() for side in (self.plant, self.graph)):
            if time.monotonic() > deadline:
                raise LinkUnavailable(f'the veth pair is not running after {RUNNING_TIMEOUT_S} s')
            time.sleep(0.01)

    def close(self) -> None:
        """Delete both namespaces (the veth pair goes with them); never raises."""
        for netns in reversed(self._made):
            try:
                _run([self._ip, 'netns', 'del', netns], check=False)
            except (subprocess.TimeoutExpired, OSError):
                pass
        self._made = []

    # ------------------------------------------------------------------ faults
    def _nft_script(self, script: str) -> None:
        nft = tool('nft') or 'nft'
        proc = subprocess.run(
            [self._ip, 'netns', 'exec', self.plant.netns, nft, '-f', '-'],
            input=script,
            capture_output=True,
            text=True,
            timeout=30,
        )
        if proc.returncode != 0:
            raise LinkUnavailable(f'nft failed in {self.plant.netns}: {proc.stderr.strip()}')

    def check_nft(self) -> None:
        """Make and remove an empty table in the plant's namespace.

        :raises LinkUnavailable: when nftables does not work there.
        """
        self._nft_script(f'add table inet {TABLE}\ndelete table inet {TABLE}\n')

    def drop(self, percent: int) -> None:
        """Drop ``percent`` % of the UDP packets on the veth, both ways (100 = cut it)."""
        if not 0 < percent <= 100:
            raise ValueError(f'percent = {percent}: must be in 1..100')
        match = '' if percent == 100 else f'numgen random mod 100 < {percent} '
        dev = self.plant.dev
        self.clear()
        self._nft_script(
            f'add table inet {TABLE}\n'
            f'add chain inet {TABLE} in {{ type filter hook input priority 0; }}\n'
            f'add chain inet {TABLE} out {{ type filter hook output priority 0; }}\n'
            f'add rule inet {TABLE} in iifname "{dev}" meta l4proto udp {match}'
            f'counter drop\n'
            f'add rule inet {TABLE} out oifname "{dev}" meta l4proto udp {match}'
            f'counter drop\n'
        )

    def dropped_packets(self) -> int:
        """Packets the fault table has dropped so far (both ways); 0 without a table."""
        nft = tool('nft') or 'nft'
        proc = subprocess.run(
            [
                self._ip,
                'netns',
                'exec',
                self.plant.netns,
                nft,
                '-j',
                'list',
                'table',
                'inet',
                TABLE,
            ],
            capture_output=True,
            text=True,
            timeout=30,
        )
        if proc.returncode != 0:
            return 0
        total = 0
        for item in json.loads(proc.stdout).get('nftables', []):
            for expr in item.get('rule', {}).get('expr', []):
                if 'counter' in expr:
                    total += int(expr['counter']['packets'])
        return total

    def clear(self) -> None:
        """Remove the fault table (the link is whole again)."""
        nft = tool('nft') or 'nft'
        subprocess.run(
            [self._ip, 'netns', 'exec', self.plant.netns, nft, 'delete', 'table', 'inet', TABLE],
            capture_output=True,
            text=True,
            timeout=30,
        )

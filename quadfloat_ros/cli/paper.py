# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""``quadfloat paper``: reproduce the paper's experiments on the node graph, on a ROS domain
of the job's own.

The job itself is :func:`quadfloat_ros.cli.paper_job.run_paper`.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

from quadfloat_ros.cli.errors import JobError, UsageError
from quadfloat_ros.cli.options import add_config_option
from quadfloat_ros.cli.verb import Verb
from quadfloat_ros.ros.domains import MAX_DOMAIN_ID, claim_domain

# The job loads scipy (the metrics): main imports it, so that --help does not.

__all__ = ['VERB', 'add_arguments', 'main']


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Where the results go, the configuration, the runs' lengths and the domain."""
    parser.add_argument('--out', type=Path, default=Path('out/paper'), help='output directory')
    add_config_option(parser)
    parser.add_argument(
        '--y-duration',
        type=float,
        default=None,
        help="sim seconds of the y step (default: the scenario's, 200 s)",
    )
    parser.add_argument(
        '--psi-duration',
        type=float,
        default=None,
        help="sim seconds of the psi staircase (default: the scenario's)",
    )
    parser.add_argument(
        '--no-validation', action='store_true', help='skip the three open-loop impulse runs'
    )
    parser.add_argument(
        '--single-process', action='store_true', help='run each graph in one process (faster)'
    )
    parser.add_argument(
        '--jobs',
        type=int,
        default=1,
        metavar='J',
        help='graphs run at once, each a process of its own on a ROS domain of its own '
        '(claimed; the results are the same); default 1',
    )
    parser.add_argument(
        '--domain-id',
        type=int,
        default=None,
        metavar='N',
        help='ROS_DOMAIN_ID of the job (default: a free one, claimed for the job, '
        'so that nothing else on this machine shares its topics)',
    )
    parser.add_argument(
        '--tolerance',
        type=float,
        default=20.0,
        help="allowed deviation from the paper's simulation, %% (default 20)",
    )


def main(args: argparse.Namespace) -> int:
    """Run the job on its domain; 0 when every metric is within tolerance, else 1.

    A batch job has a domain of its own: a simulation or a bag played on the same domain
    would share its topics (the plant stops on a second ``/clock``).
    """
    from quadfloat_ros.cli.paper_job import run_paper

    if args.jobs < 1:
        raise UsageError(f'--jobs {args.jobs}: must be at least 1')
    if args.jobs > 1 and args.domain_id is not None:
        raise UsageError(
            f'--jobs {args.jobs} with --domain-id: runs at once need a domain each; '
            'leave --domain-id unset (free ones are claimed) or use --jobs 1'
        )
    locks = []
    domains: list[int] = []
    if args.domain_id is None:
        try:
            for _ in range(args.jobs):
                domain, lock = claim_domain()
                domains.append(domain)
                locks.append(lock)
        except RuntimeError as exc:  # every domain is taken: this machine's state, not a bug
            for lock in locks:
                lock.close()
            raise JobError(str(exc)) from None
        how = 'a free one, claimed for this job'
    elif not 0 <= args.domain_id <= MAX_DOMAIN_ID:
        raise UsageError(f'--domain-id {args.domain_id}: must be 0..{MAX_DOMAIN_ID}')
    else:
        domains, how = [args.domain_id], '--domain-id'
    try:
        domain = domains[0]
        os.environ['ROS_DOMAIN_ID'] = str(domain)
        if len(domains) == 1:
            print(
                f'ROS_DOMAIN_ID={domain} ({how}; watch with ROS_DOMAIN_ID={domain} '
                'quadfloat status)'
            )
        else:
            print(
                f'ROS_DOMAIN_ID {", ".join(map(str, domains))} (free ones, claimed for this job)'
            )
        return run_paper(
            args.out,
            config=args.config,
            y_duration_s=args.y_duration,
            psi_duration_s=args.psi_duration,
            validation=not args.no_validation,
            single_process=args.single_process,
            tolerance_pct=args.tolerance,
            domains=domains,
        )
    finally:
        for lock in locks:
            lock.close()


VERB = Verb(
    'paper',
    help='reproduce the paper on the node graph (the main job)',
    description='Run the y step, the psi staircase and the three '
    'open-loop impulses on the node graph in lockstep, '
    'recording a bag of each; compute Table 1 from the bags; '
    'write DIR/table1.csv and PNG plots; exit 1 if a metric '
    'is out of tolerance.',
    add_arguments=add_arguments,
    main=main,
)

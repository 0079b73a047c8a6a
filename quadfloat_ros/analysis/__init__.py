# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""Analysis of runs: step metrics, bag replay and validation, the Monte-Carlos, Table 1."""

from quadfloat_ros.lazy import lazy_face

__all__, __getattr__, __dir__ = lazy_face(
    __name__,
    {
        'errors': ['ReplayError', 'StepMetricsError', 'MonteCarloError', 'PaperError'],
        'metrics': [
            'StepMetrics',
            'StepSegment',
            'step_metrics',
            'segment_steps',
            'staircase_metrics',
            'deviation_pct',
            'estimate_noise_std',
            'smooth_signal',
        ],
        'series': ['ReplayWarning', 'Series', 'read_series', 'read_motion', 'find_namespace'],
        'validation': ['ValidationResult', 'simulate_commands', 'validate_model', 'validate_bag'],
        'replay': ['StepAnalysis', 'analyze_steps', 'analyze_bag'],
        'montecarlo': ['MonteCarloResult', 'run_montecarlo', 'draw_vehicles'],
        'mission_montecarlo': [
            'MissionMonteCarloResult',
            'run_mission_montecarlo',
            'strongest_current',
        ],
        'paper': ['Table1Metrics', 'table1_metrics', 'compare', 'format_table'],
        'paper_sim': ['paper_sim_config'],
        'mission_bag': [
            'MissionBag',
            'read_mission_bag',
            'mission_series_from_bag',
            'write_mission_report',
        ],
    },
)

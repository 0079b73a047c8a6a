# Copyright 2026 Quad-float developers
# SPDX-License-Identifier: Apache-2.0
"""The ROS 2 side: QoS, message conversion, CDR, TF, the sim clock, domains."""

from quadfloat_ros.lazy import lazy_face

__all__, __getattr__, __dir__ = lazy_face(
    __name__,
    {
        'errors': ['CdrError', 'MessageError', 'MessageTypeImportError', 'IncompatibleQos'],
        'qos': ['adapted_qos', 'playback_qos', 'qos_compatible'],
        'qos_events': ['WatchesQos'],
        'types': ['GRAPH_TOPICS', 'graph_topics', 'import_message_type'],
        'tf': ['TfDeriver', 'encode_tf_message', 'decode_tf_message'],
        'sim_clock': ['SharedSimClock', 'share_sim_clock'],
        'domains': ['claim_domain'],
        'diagnostics_pub': ['NodeDiagnostics'],
    },
)

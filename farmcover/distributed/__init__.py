"""Scale-out on Ray: connecting to a cluster, and spreading evaluation and benchmark episodes over tasks.

Ray is the optional ``farmcover[ray]`` extra; nothing here imports it until a function needs it.
"""

from __future__ import annotations

from farmcover.distributed.cluster import Cluster, ClusterError, connect

__all__ = ["Cluster", "ClusterError", "connect"]

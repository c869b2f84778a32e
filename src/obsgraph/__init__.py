"""ObsGraph: observation-centric hierarchical scene graphs for embodied reasoning and exploration.

``import obsgraph`` needs only the core dependencies and has no side effects. The vocabulary
lives in :mod:`obsgraph.core`; each layer is its own subpackage (see DESIGN §2).
"""

from obsgraph.core import (
    Detection,
    Intrinsics,
    NodeId,
    Observation,
    ObsGraphError,
    Pose,
)

__version__ = "0.1.0"

__all__ = ["Detection", "Intrinsics", "NodeId", "Observation", "ObsGraphError", "Pose", "__version__"]

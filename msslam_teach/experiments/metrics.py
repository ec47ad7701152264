"""The trajectory metrics, under the path they had before they moved below the filters.

They live in :mod:`msslam_teach.metrics` (the filters use them, so they sit
below them); this module only names them for code written against the old
path.
"""

from msslam_teach.metrics import (  # noqa: F401
    CONVERGENCE_HOLD,
    CONVERGENCE_TOLERANCE,
    CONVERGENCE_WITHIN,
    converged_index,
    converged_step,
    heading_errors,
    position_errors,
    trajectory_metrics,
)

__all__ = ["CONVERGENCE_HOLD", "CONVERGENCE_TOLERANCE", "CONVERGENCE_WITHIN", "converged_index", "converged_step", "heading_errors", "position_errors", "trajectory_metrics"]

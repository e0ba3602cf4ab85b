"""Files: atomic writes of every output, the trajectory CSV, JSON, figures and the ROS 2 export."""

from .files import commit_all, read_trajectory

__all__ = [
    "commit_all",
    "read_trajectory",
]

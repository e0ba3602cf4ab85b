"""Files: atomic writes of every output, the trajectory CSV, JSON, figures and the ROS 2 export."""

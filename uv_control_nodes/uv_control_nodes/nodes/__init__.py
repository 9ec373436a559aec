"""ROS 2 nodes of the control side: thin shells around ``uv_control_nodes.core``."""

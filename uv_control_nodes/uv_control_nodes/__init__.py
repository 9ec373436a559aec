"""Surface and vehicle-side controllers: pure cores in ``core``, ROS 2 nodes in ``nodes``."""

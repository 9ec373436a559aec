"""Pure-Python cores of the simulator. Nothing here imports rclpy or message types."""

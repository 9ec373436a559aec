"""Pure-Python cores of the controllers. Nothing here imports rclpy or message types."""

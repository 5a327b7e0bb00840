"""rclpy helpers shared by the finger nodes."""

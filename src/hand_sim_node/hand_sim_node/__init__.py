"""MuJoCo simulator of the tendon-driven finger and its environment, and the rclpy node that wraps it."""

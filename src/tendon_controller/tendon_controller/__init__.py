"""Tendon position controller (Eq. 18) and its rclpy node."""

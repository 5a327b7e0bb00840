"""Inverse kinematics of the tendon-driven finger (Eqs. 13-17) and its rclpy node."""

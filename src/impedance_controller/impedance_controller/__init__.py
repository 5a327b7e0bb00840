"""Adaptive impedance force controller (Eqs. 7-11) with classical and published baselines, and its rclpy node."""

"""ROS-free maths of the tendon-driven finger: kinematics (Eq. 12), coupling (Eq. 17), tendon matrix (Eqs. 3, 4, 18), configuration."""

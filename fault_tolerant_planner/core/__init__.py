"""
Pure numpy/scipy core: arm model, kinematics, planning, compensation, optimisation, fitting.

Nothing in this package imports rclpy or any ROS message package.
"""

"""ros2_control: the RT robot as its joint_trajectory_controller sees it, and that controller."""

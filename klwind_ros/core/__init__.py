"""ROS-free numeric core of klwind_ros (numpy, scipy and pinocchio only)."""

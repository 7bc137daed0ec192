"""The robot: joint names, Baxter kinematics and limits, arm IK, the position-servo arm model."""

"""ROS glue shared by the nodes: parameters and the main loop, topic names, world topics."""

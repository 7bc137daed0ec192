"""ROS-free I/O: bags, band series, training arrays and the training library, model files,
config files."""

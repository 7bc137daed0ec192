"""klwind_ros: KL control for winding a rubber band with a dual-arm Baxter."""

__version__ = '0.1.0'

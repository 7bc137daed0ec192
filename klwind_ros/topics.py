"""Every topic name klwind_ros uses, defined once (no ROS import: the bag tools read them too).

The robot's own topics are absolute, as the Baxter (or its ros2_control stand-in) dictates
them. The topics klwind_ros adds are relative, so a namespace (``--ros-args -r __ns:=/sim1``)
moves a mock and a planner together; without one they resolve to ``/klwind/...``. Any of
them can be remapped (``-r klwind/band:=/camera/band``). Bags store resolved names:
:func:`absolute` gives them.
"""
from __future__ import annotations

# the robot's (absolute)
JOINT_STATES = '/robot/joint_states'
RIGHT_JOINT_COMMAND = '/robot/limb/right/joint_command'
FORWARD_POSITION_COMMANDS = '/forward_position_controller/commands'
JOINT_TRAJECTORY = '/joint_trajectory_controller/joint_trajectory'

# the band world's (relative), published by mock_baxter
BAND = 'klwind/band'
OBJECT = 'klwind/object'
GLI = 'klwind/gli'
HAND_DISTANCE = 'klwind/hand_distance'
WINDING = 'klwind/winding'
TENSION = 'klwind/tension'
OBJECT_COMPRESSION = 'klwind/object_compression'
EVENTS = 'klwind/events'
MARKERS = 'klwind/markers'

# the planner's telemetry (relative)
PLANNER_STEP = 'klwind/planner/step'
PLANNER_COST_TO_GO = 'klwind/planner/cost_to_go'
PLANNER_GLI = 'klwind/planner/gli'
PLANNER_GLI_SOURCE = 'klwind/planner/gli_source'
PLANNER_HAND_DISTANCE = 'klwind/planner/hand_distance'
PLANNER_MARKERS = 'klwind/planner/markers'


def absolute(name: str, namespace: str = '/') -> str:
    """The resolved name of ``name`` in ``namespace`` (as stored in bags)."""
    if name.startswith('/'):
        return name
    return namespace.rstrip('/') + '/' + name

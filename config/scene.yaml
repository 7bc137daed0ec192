# Geometry of the winding scene (klwind_ros.core.scene), base frame of the robot, metres.
# The GLI levels this gives (docs/winding_world.md): about 1.1 hooked, 2.1 after one winding,
# 3.1 after two (paper: 2.2 and 2.9); it grows by about 0.98 per turn.
scene:
  rod_length_m: 0.16          # object held by the right gripper, along its approach (z) axis
  rod_radius_m: 0.015
  rod_offset_m: 0.0           # rod base beyond the gripper frame origin
  rod_segments: 7             # object polyline segments (paper: 7)
  tool_vertices_m:            # band contact on the left-hand tool, left gripper frame
    - [0.0, 0.015, 0.0]
    - [0.0, 0.0, 0.0]
    - [0.0, -0.015, 0.0]
  hook_position_m: 0.03       # where the band is hooked, from the rod base
  hook_turns: 1.15            # turns of the hooked band before any winding
  winding_pitch_m: 0.02       # advance along the rod per turn
  helix_step_deg: 30.0        # contact vertex spacing on the rod (<= 45: longer chords cut it)
  end_clearance_m: 0.01       # the band leaves the rod this far past its free end
  middle_offset_m: [-0.03, 0.0, -0.03]   # middle vertex shift toward the robot body
  rest_length_m: 0.12         # band slack when the hands are closer than this

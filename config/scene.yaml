# Geometry of the winding scene (klwind_ros.core.scene), base frame of the robot, metres.
# The GLI levels this gives (docs/winding_world.md): about 1.1 hooked, 2.1 after one winding,
# 3.1 after two (paper: 2.2 and 2.9); it grows by about 0.98 per turn.
scene:
  rod_length_m: 0.16          # object held by the right gripper, along its approach (z) axis
  rod_radius_m: 0.015
  rod_offset_m: 0.0           # rod base beyond the gripper frame origin
  rod_direction: [0.0, 0.0, 1.0]   # the rod's axis in the gripper frame: along the approach
                              # axis, as the demonstrations hold it ([1, 0, 0]: crosswise)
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

# The physics world (klwind_ros.core.band.physics, mock_baxter world:=physics): a MuJoCo band.
# Settings that held one and two windings through hand-distance changes
# (../shared/docs/physics-band.md); docs/physics_world.md has what this world measured.
physics:
  nodes: 48                   # band vertices (48 at 1 ms: about 10 times real time)
  timestep_s: 0.001
  band_radius_m: 0.002
  band_mass_kg: 0.02
  band_ea_n: 1.75             # axial stiffness E*A, N: the tension at 100 % strain
  edge_damping: 0.05
  friction: 0.8
  peg_radius_m: 0.005         # the left tool: a peg with two flanges
  peg_half_length_m: 0.015
  peg_offset_m: 0.03          # the peg beyond the left fingertips, along their axis
  peg_axis: [0.857, 0.516, 0.0]   # in the left gripper frame: horizontal as the tool is held
  flange_radius_m: 0.02
  flange_half_thickness_m: 0.002
  object_shape: rod           # rod | stick (box section) | headed (a box head on the free end)
  head_size_m: [0.04, 0.06, 0.03]
  body_mass_kg: 0.2           # object and tool
  slack_tension_n: 0.1        # events: slack below this tension
  contact_loss_s: 0.2         # ... no contact with object or tool for this long
  slip_m: 0.02                # ... the contact on the object moved this far along it
  weld_error_m: 0.01          # ... object or tool pushed this far off its gripper (collision)
  weld_error_rad: 0.15
  wind_pitch_m: 0.008         # turns of a wound start, this far apart

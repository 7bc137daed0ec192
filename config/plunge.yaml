# The plunge (klwind_ros.teach.plunge): the right-arm manoeuvre that winds the
# physics band once, the valve and second plunge that wind it twice, and the physics world
# they need. Read by bench/studies/physics_search.py and the
# tests; docs/physics_world.md has how it was found, what each part does and how robust it is.
# `physics:` overrides the physics: section of scene.yaml.
physics:
  object_shape: bladed        # a collar holds the existing wrap, a head the new one, and a
                              # blade lets that pass toward the hand and then holds it
  blade_size_m: [0.06, 0.015, 0.012]   # 8 cm long: the first plunge winds 4 of 10 seeds
  blade_position_m: 0.10      # at 12 cm the second plunge winds less often
  fork_width_m: 0.11          # two pegs spread the band into a wide loop (0.08 to 0.11 wind)
  peg_offset_m: 0.08          # pegs beyond the left fingertips: the head clears the fingers
plunge:
  hand_m: 0.30                # hand above the fork while the object points down at it
  roll_deg: 190.0             # roll about the object's own axis: the strands cross (175
                              # to 195 wind at hands 0.28 to 0.32 m; 200 at 0.32 and 205
                              # to 210 do not: the middle of the plateau)
  roll_s: 1.5
  push_m: 0.05                # down the band line (0 to 0.10 wind; 0.12 meets the fingers)
  push_s: 1.5
  roll2_deg: -90.0            # roll back part of the way (gives the wrist roll room again)
  roll2_s: 1.5
  enter_s: 1.5
  leave_s: 1.5
  lean_deg: 0.0
  roll_at_deg: 147.0          # pointing down, the object's x axis from the fork's spread
  hold_s: 1.0
  settle_s: 1.0               # to the home pose first (when the caller gives one) ...
  settle_hold_s: 0.5          # ... and wait there: the band starts each plunge the same
by_hand:                      # the first plunge from a home at hand distance H: each setting
                              # a least-squares line in H through these points: the lines
                              # through four searched finds (0.20, 0.25, 0.35, 0.40 m, each
                              # converged at 80, 96 and 128 nodes), the roll back moved to
                              # the middle of its measured plateau (docs/physics_world.md)
  home_m:      [0.20,    0.25,    0.30,    0.35,    0.40]
  roll_deg:    [201.21,  195.20,  189.19,  183.18,  177.17]
  roll_at_deg: [162.26,  160.52,  158.79,  157.05,  155.31]
  push_m:      [0.0174,  0.0149,  0.0125,  0.0100,  0.0076]
  roll2_deg:   [-111.67, -105.70, -99.72,  -93.75,  -87.77]
  lean_deg:    [-1.37,   0.75,    2.88,    5.00,    7.13]
  hand_m:      [0.2652,  0.3089,  0.3527,  0.3964,  0.4401]
valve:                        # after the first plunge, at home: the blade's long side down
  spin_deg: 52.0              # the band (30 to 60 pass the wrap toward the hand)
  spin_s: 1.5
  hold_s: 1.0
second:                       # the second plunge: the plunge's settings, these changed
  roll_at_deg: 250.0          # on from the first's: the blade now holds as the collar
                              # did (233 to 267 wind; the middle, as 2% of it is 5 deg)
  roll_deg: 175.0
  roll2_deg: -75.0            # less back than the first: on the way up w2 reaches its stop
  hand_m: 0.28                # the blade is 3 cm further out than the collar
converged:                    # a valve and second plunge that wind twice at 80, 96 and 128
                              # band nodes (the valve: and second: above wind twice at 48 only);
                              # searched at 80 and 96 nodes, the centre of the winners
                              # (docs/physics_world.md); not yet taught
  spin_deg: 65.3831           # the valve
  roll_at_deg: 252.0141       # the second plunge: overrides of plunge:
  roll_deg: 181.443
  roll2_deg: -67.5292
  hand_m: 0.2877
  push_m: 0.0017
  lean_deg: 5.7806
  w2_cap_rad: 2.95            # the wrist roll held below this (the corner smoothed over 110 ms),
                              # 0.11 rad inside the URDF limit and short of the IK's clamp
by_hand_second:               # the second plunge from a home at H (after by_hand: and the
                              # converged: valve): converged: as searched from 0.30 m, the same
                              # at every H. Measured (docs/physics_world.md): the second wrap
                              # forms only with the hand within about 0.33 m of the fork at the
                              # plunge's bottom, whatever H is (a search at 0.30 m over all six
                              # found none higher), so the hand distance dips to 0.22-0.24 m;
                              # from 0.225 m (at 0.20 the arms' geometry meets under noise)
  home_m:      [0.225,    0.40]
  roll_deg:    [181.443,  181.443]
  roll_at_deg: [252.0141, 252.0141]
  push_m:      [0.0017,   0.0017]
  roll2_deg:   [-67.5292, -67.5292]
  lean_deg:    [5.7806,   5.7806]
  hand_m:      [0.2877,   0.2877]
motion:
  accel_limit_rad_s2: 10.0    # every path of the manoeuvre at H retimed to this (over 50 ms):
                              # what a real controller can follow (issue 29)

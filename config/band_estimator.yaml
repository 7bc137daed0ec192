# Parameters of the band estimator (ros2 run klwind_ros band_estimator --ros-args --params-file
# ...): the band and its GLI from the joint states alone (klwind_ros.core.band.estimator).
band_estimator:
  ros__parameters:
    joint_states_topic: /robot/joint_states
    scene_file: ''                   # the object: default the package's config/scene.yaml
    physics_file: ''                 # the tool and band: default the package's config/plunge.yaml
    start: hooked                    # hooked | wound1 | wound2; set it again to reset the count
    # the count rule (deg): a pointing at the tool, rolled, then levelled adds a wrap
    point_deg: 30.0                  # a pointing begins with the object's axis this near its line
    level_deg: 60.0                  # ... and ends this far from it
    roll_deg: 150.0                  # a wrap if the object rolled this far about its own axis
    vertices: 120                    # of the published polygon (the planner takes up to 500)
    publish_while_pointing: false    # no band or GLI while the object points at the tool

rosbag2_bagfile_information:
  compression_format: ''
  compression_mode: ''
  custom_data: null
  duration:
    nanoseconds: 15980000000
  files:
  - duration:
      nanoseconds: 15980000000
    message_count: 3518
    path: demo_00.mcap
    starting_time:
      nanoseconds_since_epoch: 1800000000000000000
  message_count: 3518
  relative_file_paths:
  - demo_00.mcap
  ros_distro: rosbags
  starting_time:
    nanoseconds_since_epoch: 1800000000000000000
  storage_identifier: mcap
  topics_with_message_count:
  - message_count: 1919
    topic_metadata:
      name: /robot/joint_states
      offered_qos_profiles: []
      serialization_format: cdr
      type: sensor_msgs/msg/JointState
      type_description_hash: 
        RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e
  - message_count: 1599
    topic_metadata:
      name: /klwind/band
      offered_qos_profiles: []
      serialization_format: cdr
      type: geometry_msgs/msg/PolygonStamped
      type_description_hash: 
        RIHS01_b7cf07932f1523d4b4088075945c1a0141f7cd21da87cc940fc61652e9138b46
  version: 9

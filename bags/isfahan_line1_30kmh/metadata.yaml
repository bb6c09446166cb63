rosbag2_bagfile_information:
  compression_format: ''
  compression_mode: ''
  custom_data:
    trc_monitor.lateral_axis: -y
    trc_monitor.line: isfahan_line1
    trc_monitor.model_version: trc-interaction/2 (3 EB beams on a ring, 10-DOF, 
      Hertz, Newmark, FRA Fryba one-sided)
    trc_monitor.profile_seed: '0'
    trc_monitor.sensor_seed: '1'
    trc_monitor.speed_kmh: '30'
    trc_monitor.start_chainage_m: '12352.0'
    trc_monitor.synthetic: 'true: made by trc simulate --bag, not a field recording'
    trc_monitor.vehicle: isfahan_metro
    trc_monitor.vertical_axis: +x
  duration:
    nanoseconds: 48000000000
  files:
  - duration:
      nanoseconds: 48000000000
    message_count: 33122
    path: isfahan_line1_30kmh.mcap
    starting_time:
      nanoseconds_since_epoch: 1777622400000000000
  message_count: 33122
  relative_file_paths:
  - isfahan_line1_30kmh.mcap
  ros_distro: rosbags
  starting_time:
    nanoseconds_since_epoch: 1777622400000000000
  storage_identifier: mcap
  topics_with_message_count:
  - message_count: 30721
    topic_metadata:
      name: /imu/data
      offered_qos_profiles: []
      serialization_format: cdr
      type: sensor_msgs/msg/Imu
      type_description_hash: 
        RIHS01_7d9a00ff131080897a5ec7e26e315954b8eae3353c3f995c55faf71574000b5b
  - message_count: 2401
    topic_metadata:
      name: /odom
      offered_qos_profiles: []
      serialization_format: cdr
      type: nav_msgs/msg/Odometry
      type_description_hash: 
        RIHS01_3cc97dc7fb7502f8714462c526d369e35b603cfc34d946e3f2eda2766dfec6e0
  version: 9

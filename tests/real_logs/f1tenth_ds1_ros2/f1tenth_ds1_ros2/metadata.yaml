rosbag2_bagfile_information:
  compression_format: ''
  compression_mode: ''
  custom_data: null
  duration:
    nanoseconds: 29981108613
  files:
  - duration:
      nanoseconds: 29981108613
    message_count: 2929
    path: f1tenth_ds1_ros2.mcap
    starting_time:
      nanoseconds_since_epoch: 1650775096792845932
  message_count: 2929
  relative_file_paths:
  - f1tenth_ds1_ros2.mcap
  ros_distro: rosbags
  starting_time:
    nanoseconds_since_epoch: 1650775096792845932
  storage_identifier: mcap
  topics_with_message_count:
  - message_count: 1000
    topic_metadata:
      name: /sensors/imu/raw
      offered_qos_profiles: []
      serialization_format: cdr
      type: sensor_msgs/msg/Imu
      type_description_hash: 
        RIHS01_7d9a00ff131080897a5ec7e26e315954b8eae3353c3f995c55faf71574000b5b
  - message_count: 999
    topic_metadata:
      name: /pf/pose/odom
      offered_qos_profiles: []
      serialization_format: cdr
      type: nav_msgs/msg/Odometry
      type_description_hash: 
        RIHS01_3cc97dc7fb7502f8714462c526d369e35b603cfc34d946e3f2eda2766dfec6e0
  - message_count: 930
    topic_metadata:
      name: /ackermann_cmd
      offered_qos_profiles: []
      serialization_format: cdr
      type: ackermann_msgs/msg/AckermannDriveStamped
      type_description_hash: 
        RIHS01_48ca7612a08d3bb72744fd98b71b7cf2ea24c6ad50fa4e1aa0bbad963c90d8cf
  version: 9

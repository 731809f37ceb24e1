rosbag2_bagfile_information:
  compression_format: ''
  compression_mode: ''
  custom_data:
    yawq: '{"vehicle": "{\"mass\": 1300.0, \"yaw_inertia\": 2000.0, \"a\": 1.2, \"b\":
      1.4, \"cf\": 52500.0, \"cr\": 60000.0, \"name\": \"Mavros 2007 Table 1, under-steer,
      I_zz = 2000 kg m^2\", \"tolerances\": {\"steer_offset\": 0.0, \"yaw_rate_bias\":
      0.0, \"sideslip\": 0.0, \"ay_bias\": 0.0, \"yaw_inertia\": 0.0, \"cg_position\":
      0.0}}", "channels": "{\"channels\": {\"u\": {\"topic\": \"/vehicle/twist\",
      \"field\": \"twist.linear.x\"}, \"v\": {\"topic\": \"/vehicle/twist\", \"field\":
      \"twist.linear.y\"}, \"yaw_rate\": {\"topic\": \"/vehicle/twist\", \"field\":
      \"twist.angular.z\"}, \"steer\": {\"topic\": \"/vehicle/steering_angle\", \"field\":
      \"data\"}, \"fy_front\": {\"topic\": \"/axle/front/wrench\", \"field\": \"wrench.force.y\"},
      \"fy_rear\": {\"topic\": \"/axle/rear/wrench\", \"field\": \"wrench.force.y\"},
      \"ay\": {\"topic\": \"/imu\", \"field\": \"linear_acceleration.y\"}}, \"align\":
      {\"rate_hz\": 100.0}}"}'
  duration:
    nanoseconds: 3000000000
  files:
  - duration:
      nanoseconds: 3000000000
    message_count: 1955
    path: table1_under_ros2.db3
    starting_time:
      nanoseconds_since_epoch: 1765530000000000000
  message_count: 1955
  relative_file_paths:
  - table1_under_ros2.db3
  ros_distro: rosbags
  starting_time:
    nanoseconds_since_epoch: 1765530000000000000
  storage_identifier: sqlite3
  topics_with_message_count:
  - message_count: 301
    topic_metadata:
      name: /vehicle/twist
      offered_qos_profiles: []
      serialization_format: cdr
      type: geometry_msgs/msg/TwistStamped
      type_description_hash: 
        RIHS01_5f0fcd4f81d5d06ad9b4c4c63e3ea51b82d6ae4d0558f1d475229b1121db6f64
  - message_count: 151
    topic_metadata:
      name: /vehicle/steering_angle
      offered_qos_profiles: []
      serialization_format: cdr
      type: std_msgs/msg/Float64
      type_description_hash: 
        RIHS01_705ba9c3d1a09df43737eb67095534de36fd426c0587779bda2bc51fe790182a
  - message_count: 601
    topic_metadata:
      name: /axle/front/wrench
      offered_qos_profiles: []
      serialization_format: cdr
      type: geometry_msgs/msg/WrenchStamped
      type_description_hash: 
        RIHS01_8dc3deaf06b2ab281f9f9a742a8961c328ca7cec16e3fd6586d3a5c83fa78f77
  - message_count: 601
    topic_metadata:
      name: /axle/rear/wrench
      offered_qos_profiles: []
      serialization_format: cdr
      type: geometry_msgs/msg/WrenchStamped
      type_description_hash: 
        RIHS01_8dc3deaf06b2ab281f9f9a742a8961c328ca7cec16e3fd6586d3a5c83fa78f77
  - message_count: 301
    topic_metadata:
      name: /imu
      offered_qos_profiles: []
      serialization_format: cdr
      type: sensor_msgs/msg/Imu
      type_description_hash: 
        RIHS01_7d9a00ff131080897a5ec7e26e315954b8eae3353c3f995c55faf71574000b5b
  version: 9

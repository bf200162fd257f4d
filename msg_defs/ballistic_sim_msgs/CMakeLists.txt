cmake_minimum_required(VERSION 3.8)
project(ballistic_sim_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)
find_package(geometry_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/Burst.msg"
  "msg/Collision.msg"
  "msg/Collisions.msg"
  "msg/Deposit.msg"
  "msg/Deposits.msg"
  "msg/EruptionStatus.msg"
  "msg/TrackPoint.msg"
  "msg/Tracks.msg"
  DEPENDENCIES std_msgs geometry_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()

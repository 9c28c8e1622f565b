cmake_minimum_required(VERSION 3.8)
project(franka_msgs)
find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(action_msgs REQUIRED)
find_package(std_msgs REQUIRED)
find_package(geometry_msgs REQUIRED)
find_package(sensor_msgs REQUIRED)
rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/GraspEpsilon.msg"
  "msg/CollisionIndicators.msg"
  "msg/Elbow.msg"
  "msg/Errors.msg"
  "msg/FrankaRobotState.msg"
  "action/Move.action"
  "action/Grasp.action"
  "action/Homing.action"
  "action/ErrorRecovery.action"
  DEPENDENCIES action_msgs std_msgs geometry_msgs sensor_msgs)
ament_package()

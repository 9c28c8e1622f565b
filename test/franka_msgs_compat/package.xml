<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>franka_msgs</name>
  <version>0.0.0</version>
  <description>TEST ONLY: the franka_msgs gripper actions (Move, Grasp, Homing, GraspEpsilon),
    ErrorRecovery and FrankaRobotState written to the fields of frankarobotics/franka_ros2
    jazzy, so the gripper adapter and the reflex / recovery cycle can be tested over DDS where
    franka_msgs is not installable. Built into a temporary workspace by
    scripts/build_franka_msgs_compat.sh; never install it next to the real franka_msgs.</description>
  <maintainer email="sfp_ros@example.com">sfp_ros developers</maintainer>
  <license>MIT</license>
  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>
  <depend>action_msgs</depend>
  <depend>std_msgs</depend>
  <depend>geometry_msgs</depend>
  <depend>sensor_msgs</depend>
  <exec_depend>rosidl_default_runtime</exec_depend>
  <member_of_group>rosidl_interface_packages</member_of_group>
  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>

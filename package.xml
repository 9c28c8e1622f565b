<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>sfp_ros</name>
  <version>0.1.0</version>
  <description>Streaming Flow Policy for the Franka Research 3, with a MuJoCo bridge that emulates
    the FR3 and RealSense drivers.</description>
  <maintainer email="sfp_ros@example.com">sfp_ros developers</maintainer>
  <license>MIT</license>

  <!-- ROS 2 (rosdep keys) -->
  <exec_depend>rclpy</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>trajectory_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>lifecycle_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>controller_manager</exec_depend>
  <!-- the real robot: franka_ros2 (jazzy) built in the same workspace -->
  <exec_depend>franka_bringup</exec_depend>
  <exec_depend>franka_example_controllers</exec_depend>
  <exec_depend>franka_msgs</exec_depend>
  <exec_depend>joint_trajectory_controller</exec_depend>
  <!-- Python (rosdep keys); torch, diffusers, safetensors, mcap: requirements-robot.txt -->
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>

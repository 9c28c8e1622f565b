# controllers_yaml for franka_bringup's franka.launch.py (franka_ros2 jazzy):
#   ros2 launch franka_bringup franka.launch.py robot_type:=fr3 robot_ip:=<ip> \
#       load_gripper:=true controllers_yaml:=$(ros2 pkg prefix sfp_ros)/share/sfp_ros/config/fr3_controllers.yaml
# It replaces franka_bringup/config/controllers.yaml, so it keeps the two broadcasters that
# franka.launch.py spawns itself (joint_state_broadcaster, franka_robot_state_broadcaster) and
# adds the JointTrajectoryController policy_node streams to (spawned by fr3_real.launch.py).
#
# Why the effort interface (as franka_fr3_moveit_config's fr3_arm_controller): the JTC's PID
# turns the reference into torques, and franka_hardware rate-limits torque commands by
# default (torque_command_rate_limiter_active_), so a corner in the reference cannot abort
# the robot. On the position interface the JTC's interpolation of position-only points is
# piecewise linear and libfranka's joint-position rate limiter is off: every corner is a
# velocity step that its motion generator aborts on (joint_motion_generator_*_discontinuity).
/**:
  controller_manager:
    ros__parameters:
      update_rate: 1000  # Hz, the FR3's servo rate
      thread_priority: 98
      overruns:
        manage: false
        print_warnings: false

      joint_state_broadcaster:
        type: joint_state_broadcaster/JointStateBroadcaster

      franka_robot_state_broadcaster:
        type: franka_robot_state_broadcaster/FrankaRobotStateBroadcaster
        state_interfaces:
          robot_state

      fr3_arm_controller:
        type: joint_trajectory_controller/JointTrajectoryController

      # kinesthetic teaching (README "Teach a new task"): the arm follows the hand, no
      # setpoint moves it; switched to from fr3_arm_controller and back
      gravity_compensation_example_controller:
        type: franka_example_controllers/GravityCompensationExampleController

/**:
  franka_robot_state_broadcaster:
    ros__parameters:
      convenience_publish_rate: 1000

/**:
  fr3_arm_controller:
    ros__parameters:
      command_interfaces:
        - effort
      state_interfaces:
        - position
        - velocity
      joints:
        - fr3_joint1
        - fr3_joint2
        - fr3_joint3
        - fr3_joint4
        - fr3_joint5
        - fr3_joint6
        - fr3_joint7
      allow_partial_joints_goal: false        # the policy always sends all seven joints
      # each trajectory starts from the reference it was following, not the measured state
      # (the JTC's default, false): a restart at the measured joints jolts the arm by its
      # tracking lag at every setpoint (README "Which interface at which rate")
      interpolate_from_desired_state: true
      cmd_timeout: 0.0                        # hold the last point (policy_node holds itself)
      gains:  # franka_fr3_moveit_config/config/fr3_ros_controllers.yaml
        fr3_joint1: { p: 600., d: 30., i: 0., i_clamp: 1. }
        fr3_joint2: { p: 600., d: 30., i: 0., i_clamp: 1. }
        fr3_joint3: { p: 600., d: 30., i: 0., i_clamp: 1. }
        fr3_joint4: { p: 600., d: 30., i: 0., i_clamp: 1. }
        fr3_joint5: { p: 250., d: 10., i: 0., i_clamp: 1. }
        fr3_joint6: { p: 150., d: 10., i: 0., i_clamp: 1. }
        fr3_joint7: { p: 50., d: 5., i: 0., i_clamp: 1. }

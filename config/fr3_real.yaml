# Real FR3 with franka_ros2 (jazzy) and realsense-ros 4.x: `ros2 launch sfp_ros
# fr3_real.launch.py robot_ip:=<ip> params:=<this file>` (README "From the simulator to the
# robot" lists every step). policy_node and sfp_gripper_adapter read their sections; the
# sim_bridge section is only read by the swap rehearsal (test/test_swap_rehearsal.py), where
# the bridge stands in for franka_bringup exactly as configured here.
#   - franka_bringup: robot_type:=fr3 load_gripper:=true joint_state_rate:=30
#     controllers_yaml:=<share>/config/fr3_controllers.yaml (JTC fr3_arm_controller, effort)
#   - realsense2_camera with align_depth.enable:=true (image policies)
#   - a perception node publishing the task features the checkpoint was trained with on
#     /sfp/task_features (only for checkpoints that use features)
sim_bridge:
  ros__parameters:
    joint_state_rate: 30.0      # franka_bringup's default
    physics_hz: 1020.0          # a multiple of 30 Hz close to the FR3's 1 kHz servo rate
    trajectory_topic: /fr3_arm_controller/joint_trajectory
    trajectory_interface: effort
    gripper_topic: ""           # a real FR3 has only the franka_gripper actions
    gripper_namespace: /franka_gripper
    camera_enabled: true        # standing in for realsense2_camera: a 4:3 D435 colour profile
    camera_width: 320           # + aligned depth (the driver's default is 640x480; the policy
    camera_height: 240          # fits either; 320x240 keeps a 2-core CI machine real time)
    camera_rate: 30.0
    camera_latency: 0.04

sfp_gripper_adapter:
  ros__parameters:
    namespace: /franka_gripper
    speed: 0.1                  # m/s
    force: 70.0                 # N, the Franka Hand's continuous grasp force
    server_timeout: 30.0        # s to wait for franka_gripper's action servers

policy_node:
  ros__parameters:
    checkpoint: /path/to/your/policy.safetensors
    autostart: false          # configure + activate by hand once the robot is ready
    control_rate: 100.0       # on the JTC's effort interface (fr3_controllers.yaml): the
                              # smooth rate (docs/performance.md "Which command interface")
    output: joint_trajectory
    trajectory_stamp: zero    # stamp 0: the JTC starts on receipt (a clock offset cannot reject)
    joint_states_topic: /joint_states            # merged by franka_bringup (30 Hz default)
    trajectory_topic: /fr3_arm_controller/joint_trajectory
    forward_topic: /fr3_position_controller/commands
    gripper_topic: /sfp/gripper_command
    image_topic: /camera/camera/color/image_raw
    camera_info_topic: /camera/camera/color/camera_info  # live K: frames warped to the trained camera
    depth_topic: /camera/camera/aligned_depth_to_color/image_raw  # depth checkpoints only
    features_topic: /sfp/task_features
    robot_state_topic: /franka_robot_state_broadcaster/robot_state  # robot_mode (reflex, user
                                # stop): hold until /action_server/error_recovery has run
    arm_joints: [fr3_joint1, fr3_joint2, fr3_joint3, fr3_joint4, fr3_joint5, fr3_joint6,
                 fr3_joint7]
    gripper_joint: fr3_finger_joint1
    stale_timeout: 0.1        # 3 joint-state periods at 30 Hz
    image_stale_timeout: 0.25 # camera frames (realsense-ros and the rehearsal's bridge: 30 fps)
    max_stamp_offset: 0.5     # s; needs the robot PC and this PC on one clock (chrony / PTP)
    max_tracking_error: 0.2   # rad from the last setpoint: moved by hand -> re-arm
    rearm_ticks: 3
    chunk_start: crossfade
    crossfade_actions: 4
    plan_ahead: 0.005
    euler_steps: 10
    late_plan: continue
    timing: deadline
    spin_wait: 0.0005
    realtime_priority: 20     # below franka_ros2's control loop; needs rtprio rights
    position_margin: 0.1      # more room on the real robot
    velocity_scale: 0.5
    acceleration_scale: 0.5
    jerk_scale: 0.5
    sampler: ""               # diffusion checkpoints: ddpm | ddim ("": as trained)
    inference_steps: 0        # diffusion checkpoints: denoising steps (0: the sampler's default)
    lead: 0                   # SFP checkpoints: actions a chunk runs ahead (1: a servo lagging an action)
    device: cpu
    seed: 0
    num_threads: 1            # torch CPU threads (1 is fastest for this network)

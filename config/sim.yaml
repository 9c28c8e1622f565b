# Simulated FR3: `sim_bridge` emulates franka_ros2 + realsense-ros on the same topics.
#   sim_bridge  --ros-args --params-file config/sim.yaml
#   policy_node --ros-args --params-file config/sim.yaml
sim_bridge:
  ros__parameters:
    task: reach               # reach | pick_lift | bimodal
    seed: 20000               # episode k uses seed + k (demonstrations: 0-99, evaluation: 10000+)
    physics_hz: 1000.0
    joint_state_rate: 100.0   # franka_bringup publishes 30 Hz by default; 100 is stricter
    camera_enabled: true
    camera_rate: 30.0         # the D435's default profile (15 as an option); the camera runs
                              # on its own clock, asynchronous to the control ticks
    camera_latency: 0.04      # s from a frame's exposure (its stamp) to its publication; the
                              # same model collect and the ROS-free evaluation use
    camera_width: 128         # the D435's 4:3 framing at the recordings' size; policy_node
                              # fits it to the network's 96x96 (640x480 stays real time
                              # too: frames render on their own thread, docs/performance.md)
    camera_height: 96
    camera_depth: true
    camera_fx: 0.0            # another D435 unit's lens (its camera_info K, px) to render;
    camera_fy: 0.0            # 0: the nominal lens
    camera_cx: 0.0
    camera_cy: 0.0
    cameras: camera           # realsense-ros camera names rendered: camera (the D435 above);
                              # camera,wrist adds the hand's (a D405, /camera/wrist/...)
    real_time_factor: 1.0     # != 1 needs publish_clock and use_sim_time on every node
    publish_clock: false
    command_timeout: 0.5      # s without a command -> reported as holding (controllers hold)
    gripper_segment_time: 0.1 # s for the fingers to reach a new /sfp/gripper_command
    trajectory_interface: effort  # the JTC's command interface (config/fr3_controllers.yaml);
                              # `position` also checks acceleration / jerk of its reference
    reset_settle_time: 0.3    # s after /sim/reset in which arm commands in flight are ignored
    abort_on_reflex: false    # true: a would-be reflex stops the arm until error recovery,
                              # as the robot does (counted either way)
    guiding_damping: 100.0    # N s/m of the hand-guided arm (/sim/guiding on): a hand's force
                              # on /sim/hand_wrench moves the TCP at force / damping
    interpolate_from_desired_state: true  # the JTC's parameter, as config/fr3_controllers.yaml
                              # sets it: each trajectory starts from the reference it followed;
                              # false (the JTC's default) restarts it at the measured joints, a
                              # jolt each tick, and a grasp lifted at 100 Hz slips out
                              # (docs/performance.md "Which command interface at which rate")
    trajectory_topic: /fr3_arm_controller/joint_trajectory
    forward_topic: /fr3_position_controller/commands
    gripper_topic: /sfp/gripper_command
    gripper_namespace: /franka_gripper  # franka_gripper's homing / move / grasp actions
    joint_states_topic: /joint_states

policy_node:
  ros__parameters:
    checkpoint: ""            # "" = the shipped camera reach checkpoint
    autostart: true
    control_rate: 100.0       # Hz; a multiple of the demo rate runs sub-steps (SFP: Euler
                              # steps). On the JTC's effort interface 100 Hz moves the arm
                              # as smoothly as 10 Hz and reacts within a tick (README,
                              # "Which rate")
    output: joint_trajectory  # joint_trajectory | forward_command
    trajectory_stamp: zero    # zero: the JTC starts on receipt (immune to clock offsets) | now
    joint_states_topic: /joint_states
    trajectory_topic: /fr3_arm_controller/joint_trajectory
    forward_topic: /fr3_position_controller/commands
    gripper_topic: /sfp/gripper_command
    image_topic: /camera/camera/color/image_raw
    camera_info_topic: /camera/camera/color/camera_info  # live K: frames warped to the trained camera
    depth_topic: /camera/camera/aligned_depth_to_color/image_raw  # depth checkpoints only
    features_topic: /sfp/task_features
    robot_state_topic: /franka_robot_state_broadcaster/robot_state  # robot_mode: a reflex
                              # holds until error recovery (where franka_msgs is installed)
    arm_joints: [fr3_joint1, fr3_joint2, fr3_joint3, fr3_joint4, fr3_joint5, fr3_joint6,
                 fr3_joint7]
    gripper_joint: fr3_finger_joint1
    stale_timeout: 0.25       # s; an input that arrived longer ago holds the robot
    image_stale_timeout: 0.25 # s; the same for camera frames (15-30 Hz)
    max_stamp_offset: 0.5     # s; a message stamped further from the node's clock is invalid
    max_tracking_error: 0.3   # rad from the last setpoint: moved externally -> re-arm
    rearm_ticks: 3            # valid ticks in a row before streaming resumes after a fault
    chunk_start: crossfade    # crossfade: no step, no kink at chunk boundaries | blend: no
                              # step | measured: the paper's (a step of the tracking lag)
    crossfade_actions: 4      # demo actions the old chunk's flow fades into the new one
    plan_ahead: 0.005         # s; sub-stepping encodes the next chunk's observation early
    euler_steps: 10           # SFP: Euler steps per demo action at most; ticks between: a spline
    late_plan: continue       # a plan still running at the boundary: the finished chunk's
                              # flow streams on (up to one demo step) | wait: the tick waits
    timing: deadline          # deadline: absolute steady-clock deadlines | timer (rclpy)
    spin_wait: 0.0005         # s busy-waited before each deadline (sleeps wake late); under
                              # SCHED_FIFO only up to 10% of a core (the kernel throttles more)
    realtime_priority: 20     # SCHED_FIFO while active (refused without rtprio: a warning)
    position_margin: 0.05     # rad kept from every joint limit
    velocity_scale: 0.8       # fraction of the FR3 velocity limits
    acceleration_scale: 0.8   # fraction of the FR3 acceleration limits
    jerk_scale: 0.8           # fraction of the FR3 jerk limit (binds above ~300 Hz)
    sampler: ""               # diffusion checkpoints: ddpm | ddim ("": as trained)
    inference_steps: 0        # diffusion checkpoints: denoising steps (0: the sampler's default)
    lead: 0                   # SFP checkpoints: actions a chunk runs ahead (1: a servo lagging an action)
    device: cpu
    seed: 0
    num_threads: 1            # torch CPU threads (1 is fastest for this network)

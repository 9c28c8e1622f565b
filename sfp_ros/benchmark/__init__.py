"""The streaming benchmark behind docs/performance.md (`performance`), one module a section.

Sections (each measured side by side within this run, so ratios are comparable):
  latency     the bare forward (the floor), then time to first action and per action of
              SFP, DP-DDPM100, DP-DDIM10, flow matching over the chunk and regression, on
              one backbone, for state and image observations (random weights: the cost of
              a forward does not depend on its values)
  ticks       the streaming controller's tick (ROS-free) at 10 Hz - 1 kHz, chunk-boundary
              ticks separately, the safety filter's share
  nodes       sim_bridge + policy_node over DDS at 100 Hz / 500 Hz / 1 kHz, an independent
              probe: missed ticks and jitter from the setpoints' stamps
  boundaries  setpoint steps at chunk boundaries vs inside chunks near the reach goal, 10 Hz,
              the paper's chunk start against the blended one (nodes, DDS)
  smoothness  sub-stepped SFP at 100 Hz / 1 kHz against the same policy's 10 Hz actions
              linearly interpolated to that rate (ROS-free closed loop): derivative
              percentiles and the would-be reflexes of each stream at the 1 kHz servo
  interfaces  policy_node -> the JTC on its effort or position interface at 10 / 100 Hz, or
              the forward position controller at 1 kHz (DDS, scored reach episodes): the
              arm's measured acceleration / jerk and the would-be reflexes at the servo
  bridge      sim_bridge's real-time factor and delivered frames with 640x480 colour +
              aligned depth at 15 Hz
  startup     policy_node's exec -> active and exec -> first setpoint with the shipped
              checkpoint beside a running bridge (DDS)
  training    image training on Push-T: a step's data path, encoder, forward and backward,
              steps/s at 1 thread, 2 threads and 2 torchrun processes (SFP and DP-DDPM)
"""

SECTIONS = ("latency", "ticks", "nodes", "boundaries", "smoothness", "interfaces", "bridge",
            "startup", "training")

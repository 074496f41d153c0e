# Scenario rig_soft: the two-leg rig walking on soft under fuzzy-adaptive force control, in
# simulation (rig paper: stride 0.15 m, body height 0.2 m, duty factor 0.75, cycle 8 s, 12 N).
#   hexapod-compliance bringup --scenario rig_soft
# or each node: ros2 run hexapod_compliance <node> --ros-args --params-file config/rig_soft.yaml
/**:
  ros__parameters:
    use_sim_time: true
    robot: rig
sim_hardware:
  ros__parameters:
    use_sim_time: false            # the simulator is the clock
    terrain: "soft"
    force_noise_n: 0.05
    can_interface: socketcand
    socketcand_port: 29536
leg_driver:
  ros__parameters:
    can_interface: socketcand
    socketcand_port: 29536
    enable_on_start: true
force_filter:
  ros__parameters:
    cutoff_hz: 20.0
    order: 2
impedance_controller:
  ros__parameters:
    mode: fuzzy_adaptive
    control_rate_hz: 100.0
gait_generator:
  ros__parameters:
    gait: rig
    walking: true
    cycle_s: 8.0
    duty_factor: 0.75
    stride_m: 0.15
    body_height_m: 0.2
    body_weight_n: 24.0
body_accommodation:
  ros__parameters:
    source: feet

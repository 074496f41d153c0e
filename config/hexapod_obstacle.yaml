# Scenario hexapod_obstacle: hard ground with a 2 cm block across the path at x 0.30-0.40 m.
#   hexapod-compliance bringup --scenario hexapod_obstacle
/**:
  ros__parameters:
    use_sim_time: true
    robot: hexapod
sim_hardware:
  ros__parameters:
    use_sim_time: false
    terrain: hard
    obstacles: "0.30:0.40:0.02"
    can_interface: socketcand
    socketcand_port: 29537
leg_driver:
  ros__parameters:
    can_interface: socketcand
    socketcand_port: 29537
    enable_on_start: true
impedance_controller:
  ros__parameters:
    mode: active_compliance
gait_generator:
  ros__parameters:
    gait: tripod
    walking: true
    cycle_s: 3.0
    duty_factor: 0.55
    stride_m: 0.12
    clearance_m: 0.05
    swing_lift_fraction: 0.3       # rise before moving on, come down from above
    body_height_m: 0.2
    body_weight_n: 48.3
    load_ramp_s: 0.3
body_accommodation:
  ros__parameters:
    source: feet

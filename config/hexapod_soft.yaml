# Scenario hexapod_soft: the six-legged robot on foam (400 N/m: 4-5 cm sinkage), a slow ripple gait.
#   hexapod-compliance bringup --scenario hexapod_soft
/**:
  ros__parameters:
    use_sim_time: true
    robot: hexapod
sim_hardware:
  ros__parameters:
    use_sim_time: false
    terrain: foam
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
    gait: ripple                   # four or five feet down: no leg carries half the body
    walking: true
    cycle_s: 6.0                   # soft soil: slow, long support
    duty_factor: 0.75
    stride_m: 0.08
    body_height_m: 0.16            # low: leaves the legs reach to compensate 4-5 cm sinkage
    body_weight_n: 48.3
    load_ramp_s: 0.3
    attitude_gain_nm_per_rad: 30.0
    attitude_damping_nm_s_per_rad: 10.0
    attitude_integral_nm_per_rad_s: 10.0   # levels a body that uneven sinkage tilts
    max_sinkage_m: 0.06            # eq. 4: plan the stance feet lower by the sinkage learnt
body_accommodation:
  ros__parameters:
    source: feet

# Scenario hexapod_sand: the six-legged robot on dry sand (plastic sinkage), a slow tripod.
#   hexapod-compliance bringup --scenario hexapod_sand
/**:
  ros__parameters:
    use_sim_time: true
    robot: hexapod
sim_hardware:
  ros__parameters:
    use_sim_time: false
    terrain: sand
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
    cycle_s: 6.0                   # soft soil: slow, long double support
    duty_factor: 0.65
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

# The simulated rig as a separate process: sim_hardware serves socketcand on 127.0.0.1 and
# leg_driver connects to it (no vcan needed).
#   ros2 run hexapod_compliance sim_hardware --ros-args --params-file config/sim_rig.yaml
#   ros2 run hexapod_compliance leg_driver --ros-args --params-file config/sim_rig.yaml
sim_hardware:
  ros__parameters:
    robot: rig
    terrain: sand
    real_time_factor: 1.0
    can_interface: socketcand
    socketcand_port: 29536
    force_noise_n: 0.05
leg_driver:
  ros__parameters:
    robot: rig
    can_interface: socketcand
    socketcand_host: 127.0.0.1
    socketcand_port: 29536
    enable_on_start: true
    use_sim_time: true

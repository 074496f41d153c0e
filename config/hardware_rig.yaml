# The real rig: leg_driver on the robot's CAN controller (SocketCAN can0, 1 Mbit/s).
#   ros2 run hexapod_compliance leg_driver --ros-args --params-file config/hardware_rig.yaml
leg_driver:
  ros__parameters:
    robot: rig
    can_interface: socketcan
    can_channel: can0
    can_bitrate: 1000000
    publish_rate_hz: 100.0
    enable_on_start: false       # enable explicitly: ros2 service call /leg_driver/enable ...
    command_timeout_s: 0.2       # no joint command for 0.2 s: the boards hold position
    timeout_action: hold
    heartbeat_timeout_s: 0.5
    bus_timeout_s: 1.0
    clamp_tolerance_rad: 0.05    # a command further outside the joint limits is refused, not clamped

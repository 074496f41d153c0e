# Scenario insertion (hexapod paper, Fig. 8): the hexapod on hard ground inserts the 60 mm tube
# on its front into the 65 mm hole behind a funnel 110 mm deep, by moving its body only.
#   hexapod-compliance bringup --scenario insertion     (then: insertion_teleop, key i)
/**:
  ros__parameters:
    use_sim_time: true
    robot: hexapod
sim_hardware:
  ros__parameters:
    use_sim_time: false
    terrain: hard
    can_interface: socketcand
    socketcand_port: 29537
    stand_height_m: 0.185          # the gait's body height: the hole is placed from there
    funnel: true
    funnel_offset_m: [0.02, 0.04, 0.015]   # mouth 2 cm ahead; hole axis 4 cm left, 1.5 cm up
leg_driver:
  ros__parameters:
    can_interface: socketcand
    socketcand_port: 29537
    enable_on_start: true
    tool_node: 7
impedance_controller:
  ros__parameters:
    mode: active_compliance        # eq. 3: the stance feet's references carry the body's
                                   # height (under force tracking it drifts at ~0.5 mm/s)
gait_generator:
  ros__parameters:
    gait: tripod
    walking: false                 # steps only while the body is moved
    cycle_s: 4.0
    duty_factor: 0.55
    stride_m: 0.08
    body_height_m: 0.17            # leaves the legs reach to raise the body by 2.5 cm (at
                                   # 0.2 m the feet 0.1 m out are at the knee's limit)
    body_weight_n: 48.3
    load_ramp_s: 0.3
    tool_load: true                # the feet take over the tube's measured wrench
    heading_gain_per_s: 3.0        # the tube's side force would turn the body: hold the yaw
    max_speed_mps: 0.03
body_accommodation:
  ros__parameters:
    source: tool
    rate_hz: 100.0                 # the insertion's cycle: as the legs' control
    law: normal_tangent
    normal_force_n: 8.0            # F_p of eq. 6
    normal_gain_mps_per_n: 0.001   # lambda: approach at lambda F_p = 8 mm/s (lambda k = 10/s on
                                   # the 10 kN/m contact: no chatter with the body's lag)
    contour_speed_mps: 0.01        # V_tau
    friction_coefficient: 0.2      # n = f turned back by atan(mu): f/|f| is tilted by the
                                   # friction angle, and F_n then settles ~2 N below F_p
    # eq. 5 for the comparison (law: linear): approach at g_x P = 20 mm/s, and on the funnel's
    # 24.4 deg cone the same quasi-static normal force as F_p, F_n = g_x P tan(a) / (g_l cos(a)
    # + g_x sin(a) tan(a)) = 8 N.
    gains: [0.0008, 0.00108, 0.00108]
    programmed_force: [-25.0, 0.0, 0.0]
    max_speed_mps: 0.03

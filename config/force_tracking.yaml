# Force tracking of every foot (impedance_controller), SI units. Rig paper Table 3 unless noted.
impedance_controller:
  ros__parameters:
    mode: fuzzy_adaptive        # open_loop | adaptive | fuzzy_adaptive
    control_rate_hz: 100.0
    m_d: 1.0                    # target inertia, kg
    b_d: 150.0                  # target damping, N s/m
    k_d: 200.0                  # target stiffness, N/m
    beta: 1.0                   # xi2 / xi1, m^2
    xi0: 80.0                   # xi1 = xi2 = 80
    xi_min: 10.0
    xi_max: 400.0
    xi_update: incremental      # xi(k) = xi(k-1) + delta_xi; or absolute: xi0 + delta_xi
    # Table 3's k_e(0) = 10000 read as N/m oscillates on hard ground and on sand's stiff
    # unloading branch (see ForceTrackingConfig); start at twice the stiffest ground instead.
    k_e0: 200000.0
    k_e_min: 50.0
    k_e_max: 10000000.0
    x_e_min: -0.1
    x_e_max: 0.5
    gamma_dev_f: 50.0           # N
    gamma_inc_f: 0.4            # N per control cycle
    gamma_delta_xi: 5.0

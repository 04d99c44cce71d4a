# Parameters of the controller node (qc_controller controller), in any namespace (see road.yaml).
/**/controller:
  ros__parameters:
    # state_feedback: u = -K x with these gains; preview_lq: a discrete LQ designed for the
    # car the plant announces, fed the road ahead, on the cost weighted by ride_weights; mpc:
    # the same cost over mpc_horizon steps within the car's limits (OSQP); add, sh_add: a
    # semi-active damper's switching laws
    law: state_feedback
    ride_weights: [10000.0, 100000.0, 1.0e-05]
    # mpc: the same cost over a horizon [steps], within a travel limit [m] (0 = none); a
    # solve longer than mpc_time_limit [s] (0 = none) takes preview_lq for that step
    mpc_horizon: 50
    mpc_travel_limit: 0.15
    mpc_time_limit: 0.0
    # add / sh_add (a semi-active damper's switching laws): sh_add's crossover from skyhook to
    # ADD [Hz]
    sh_add_crossover: 2.0
    gains: [0.0, 0.0, 0.0, 0.0]
    state_convention: absolute
    vehicle: table1
    lqr_q_diag: [0.0, 0.0, 0.0, 0.0]
    lqr_r: 0.0
    # continuous: control.lqr on the continuous car; discrete: control.dlqr on the car sampled
    # exactly at the plant's dt (from each episode's start report), the force held
    lqr_design: continuous
    # state: the plant's exact state; estimator: a Kalman filter on sensors and the applied
    # force (LQG; needs state_convention deflection), with its road and sensor noise model
    state_source: state
    process_noise: 0.0010106474906715504  # ISO 8608 class C at 20 m/s
    road_corner_frequency: 1.3823007675795087
    sensor_noise: [0.05, 0.05, 0.0005]

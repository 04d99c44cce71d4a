# Parameters of the plant node (qc_plant plant), in any namespace (see road.yaml).
/**/plant:
  ros__parameters:
    vehicle: table1
    sprung_mass: -1.0           # negative: the preset's value
    unsprung_mass: -1.0
    suspension_stiffness: -1.0
    tire_stiffness: -1.0
    suspension_damping: -1.0
    tire_damping: -1.0
    dt: 0.001
    duration: 5.0
    real_time_factor: 0.0
    input_timeout: 5.0
    divergence_limit: 10.0
    autostart: true
    road_preview: 256
    road_input: displacement
    road_force_gain: 1.0
    # the realistic car, all off: an actuator force limit [N] and lag [s], a wheel that can
    # leave the road, and sensor noise std / bias per sensors channel [m/s^2, m/s^2, m]
    force_limit: 0.0
    actuator_time_constant: 0.0
    tire_lift_off: false
    # active: a force actuator beside b1; semi_active: a controllable damper in place of b1,
    # its coefficient within damping_range [N s/m] (actuator_time_constant: its valve's lag)
    actuator: active
    damping_range: [300.0, 4000.0]
    noise_std: [0.0, 0.0, 0.0]
    noise_bias: [0.0, 0.0, 0.0]
    noise_seed: 0
    # the road shown ahead of the wheel on road_lookahead [s] (0 = off), and its noise [m]
    lookahead_time: 0.0
    lookahead_noise_std: 0.0
    lookahead_noise_seed: 0
    # the plant's own bag (rosbag2, mcap) of what it publishes and takes: '' = off; the main
    # job sets it while it runs its episodes
    record_bag: ''
    record_topics: [road_profile, state, actuator_force, episode_status, episode_settings,
                    actuator_applied, sensors, state_estimate, road_lookahead]

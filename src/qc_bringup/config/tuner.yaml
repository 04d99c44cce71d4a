# Parameters of the tuner (qc_tuner tuner): the paper's Table 2 protocol on its pot-hole. The
# launch file adds `workers` (its set's namespace) and `output`. lower_bounds / upper_bounds are
# left unset: the search space's own (Table 2 for gains with itse, scaled with the car for
# ride), and so is skyhook_bounds (100 N s/m .. min(100 sqrt(k1 M1), M1 / dt)), and so are
# state_convention and seed_designs: absolute and none (the paper), or for a ride tuning of
# gains deflection and skyhook, comfort_lqr (its fitted baselines, which it must not lose to).
/**/tuner:
  ros__parameters:
    sampler: pso                # pso, cmaes or random (docs/tuning.md, Samplers)
    population: 20
    iterations: 50
    runs: 1
    variant: gbest_iwm
    c1: -1.0                    # negative: the variant's (2, constriction 2.05)
    c2: -1.0
    iwm_average: false
    velocity_clamp: 0.2
    boundary: clip
    seed: 1
    search_space: gains
    refine_iterations: 0        # a second swarm around the best; 0: none
    validation_seeds: [9001, 9002, 9003, 9004]   # roads the tuning never saw ([] : none)
    road.profile: pothole
    road.amplitude: 0.1
    road.start_time: 0.5
    road.length: 0.5
    road.frequency: 1.0
    road.iso_class: C
    road.speed: 20.0
    road.seed: 1
    road.spatial_frequency_min: 0.011
    road.spatial_frequency_max: 2.83
    road.file: ''
    vehicle: table1
    sprung_mass: -1.0
    unsprung_mass: -1.0
    suspension_stiffness: -1.0
    tire_stiffness: -1.0
    suspension_damping: -1.0
    tire_damping: -1.0
    dt: 0.004
    duration: 3.0
    itse_signal: z1-zr
    divergence_limit: 10.0
    # the realistic car (the plant's and controller's parameters of the same names)
    plant.force_limit: 0.0
    plant.actuator_time_constant: 0.0
    plant.tire_lift_off: false
    plant.actuator: active              # or semi_active: a controllable damper in place of b1
    plant.damping_range: [300.0, 4000.0]
    plant.noise_std: [0.0, 0.0, 0.0]
    plant.noise_bias: [0.0, 0.0, 0.0]
    plant.noise_seed: 0
    controller.state_source: state
    controller.process_noise: 0.0010106474906715504
    controller.sensor_noise: [0.05, 0.05, 0.0005]
    controller.road_corner_frequency: 1.3823007675795087
    backend: middleware
    offline_first: false        # search on the offline model first, confirm over DDS
    connect_timeout: 30.0
    answer_timeout: 5.0
    episode_timeout: 60.0
    output: tuning_result.yaml
    checkpoint: ''
    resume: false
    record_best: true
    best_episode_bag: ''
    validation_bag: ''

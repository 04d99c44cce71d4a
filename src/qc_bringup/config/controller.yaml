# Parameters of the controller node (qc_controller controller), in any namespace (see road.yaml).
/**/controller:
  ros__parameters:
    gains: [0.0, 0.0, 0.0, 0.0]
    state_convention: absolute
    vehicle: table1
    lqr_q_diag: [0.0, 0.0, 0.0, 0.0]
    lqr_r: 0.0

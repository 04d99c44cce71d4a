# Parameters of the road node (qc_road road), in any namespace. The defaults the main job and
# `ros2 launch qc_bringup sil.launch.py` both start with; `ros2 param describe road <name>` says
# what each means and allows.
/**/road:
  ros__parameters:
    profile: pothole
    amplitude: 0.1
    start_time: 0.5
    length: 0.5
    frequency: 1.0
    iso_class: C
    speed: 20.0
    seed: 1
    spatial_frequency_min: 0.011
    spatial_frequency_max: 2.83
    file: ''

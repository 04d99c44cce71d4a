#!/usr/bin/env bash
# The main job: set up if needed, then run the paper's three roads open and closed loop through
# road, plant and controller as separate ROS 2 processes. Arguments go to `ros2 run qc_bringup sil`.
set -euo pipefail
cd "$(dirname "$0")"
source tools/workspace_env.sh
export ROS_LOG_DIR=${ROS_LOG_DIR:-$PWD/log/ros}
exec ros2 run qc_bringup sil "$@"

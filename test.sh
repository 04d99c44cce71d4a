#!/usr/bin/env bash
# The tests: set up if needed, then pytest (unit tests and real node processes over DDS).
# Arguments go to pytest.
set -euo pipefail
cd "$(dirname "$0")"
export ROS_AUTOMATIC_DISCOVERY_RANGE=${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}
./setup.sh >&2
set +u
[[ -f /opt/ros/jazzy/setup.bash ]] && source /opt/ros/jazzy/setup.bash
source .venv/bin/activate
source install/setup.bash
set -u
export ROS_LOG_DIR=${ROS_LOG_DIR:-$(mktemp -d)/ros_log}
exec python -m pytest "$@"

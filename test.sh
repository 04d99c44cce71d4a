#!/usr/bin/env bash
# The tests: set up if needed, then pytest (unit tests and real node processes over DDS).
# Arguments go to pytest.
set -euo pipefail
cd "$(dirname "$0")"
source tools/workspace_env.sh
export ROS_LOG_DIR=${ROS_LOG_DIR:-$(mktemp -d)/ros_log}
exec python -m pytest "$@"

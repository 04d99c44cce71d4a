# Sourced by run.sh and test.sh: set up the workspace if needed, then enter its environment
# (ROS 2 from apt where there is one, the venv, the colcon install), discovery on this host.
export ROS_AUTOMATIC_DISCOVERY_RANGE=${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}
./setup.sh >&2
set +u
[[ -f /opt/ros/jazzy/setup.bash ]] && source /opt/ros/jazzy/setup.bash
source .venv/bin/activate
source install/setup.bash
set -u

#!/usr/bin/env bash
# One-command set-up of the quarter-car SIL workspace (idempotent, quick the second time).
#
# - On a machine with ROS 2 Jazzy from apt (/opt/ros/jazzy): a venv at .venv that sees the system
#   packages (rclpy, ros2cli, launch, rosbag2) plus what requirements.txt lists besides ROS 2
#   itself (colcon too, so the node scripts run with the venv's Python), then `colcon build`
#   against /opt/ros/jazzy.
# - Anywhere else: a venv at .venv with ROS 2 Jazzy from PyPI wheels, a `ros2` command for the verbs
#   this project documents (installed only where no real `ros2` exists), then `colcon build`.
#
# Afterwards: `source .venv/bin/activate && source install/setup.bash` gives a shell where every
# README command works.
set -euo pipefail
cd "$(dirname "$0")"
root=$(pwd)
mkdir -p build
export ROS_AUTOMATIC_DISCOVERY_RANGE=${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}

ros_apt=/opt/ros/jazzy/setup.bash
python=${PYTHON:-python3}
if ! "$python" -c 'import sys; sys.exit(sys.version_info < (3, 10))' 2>/dev/null; then
  echo "setup.sh: need Python >= 3.10 (found: $("$python" --version 2>&1))" >&2
  exit 1
fi

if [[ -f $ros_apt ]]; then
  mode=apt
else
  mode=pip
fi

want="$mode $(cat requirements.txt tools/ros2cli/pyproject.toml setup.sh | sha256sum | cut -c1-16)"
have=$(cat .setup-stamp 2>/dev/null || true)

if ! "$python" -c 'import ensurepip, venv' 2>/dev/null; then
  echo "setup.sh: $python has no venv module; install it first (Debian/Ubuntu:" \
       "sudo apt-get install python3-venv)" >&2
  exit 1
fi

if [[ $want != "$have" || ! -x .venv/bin/python ]]; then
  echo "setup.sh: preparing .venv ($mode)"
  # a venv made for the other kind of machine is made anew
  clear=()
  [[ ${have%% *} != "$mode" ]] && clear=(--clear)
  if [[ $mode == apt ]]; then
    # rclpy, ros2cli, launch and rosbag2 come from the system. numpy stays below 2: the apt
    # message packages' C extensions are built against numpy 1.
    "$python" -m venv "${clear[@]}" --system-site-packages .venv
    .venv/bin/python -m pip install -q --upgrade pip
    grep -v '^ros-jazzy-' requirements.txt > build/.requirements-apt.txt
    .venv/bin/python -m pip install -q -r build/.requirements-apt.txt 'numpy<2'
  else
    "$python" -m venv "${clear[@]}" .venv
    .venv/bin/python -m pip install -q --upgrade pip
    .venv/bin/python -m pip install -q -r requirements.txt
    # The venv is an ament prefix (share/ament_index): without it on AMENT_PREFIX_PATH the message
    # packages are not found by tools that look them up through the index.
    if ! grep -q 'quarter-car SIL' .venv/bin/activate; then
      cat >> .venv/bin/activate <<'ACT'
# quarter-car SIL: the venv is an ament prefix; discovery stays on this host unless asked otherwise
case ":${AMENT_PREFIX_PATH:-}:" in
  *":$VIRTUAL_ENV:"*) ;;
  *) export AMENT_PREFIX_PATH="$VIRTUAL_ENV${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}" ;;
esac
export ROS_AUTOMATIC_DISCOVERY_RANGE=${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}
ACT
    fi
    # Our `ros2` stands in for ros2cli only where no real one exists: not the ros2cli a user
    # installed into the venv (it owns .venv/bin/ros2), nor another `ros2` on PATH. Editable as
    # a path in a .pth (compat), not setuptools' import finder: that finder made every Python
    # start in the venv (each node's) import pathlib first.
    if ! .venv/bin/python tools/ros2cli/has_real_ros2cli.py \
        && { ! command -v ros2 >/dev/null 2>&1 \
             || [[ $(command -v ros2) == "$root/.venv/bin/ros2" ]]; }; then
      .venv/bin/python -m pip install -q -e tools/ros2cli \
        --config-settings editable_mode=compat >build/.pip-ros2cli.log 2>&1 \
        || { cat build/.pip-ros2cli.log >&2; exit 1; }
    fi
  fi
  echo "$want" > .setup-stamp
fi

# The Foxglove protocol client the live view's tests and bench use (npm's @foxglove/ws-protocol),
# installed from its lock file when that changed. Only the tests and the bench need it, so
# without Node.js >= 18 and npm the set-up goes on and says so.
client=tools/foxglove_client
npm_want=$(sha256sum "$client/package-lock.json" | cut -c1-16)
if [[ ! -d $client/node_modules || $(cat build/.npm-stamp 2>/dev/null || true) != "$npm_want" ]]; then
  node_major=$(node -p 'process.versions.node.split(".")[0]' 2>/dev/null || echo 0)
  if ! command -v npm >/dev/null 2>&1 || (( node_major < 18 )); then
    echo "setup.sh: warning: no Node.js >= 18 with npm, so no $client (the live view's tests" \
         "and bench need it; Debian/Ubuntu: sudo apt-get install nodejs npm)" >&2
  else
    echo "setup.sh: npm ci in $client"
    npm ci --prefix "$client" --no-audit --no-fund --loglevel=error >build/.npm-ci.log 2>&1 \
      || { cat build/.npm-ci.log >&2; exit 1; }
    echo "$npm_want" > build/.npm-stamp
  fi
fi

# colcon build: with --symlink-install, source edits need no rebuild; only new packages,
# entry points or data files do, so skip it when none of those changed.
build_want="$mode $(cat src/*/setup.py src/*/setup.cfg src/*/package.xml | sha256sum | cut -c1-16)"
if [[ ! -f install/setup.bash || $(cat build/.qc-build-stamp 2>/dev/null || true) != "$build_want" ]]; then
  echo "setup.sh: colcon build"
  (
    if [[ $mode == apt ]]; then
      set +u; source "$ros_apt"; set -u
    fi
    source .venv/bin/activate
    # colcon keeps the setuptools deprecation chatter in log/; the console gets start/finish lines.
    colcon build --symlink-install --event-handlers console_direct- console_start_end+ \
      >/dev/null 2>build/.colcon-stderr || { cat build/.colcon-stderr >&2; exit 1; }
    test -f install/setup.bash
  )
  echo "$build_want" > build/.qc-build-stamp
fi
echo "setup.sh: ready. In a new shell: source .venv/bin/activate && source install/setup.bash"

# Environment for every millbot process (sourced by the Makefile, tests and scripts).
# The PyPI ROS 2 wheels do not set AMENT_PREFIX_PATH; DDS discovery stays on loopback.
MILLBOT_ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
export MILLBOT_ROOT
if [ -f "$MILLBOT_ROOT/ros2_ws/install/setup.bash" ]; then
  # shellcheck disable=SC1091
  COLCON_TRACE= AMENT_TRACE_SETUP_FILES= source "$MILLBOT_ROOT/ros2_ws/install/setup.bash"
fi
export AMENT_PREFIX_PATH="${AMENT_PREFIX_PATH:+$AMENT_PREFIX_PATH:}$MILLBOT_ROOT/.venv"
export PATH="$MILLBOT_ROOT/ros2_ws/install/millbot_bringup/lib/millbot_bringup:$MILLBOT_ROOT/.venv/bin:$PATH"
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
export RMW_IMPLEMENTATION="${RMW_IMPLEMENTATION:-rmw_fastrtps_cpp}"
export MPLBACKEND=Agg

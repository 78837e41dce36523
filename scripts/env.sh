# Source me (bash): puts the venv, ROS 2 and the built workspace on this shell.
#   source scripts/env.sh
_sanm_root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
if [ "${SANM_ROS:-wheels}" = system ]; then
  source /opt/ros/jazzy/setup.bash
else
  export AMENT_PREFIX_PATH="$_sanm_root/.venv${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}"
  export CMAKE_PREFIX_PATH="$_sanm_root/.venv${CMAKE_PREFIX_PATH:+:$CMAKE_PREFIX_PATH}"
fi
source "$_sanm_root/.venv/bin/activate"
source "$_sanm_root/ros2_ws/install/setup.bash"
export SANM_ROOT="$_sanm_root"
# DDS discovery stays on this host unless you set it (SUBNET: the LAN; docs/deployment.md)
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
unset _sanm_root

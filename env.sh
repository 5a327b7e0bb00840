# Source this file (bash) to get the ROS 2 Jazzy underlay (the virtual environment) and the
# workspace overlay (ros_ws/install):   source env.sh
_tf_top="$(cd "$(dirname "${BASH_SOURCE[0]:-$0}")" && pwd)"
_tf_venv="$_tf_top/ros_ws/venv"
if [ ! -f "$_tf_top/ros_ws/install/setup.bash" ]; then
  echo "env.sh: workspace not built; run 'make bootstrap' first" >&2
  return 1 2>/dev/null || exit 1
fi
if [ -f /opt/ros/jazzy/setup.bash ] && [ "${USE_SYSTEM_ROS:-0}" = 1 ]; then
  case $- in *u*) set +u; source /opt/ros/jazzy/setup.bash; set -u ;; *) source /opt/ros/jazzy/setup.bash ;; esac
fi
export VIRTUAL_ENV="$_tf_venv"
case ":$PATH:" in *":$_tf_venv/bin:"*) ;; *) export PATH="$_tf_venv/bin:$PATH" ;; esac
# The venv has the layout of a ROS prefix: it is the underlay. It must be on AMENT_PREFIX_PATH
# before the overlay is sourced, otherwise the overlay's packages are not found.
case ":${AMENT_PREFIX_PATH:-}:" in *":$_tf_venv:"*) ;; *) export AMENT_PREFIX_PATH="$_tf_venv${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}" ;; esac
# the generated setup scripts read unset variables: relax `set -u` while sourcing them
case $- in *u*) _tf_nounset=1; set +u ;; *) _tf_nounset=0 ;; esac
# shellcheck disable=SC1091
source "$_tf_top/ros_ws/install/setup.bash"
[ "$_tf_nounset" = 1 ] && set -u
export RMW_IMPLEMENTATION="${RMW_IMPLEMENTATION:-rmw_fastrtps_cpp}"
# Discovery scope: stay on this host unless the user opts in (see docs/networking.md).
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-42}"
export MUJOCO_GL="${MUJOCO_GL:-egl}"
export TENDON_FINGER_ROOT="$_tf_top"
unset _tf_top _tf_venv _tf_nounset

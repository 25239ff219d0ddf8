# shellcheck shell=bash
# Source this file (". tools/env.sh") for a shell with the robur workspace:
# the venv, the ROS 2 Jazzy wheels, the colcon install space, and DDS kept on
# this machine. The Makefile, the entry points and the tests use it too.

ROBUR_ROOT="$(cd "$(dirname "${BASH_SOURCE[0]:-$0}")/.." && pwd)"
export ROBUR_ROOT
export ROBUR_VENV="${ROBUR_VENV:-$ROBUR_ROOT/.venv}"
export VIRTUAL_ENV="$ROBUR_VENV"
case ":$PATH:" in *":$ROBUR_VENV/bin:"*) ;; *) export PATH="$ROBUR_VENV/bin:$PATH" ;; esac

# The wheels' bootstrapper re-executes every Python start to set
# LD_LIBRARY_PATH; setting it here once (and its guard) halves start-up time.
_robur_site="$ROBUR_VENV/lib/python3.11/site-packages"
_robur_ld="$ROBUR_VENV/lib"
for _robur_d in "$_robur_site"/ros_*.libs; do
  [ -d "$_robur_d" ] && _robur_ld="$_robur_ld:$_robur_d"
done
case ":${LD_LIBRARY_PATH:-}:" in
  *":$ROBUR_VENV/lib:"*) ;;
  *) export LD_LIBRARY_PATH="$_robur_ld${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}" ;;
esac
export _ROS_WHEELS_BOOTSTRAP_COMPLETE=1
unset _robur_site _robur_ld _robur_d

# The venv is the underlay: ament index look-ups and colcon need its prefix.
case ":${AMENT_PREFIX_PATH:-}:" in
  *":$ROBUR_VENV:"*) ;;
  *) export AMENT_PREFIX_PATH="$ROBUR_VENV${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}" ;;
esac
case ":${CMAKE_PREFIX_PATH:-}:" in
  *":$ROBUR_VENV:"*) ;;
  *) export CMAKE_PREFIX_PATH="$ROBUR_VENV${CMAKE_PREFIX_PATH:+:$CMAKE_PREFIX_PATH}" ;;
esac

# The overlay: the packages built by colcon, once they are built.
if [ -f "$ROBUR_ROOT/install/local_setup.bash" ] && [ -n "${BASH_VERSION:-}" ]; then
  # shellcheck disable=SC1091
  COLCON_CURRENT_PREFIX="$ROBUR_ROOT/install" . "$ROBUR_ROOT/install/local_setup.bash"
fi

export RMW_IMPLEMENTATION="${RMW_IMPLEMENTATION:-rmw_fastrtps_cpp}"
# No DDS traffic leaves this machine (ROS_LOCALHOST_ONLY is deprecated in Jazzy).
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
export ROS_DISTRO=jazzy

# Source this file (bash) after scripts/setup.sh: every node then starts the way `ros2 run` starts
# it, from ros2_ws/install/<pkg>/lib/<pkg>/<executable>, and every console script of the workspace
# (benchmarks, trial commands) is on PATH. DDS stays on loopback unless you override it.
_df_root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
export DF_ROOT="$_df_root"
export VIRTUAL_ENV="$_df_root/.venv"
export PATH="$VIRTUAL_ENV/bin:$PATH"
# The pip wheels are an ordinary ROS prefix inside the venv, without a setup.bash of their own.
export AMENT_PREFIX_PATH="$VIRTUAL_ENV${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}"
if [ -f "$_df_root/ros2_ws/install/setup.bash" ]; then
  # shellcheck disable=SC1091
  source "$_df_root/ros2_ws/install/setup.bash"
  for _df_pkg in "$_df_root"/ros2_ws/install/*/lib/*/; do
    case ":$PATH:" in *":${_df_pkg%/}:"*) ;; *) PATH="${_df_pkg%/}:$PATH" ;; esac
  done
  export PATH
  unset _df_pkg
else
  echo "scripts/env.sh: ros2_ws/install is missing; run scripts/setup.sh (or make test) first" >&2
fi
# Loopback-only DDS (the stack's default; a real Go2 set-up overrides these, docs/hardware.md).
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-42}"
export RMW_IMPLEMENTATION="${RMW_IMPLEMENTATION:-rmw_fastrtps_cpp}"
export FASTRTPS_DEFAULT_PROFILES_FILE="${FASTRTPS_DEFAULT_PROFILES_FILE:-$_df_root/config/fastdds_lo.xml}"
export CYCLONEDDS_URI="${CYCLONEDDS_URI:-file://$_df_root/config/cyclonedds_lo.xml}"
export PYTHONUNBUFFERED=1
unset _df_root

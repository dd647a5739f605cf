# Source this file to get the auv-fleet environment in a shell:
#   source tools/env.sh
# It picks the same ROS 2 as tools/bootstrap.sh (AUV_FLEET_ROS=auto|venv|system),
# activates .venv and sources install/setup.bash once the workspace is built.
_auv_root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
_auv_mode="${AUV_FLEET_ROS:-auto}"
_auv_sys="${ROS_DISTRO_SETUP:-/opt/ros/jazzy/setup.bash}"
if [ "$_auv_mode" = auto ]; then
  if [ -f "$_auv_sys" ]; then _auv_mode=system; else _auv_mode=venv; fi
fi
if [ "$_auv_mode" = system ]; then
  # shellcheck disable=SC1090
  source "$_auv_sys"
fi
export VIRTUAL_ENV="$_auv_root/.venv"
export PATH="$VIRTUAL_ENV/bin:$PATH"
if [ "$_auv_mode" = venv ]; then
  # The venv is itself an ament prefix (the wheels install share/ament_index there).
  export AMENT_PREFIX_PATH="$VIRTUAL_ENV${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}"
fi
if [ -z "${AUV_FLEET_ENV_NO_WS:-}" ] && [ -f "$_auv_root/install/setup.bash" ]; then
  # colcon's setup.bash reads unset variables; relax nounset while sourcing it.
  case $- in *u*) _auv_u=1; set +u ;; *) _auv_u= ;; esac
  # shellcheck disable=SC1091
  source "$_auv_root/install/setup.bash"
  [ -n "$_auv_u" ] && set -u
fi
# Our executables (what `ros2 run <pkg> <exe>` resolves) also on PATH, for machines without the ros2 CLI.
for _auv_lib in "$_auv_root"/install/*/lib/*/; do
  case "$_auv_lib" in *"/lib/python"*) continue ;; esac
  [ -d "$_auv_lib" ] && PATH="${_auv_lib%/}:$PATH"
done
export PATH
# Keep Fast DDS discovery on this host unless the user asks otherwise (Jazzy: ROS_AUTOMATIC_DISCOVERY_RANGE).
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
unset _auv_root _auv_mode _auv_sys _auv_u _auv_lib

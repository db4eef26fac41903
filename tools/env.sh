#!/usr/bin/env bash
# The where_pkg environment: source it (". tools/env.sh"), or run one command in it
# ("tools/env.sh where_fuse --help"). Needs tools/setup.sh (make setup) to have run.
_where_root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
if [ ! -f "$_where_root/.ws/devel/setup.bash" ]; then
  echo "where_pkg: no workspace in $_where_root/.ws; run 'make setup' first" >&2
  return 1 2>/dev/null || exit 1
fi
# ROS setup files read their own arguments: source them with none.
_where_args=("$@")
set --
if [ -f /opt/ros/noetic/setup.bash ]; then
  # shellcheck disable=SC1091
  source /opt/ros/noetic/setup.bash
fi
# shellcheck disable=SC1091
source "$_where_root/.ws/devel/setup.bash"
# Debian's ROS 1 is built for /usr/bin/python3; put it before any other python3.
export PATH="/usr/bin:$_where_root/scripts:$PATH"
unset _where_root
if [ "${BASH_SOURCE[0]}" = "$0" ] && [ ${#_where_args[@]} -gt 0 ]; then
  exec "${_where_args[@]}"
fi
set -- "${_where_args[@]}"
unset _where_args

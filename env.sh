# Source me: `source env.sh` (bash or zsh) puts the workspace's ROS 2 Jazzy runtime,
# the built slung_* packages and their executables on this shell's paths.
# setup.sh creates everything this file points at; it changes nothing by itself.

if [ -n "${BASH_SOURCE:-}" ]; then
  _slung_root="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
elif [ -n "${ZSH_VERSION:-}" ]; then
  # shellcheck disable=SC2296
  _slung_root="$(cd "$(dirname "${(%):-%x}")" && pwd)"
else
  _slung_root="$(pwd)"
fi

_slung_venv="$_slung_root/.venv"
if [ ! -x "$_slung_venv/bin/python" ]; then
  echo "env.sh: $_slung_venv is missing; run ./setup.sh first" >&2
  unset _slung_root _slung_venv
  return 1 2>/dev/null || exit 1
fi

export SLUNG_LAB_ROOT="$_slung_root"
export VIRTUAL_ENV="$_slung_venv"
case ":$PATH:" in *":$_slung_venv/bin:"*) ;; *) export PATH="$_slung_venv/bin:$PATH" ;; esac

# The ROS wheels keep their shared libraries in site-packages/ros_*.libs. Their
# bootstrapper re-executes Python to set this; setting it here once avoids the re-exec.
_slung_site="$_slung_venv/lib/python3.11/site-packages"
_slung_ld="$_slung_venv/lib"
for _d in "$_slung_site"/ros_*.libs; do
  [ -d "$_d" ] && _slung_ld="$_slung_ld:$_d"
done
export LD_LIBRARY_PATH="$_slung_ld${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}"
export _ROS_WHEELS_BOOTSTRAP_COMPLETE=1

# The ROS prefix is the venv root.
case ":${AMENT_PREFIX_PATH:-}:" in *":$_slung_venv:"*) ;; *) export AMENT_PREFIX_PATH="$_slung_venv${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}" ;; esac
case ":${CMAKE_PREFIX_PATH:-}:" in *":$_slung_venv:"*) ;; *) export CMAKE_PREFIX_PATH="$_slung_venv${CMAKE_PREFIX_PATH:+:$CMAKE_PREFIX_PATH}" ;; esac
export RMW_IMPLEMENTATION="${RMW_IMPLEMENTATION:-rmw_fastrtps_cpp}"

# The colcon workspace overlay (interfaces, slung_sim, slung_vision).
_slung_install="$_slung_root/ros_ws/install"
if [ -f "$_slung_install/local_setup.sh" ]; then
  COLCON_CURRENT_PREFIX="$_slung_install"
  . "$_slung_install/local_setup.sh"
  unset COLCON_CURRENT_PREFIX
  # Offline tools (slung-cases, slung-track, ...) on PATH; nodes are run with `ros2 run`.
  for _pkg in slung_sim slung_vision; do
    _d="$_slung_install/$_pkg/lib/$_pkg"
    case ":$PATH:" in *":$_d:"*) ;; *) [ -d "$_d" ] && export PATH="$PATH:$_d" ;; esac
  done
fi
# A minimal `ros2 run` for this workspace, appended last so a real ROS 2 install wins.
case ":$PATH:" in *":$_slung_root/tools/bin:"*) ;; *) export PATH="$PATH:$_slung_root/tools/bin" ;; esac

unset _slung_root _slung_venv _slung_site _slung_ld _slung_install _d _pkg

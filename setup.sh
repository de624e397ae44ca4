#!/usr/bin/env bash
# Set up the slung-load tunnel lab from nothing, then run the main job.
#
#   ./setup.sh            set up (or check) everything, then run the closed-loop main job
#   ./setup.sh --no-run   set up only
#
# Steps, each skipped when already done, so a second run is quick and changes nothing:
#   1. check the system tools (Python 3.11 with venv, cmake, a C and C++ compiler, make);
#   2. create .venv/ inside the repository and install the pinned requirements.txt;
#   3. repair the ROS wheels' exported CMake files, which name /opt/python/cp311-cp311
#      include dirs that do not exist here (only files inside .venv/ are touched);
#   4. colcon build the workspace in ros_ws/ (interfaces, slung_sim, slung_vision);
#   5. run the main job: simulator, wall_aero and monitor in closed loop on Case 4.
# Afterwards `source env.sh` gives a shell with everything on its paths.
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
VENV="$ROOT/.venv"
RUN_MAIN_JOB=1
for arg in "$@"; do
  case "$arg" in
    --no-run) RUN_MAIN_JOB=0 ;;
    -h|--help) sed -n '2,16p' "$0"; exit 0 ;;
    *) echo "setup.sh: unknown option '$arg' (try --help)" >&2; exit 2 ;;
  esac
done

say() { printf '[setup] %s\n' "$*"; }

# --- 1. system tools -------------------------------------------------------------
PYTHON="${SLUNG_PYTHON:-python3.11}"
missing=()
command -v "$PYTHON" >/dev/null 2>&1 || missing+=("python3.11 (apt-get install python3.11 python3.11-venv python3.11-dev)")
if command -v "$PYTHON" >/dev/null 2>&1; then
  "$PYTHON" -c 'import sys; assert sys.version_info[:2] == (3, 11)' 2>/dev/null \
    || missing+=("Python 3.11 exactly: '$PYTHON' is $("$PYTHON" -V 2>&1); the ROS 2 Jazzy wheels are cp311 (set SLUNG_PYTHON=/path/to/python3.11)")
  "$PYTHON" -c 'import venv, ensurepip' 2>/dev/null || missing+=("the venv module (apt-get install python3.11-venv)")
  [ -f "$("$PYTHON" -c 'import sysconfig; print(sysconfig.get_paths()["include"])')/Python.h" ] \
    || missing+=("the Python 3.11 headers (apt-get install python3.11-dev)")
fi
command -v cmake >/dev/null 2>&1 || missing+=("cmake >= 3.22 (apt-get install cmake)")
command -v cc >/dev/null 2>&1 || command -v gcc >/dev/null 2>&1 || missing+=("a C compiler (apt-get install build-essential)")
command -v c++ >/dev/null 2>&1 || command -v g++ >/dev/null 2>&1 || missing+=("a C++ compiler (apt-get install build-essential)")
command -v make >/dev/null 2>&1 || missing+=("make (apt-get install build-essential)")
if [ "${#missing[@]}" -gt 0 ]; then
  echo "setup.sh: missing system tools:" >&2
  for m in "${missing[@]}"; do echo "  - $m" >&2; done
  exit 1
fi

# --- 2. virtual environment with pinned requirements -------------------------------
REQ_STAMP="$VENV/.slung-requirements.sha256"
req_hash="$(sha256sum "$ROOT/requirements.txt" | cut -d' ' -f1)"
if [ ! -x "$VENV/bin/python" ]; then
  say "creating $VENV"
  "$PYTHON" -m venv "$VENV"
fi
if [ ! -f "$REQ_STAMP" ] || [ "$(cat "$REQ_STAMP")" != "$req_hash" ]; then
  say "installing pinned requirements (ROS 2 Jazzy wheels, numpy, scipy, OpenCV, rosbags, ...)"
  pip_log="$VENV/pip-install.log"
  if ! "$VENV/bin/python" -m pip install --disable-pip-version-check -q \
      -r "$ROOT/requirements.txt" > "$pip_log" 2>&1; then
    echo "setup.sh: installing requirements.txt into .venv failed; pip said:" >&2
    grep -v "^WARNING: Location .* is ignored" "$pip_log" | tail -20 >&2
    exit 1
  fi
  rm -f "$VENV/.slung-cmake-repaired"
  echo "$req_hash" > "$REQ_STAMP"
else
  say "requirements up to date"
fi

# --- 3. repair the wheels' CMake exports ----------------------------------------------
# Text files only (-I): the wheels' shared libraries embed the same string and must not
# be edited.
CMAKE_STAMP="$VENV/.slung-cmake-repaired"
if [ ! -f "$CMAKE_STAMP" ]; then
  py_include="$("$VENV/bin/python" -c 'import sysconfig; print(sysconfig.get_paths()["include"])')"
  mapfile -d '' broken < <(grep -rlIZ '/opt/python/cp311-cp311' \
    "$VENV/share" "$VENV/lib/cmake" 2>/dev/null || true)
  if [ "${#broken[@]}" -gt 0 ]; then
    say "repairing ${#broken[@]} CMake/ament index files that name /opt/python/cp311-cp311"
    sed -i -e "s#/opt/python/cp311-cp311/include/python3.11#$py_include#g" \
           -e "s#/opt/python/cp311-cp311#$VENV#g" "${broken[@]}"
  fi
  touch "$CMAKE_STAMP"
fi

# --- 4. colcon build ---------------------------------------------------------------
# colcon's generated setup scripts read unset variables, so relax -u while sourcing.
load_env() { set +u; source "$ROOT/env.sh"; set -u; }
load_env
BUILD_STAMP="$ROOT/ros_ws/install/.slung-build.sha256"
# What a build depends on: package manifests, build files, messages and configs.
# Python sources are symlinked (--symlink-install), so editing them needs no rebuild.
build_hash="$(cd "$ROOT/ros_ws/src" && find . -type f \( -name package.xml -o -name setup.py \
  -o -name setup.cfg -o -name CMakeLists.txt -o -name '*.msg' -o -path '*/config/*' \
  -o -path '*/resource/*' \) -print0 | sort -z | xargs -0 sha256sum | sha256sum | cut -d' ' -f1)"
build_hash="$build_hash-$req_hash"
if [ ! -f "$BUILD_STAMP" ] || [ "$(cat "$BUILD_STAMP")" != "$build_hash" ]; then
  say "colcon build (ros_ws)"
  (cd "$ROOT/ros_ws" && colcon --log-base log build --symlink-install \
      --event-handlers console_cohesion- status- \
      --cmake-args -DPython3_EXECUTABLE="$VENV/bin/python" -DBUILD_TESTING=OFF \
      > "$ROOT/ros_ws/build.log" 2>&1) \
    || { echo "setup.sh: colcon build failed; the log is ros_ws/build.log:" >&2; tail -40 "$ROOT/ros_ws/build.log" >&2; exit 1; }
  load_env
  echo "$build_hash" > "$BUILD_STAMP"
else
  say "workspace build up to date"
fi
say "ready: 'source env.sh' for a shell with the workspace on its paths"

# --- 5. the main job -------------------------------------------------------------------
if [ "$RUN_MAIN_JOB" = 1 ]; then
  say "main job: Case 4 (walls + out-of-phase force) in closed loop: simulator, wall_aero, monitor"
  exec ros2 run slung_sim slung-closed-loop
fi

#!/usr/bin/env bash
# Builds the ROS 2 interface package msg_defs/ballistic_sim_msgs with colcon and installs it into the
# .venv's own prefix, so that `.venv/bin/python -c "from ballistic_sim_msgs.msg import Burst"` works
# with nothing sourced, next to the PyPI ROS 2 Jazzy wheels it is built against.
#
#   scripts/build_msgs.sh [VENV]        (VENV defaults to .venv; `make msgs` runs it)
#
# The package itself is an ordinary ament_cmake package that a Jazzy workspace builds unchanged; the
# fixes below are for the PyPI wheels only, and are passed to CMake from here, not written into it:
# - the wheels' exported CMake targets name include folders of the manylinux image they were built
#   in (/opt/python/cp312-cp312/...), and CMake refuses imported targets whose include folders do
#   not exist. A CMake hook (CMAKE_PROJECT_INCLUDE) drops such folders from the imported targets
#   before generation: the real Python and NumPy headers come from this venv's interpreter, which
#   rosidl_generator_py finds itself. (This needs no root and writes nothing outside the venv.)
# - CMake 4 (e.g. from PyPI's cmake) refuses any cmake_minimum_required() below 3.5 unless
#   CMAKE_POLICY_VERSION_MINIMUM is set; it is set when cmake is 4 or newer. (CMake 4.5.1 built this
#   package without it; the guard is for other wheel versions whose config files ask for less.)
# - the CMake packages that the wheels use but do not declare (ament_package, ament_cmake_ros, ...)
#   are pinned in requirements.txt.
# Running it again rebuilds incrementally in VENV/.build_msgs; `make` runs it only when msg_defs/,
# this script or the venv's installed requirements change (stamp VENV/.msgs-built).
set -euo pipefail

ROOT=$(cd "$(dirname "$0")/.." && pwd)
VENV=$(cd "$ROOT" && cd "${1:-.venv}" 2>/dev/null && pwd) || {
  echo "error: venv '${1:-.venv}' not found; run make .venv first" >&2; exit 1; }
PY=$VENV/bin/python
BUILD=$VENV/.build_msgs
PKG=ballistic_sim_msgs

for tool in "$PY" "$VENV/bin/colcon"; do
  [ -x "$tool" ] || { echo "error: $tool missing; install requirements.txt into $VENV" >&2; exit 1; }
done
# A C/C++ tool chain and CMake come from the system (Debian: apt-get install cmake g++).
for tool in cmake cc c++; do
  command -v "$tool" >/dev/null || {
    echo "error: '$tool' not found on PATH; building $PKG needs cmake and a C/C++ compiler" >&2; exit 1; }
done

mkdir -p "$BUILD"
cat > "$BUILD/prune_missing_includes.cmake" <<'EOF'
# Included at the end of project() (CMAKE_PROJECT_INCLUDE); runs once the top-level CMakeLists.txt
# is processed, i.e. after every find_package(), and before CMake checks the imported targets.
function(_ballistic_sim_prune_missing_includes)
  get_property(_targets DIRECTORY "${CMAKE_SOURCE_DIR}" PROPERTY IMPORTED_TARGETS)
  foreach(_target IN LISTS _targets)
    foreach(_prop INTERFACE_INCLUDE_DIRECTORIES INTERFACE_SYSTEM_INCLUDE_DIRECTORIES)
      get_target_property(_dirs ${_target} ${_prop})
      if(NOT _dirs)
        continue()
      endif()
      set(_kept)
      foreach(_dir IN LISTS _dirs)
        if(_dir MATCHES "^\\$<" OR EXISTS "${_dir}")
          list(APPEND _kept "${_dir}")
        else()
          message(STATUS "build_msgs: ${_target}: dropping missing include folder ${_dir}")
        endif()
      endforeach()
      set_target_properties(${_target} PROPERTIES ${_prop} "${_kept}")
    endforeach()
  endforeach()
endfunction()
cmake_language(DEFER DIRECTORY "${CMAKE_SOURCE_DIR}" CALL _ballistic_sim_prune_missing_includes)
EOF

cmake_args=(
  -DCMAKE_BUILD_TYPE=Release
  -DBUILD_TESTING=OFF                       # the package has no tests; skips the lint set-up
  "-DCMAKE_PROJECT_INCLUDE=$BUILD/prune_missing_includes.cmake"
  "-DPython3_EXECUTABLE=$PY"                # the venv's interpreter, not whatever python3 is first
)
cmake_major=$(cmake --version | sed -n 's/^cmake version \([0-9]*\).*/\1/p')
if [ "${cmake_major:-3}" -ge 4 ]; then
  cmake_args+=(-DCMAKE_POLICY_VERSION_MINIMUM=3.5)
fi

# Only the venv: a sourced ROS install (AMENT_PREFIX_PATH, CMAKE_PREFIX_PATH, PYTHONPATH, ...)
# would otherwise mix its packages into this build. The ament index (where rosidl's CMake code
# finds the type supports) is still searched in the venv: it is the install prefix, which ament
# always searches first. The venv's bin comes first on PATH so that `python3`, `colcon` and the
# rosidl tools are the venv's.
cd "$ROOT"
env -u AMENT_PREFIX_PATH -u COLCON_PREFIX_PATH -u PYTHONPATH -u LD_LIBRARY_PATH \
    -u ROS_DISTRO -u ROS_VERSION -u ROS_PYTHON_VERSION -u _ROS_WHEELS_BOOTSTRAP_COMPLETE \
    CMAKE_PREFIX_PATH="$VENV" PATH="$VENV/bin:$PATH" \
  "$VENV/bin/colcon" --log-base "$BUILD/log" build \
    --base-paths msg_defs --packages-select "$PKG" \
    --build-base "$BUILD/build" --install-base "$VENV" --merge-install \
    --event-handlers desktop_notification- status- terminal_title- \
    --cmake-args "${cmake_args[@]}"

# colcon also writes workspace set-up scripts into the install base; the venv needs none of them
# (nothing is sourced), so they are removed rather than left there to invite sourcing.
# COLCON_IGNORE and .colcon_install_layout stay: they keep later builds consistent.
rm -f "$VENV"/{local_setup,setup}.{bash,sh,zsh,ps1} "$VENV"/_local_setup_util_{sh,ps1}.py

# The point of the exercise: the messages import in a shell with nothing sourced.
env -i HOME="${HOME:-/tmp}" PATH=/usr/bin:/bin "$PY" -c \
  "from ballistic_sim_msgs.msg import Burst, Collision, Deposit, EruptionStatus" || {
  echo "error: $PKG was built but does not import from $PY" >&2; exit 1; }
echo "build_msgs: $PKG installed into $VENV"

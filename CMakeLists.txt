# Build of ollie-mb's compiled part: the Pinocchio -> CasADi bridge
# (ollie_mb._pinocchio_casadi), plus the data directories shipped in the wheel.
#
# Driven by scikit-build-core (see pyproject.toml).  Pinocchio comes from the
# `libpinocchio` wheel (its CMake config lives in site-packages/cmeel.prefix),
# CasADi from the `casadi` wheel (site-packages/casadi/cmake).  Both are located
# by asking the *build* interpreter where they live, not by trusting
# CMAKE_PREFIX_PATH: under build isolation scikit-build-core puts the target
# environment's site-packages first, and a different casadi installed there
# would otherwise win (casadi 3.7.x and 3.8.x share the SONAME libcasadi.so.3.7).
cmake_minimum_required(VERSION 3.30)  # 3.30: policy CMP0167 NEW (no FindBoost)
project(ollie_mb_bridge LANGUAGES CXX)

cmake_policy(SET CMP0167 NEW)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)

if(NOT DEFINED SKBUILD_SABI_COMPONENT)
  set(SKBUILD_SABI_COMPONENT "")
endif()
find_package(Python 3.11 REQUIRED
             COMPONENTS Interpreter Development.Module ${SKBUILD_SABI_COMPONENT})

# --------------------------------------------------------------------------
# Where the build interpreter has casadi and Pinocchio's cmeel prefix.
# --------------------------------------------------------------------------
set(_ollie_locate [=[
import importlib.metadata as md, importlib.util, os, sys
spec = importlib.util.find_spec("casadi")
if spec is None or not spec.submodule_search_locations:
    sys.exit("casadi is not importable by the build interpreter " + sys.executable)
casadi_dir = os.path.realpath(list(spec.submodule_search_locations)[0])
try:
    pin_dist = md.distribution("libpinocchio")
except md.PackageNotFoundError:
    sys.exit("libpinocchio is not installed for the build interpreter " + sys.executable)
pin_prefix = os.path.realpath(str(pin_dist.locate_file("cmeel.prefix")))
prefixes = [pin_prefix]
for p in sys.path:
    c = os.path.realpath(os.path.join(p or ".", "cmeel.prefix"))
    if os.path.isdir(c) and c not in prefixes:
        prefixes.append(c)
print(casadi_dir)
for c in prefixes:
    print(c)
]=])
execute_process(
  COMMAND "${Python_EXECUTABLE}" -c "${_ollie_locate}"
  OUTPUT_VARIABLE _ollie_out
  ERROR_VARIABLE _ollie_err
  RESULT_VARIABLE _ollie_rc
  OUTPUT_STRIP_TRAILING_WHITESPACE)
if(NOT _ollie_rc EQUAL 0)
  message(FATAL_ERROR
    "Could not locate casadi / libpinocchio with ${Python_EXECUTABLE}:\n${_ollie_err}")
endif()
string(REPLACE "\n" ";" _ollie_lines "${_ollie_out}")
list(GET _ollie_lines 0 OLLIE_CASADI_DIR)
list(SUBLIST _ollie_lines 1 -1 _ollie_prefixes)
list(GET _ollie_prefixes 0 OLLIE_CMEEL_PREFIX)
message(STATUS "ollie-mb: casadi from ${OLLIE_CASADI_DIR}")
message(STATUS "ollie-mb: Pinocchio from ${OLLIE_CMEEL_PREFIX}")

# Pinocchio's config pulls Eigen3, urdfdom(_headers), Boost, coal, OpenMP:
# search the build interpreter's cmeel prefixes first.
list(PREPEND CMAKE_PREFIX_PATH ${_ollie_prefixes})

set(casadi_DIR "${OLLIE_CASADI_DIR}/cmake" CACHE PATH "casadi CMake config" FORCE)
set(pinocchio_DIR "${OLLIE_CMEEL_PREFIX}/lib/cmake/pinocchio" CACHE PATH "Pinocchio CMake config" FORCE)
find_package(casadi CONFIG REQUIRED NO_DEFAULT_PATH PATHS "${OLLIE_CASADI_DIR}/cmake")
find_package(pinocchio CONFIG REQUIRED NO_DEFAULT_PATH
             PATHS "${OLLIE_CMEEL_PREFIX}/lib/cmake/pinocchio")
message(STATUS "ollie-mb: casadi ${casadi_VERSION}, Pinocchio ${pinocchio_VERSION}")
if(NOT casadi_VERSION OR NOT pinocchio_VERSION)
  message(FATAL_ERROR "casadi or Pinocchio CMake config did not report a version")
endif()

# --------------------------------------------------------------------------
# The extension (CPython limited API / abi3 when scikit-build-core asks).
# --------------------------------------------------------------------------
set(_ollie_src "${CMAKE_CURRENT_SOURCE_DIR}/ollie_mb/_bridge/pinocchio_casadi.cpp")
if(SKBUILD_SABI_VERSION)
  python_add_library(_pinocchio_casadi MODULE WITH_SOABI USE_SABI ${SKBUILD_SABI_VERSION} ${_ollie_src})
else()
  python_add_library(_pinocchio_casadi MODULE WITH_SOABI ${_ollie_src})
endif()

target_link_libraries(_pinocchio_casadi PRIVATE
  pinocchio::pinocchio_default pinocchio::pinocchio_parsers casadi::casadi)
# urdfdom's parse errors go through console_bridge (cmeel-console-bridge, a
# dependency of cmeel-urdfdom); the bridge captures them for its messages.
find_package(console_bridge CONFIG QUIET)
if(TARGET console_bridge::console_bridge)
  target_link_libraries(_pinocchio_casadi PRIVATE console_bridge::console_bridge)
  target_compile_definitions(_pinocchio_casadi PRIVATE OLLIE_WITH_CONSOLE_BRIDGE)
endif()
target_compile_definitions(_pinocchio_casadi PRIVATE
  OLLIE_BUILT_CASADI_VERSION="${casadi_VERSION}"
  OLLIE_BUILT_PINOCCHIO_VERSION="${pinocchio_VERSION}")
# Template instantiation over casadi::SX dominates the build: -O1 keeps it at
# ~2 min / ~4 GB; the traced graphs, not this code, are what runs hot.
target_compile_options(_pinocchio_casadi PRIVATE -O1 -g0 -Wno-deprecated-declarations)
target_link_options(_pinocchio_casadi PRIVATE "LINKER:--as-needed")
set_target_properties(_pinocchio_casadi PROPERTIES
  CXX_VISIBILITY_PRESET hidden
  # Installed as site-packages/ollie_mb/_pinocchio_casadi*.so: load the very
  # libcasadi / libpinocchio of the casadi and libpinocchio wheels beside it.
  INSTALL_RPATH "$ORIGIN/../casadi;$ORIGIN/../cmeel.prefix/lib"
  INSTALL_RPATH_USE_LINK_PATH OFF)

install(TARGETS _pinocchio_casadi LIBRARY DESTINATION ollie_mb)

# --------------------------------------------------------------------------
# Data shipped inside the package (directories may be empty or absent: an
# empty directory is not tracked by git, hence not in the sdist).
# --------------------------------------------------------------------------
foreach(_pair "xacro|xacro" "urdf|urdf" "experiments/schedules|schedules")
  string(REPLACE "|" ";" _pair "${_pair}")
  list(GET _pair 0 _src)
  list(GET _pair 1 _dst)
  # REALPATH: a symlinked folder is installed as its contents, not as a link.
  get_filename_component(_src "${CMAKE_CURRENT_SOURCE_DIR}/${_src}" REALPATH)
  if(IS_DIRECTORY "${_src}")
    install(DIRECTORY "${_src}/"
            DESTINATION "ollie_mb/_data/${_dst}"
            PATTERN "__pycache__" EXCLUDE
            PATTERN "*.pyc" EXCLUDE
            PATTERN ".*" EXCLUDE)
  else()
    install(DIRECTORY DESTINATION "ollie_mb/_data/${_dst}")
  endif()
endforeach()

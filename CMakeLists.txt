# trc_monitor as colcon builds it: one ament_cmake package at the repository root.
#
# colcon stops descending at the first package.xml, so msg_defs/ (the interface package
# trc_monitor_msgs) is never discovered on its own under this root. This file therefore builds
# msg_defs/ itself, as a separate CMake project (ExternalProject), into the same install prefix:
# the interface package keeps its name, its CMakeLists.txt and the venv build of
# tools/bootstrap.sh. Then it installs the Python package (ament_cmake_python), one wrapper per
# console script of setup.py into lib/trc_monitor/ (setup.py is the one list of executables),
# and the share files (package.xml, config/, launch/). Decision and evidence: docs/ros2-setup.md.
cmake_minimum_required(VERSION 3.16)
project(trc_monitor NONE)

find_package(ament_cmake REQUIRED)
find_package(ament_cmake_python REQUIRED)
find_package(Python3 REQUIRED COMPONENTS Interpreter)

# 1. The interfaces (trc_monitor_msgs) from msg_defs/, built at build time, installed with us.
include(ExternalProject)
set(_msgs_build "${CMAKE_CURRENT_BINARY_DIR}/trc_monitor_msgs")
set(_msgs_args
  "-DCMAKE_INSTALL_PREFIX=${CMAKE_INSTALL_PREFIX}"
  "-DPython3_EXECUTABLE=${Python3_EXECUTABLE}"
  "-DBUILD_TESTING=OFF")
if(CMAKE_PREFIX_PATH)
  string(REPLACE ";" "|" _prefixes "${CMAKE_PREFIX_PATH}")
  list(APPEND _msgs_args "-DCMAKE_PREFIX_PATH=${_prefixes}")
endif()
if(AMENT_CMAKE_SYMLINK_INSTALL)
  list(APPEND _msgs_args "-DAMENT_CMAKE_SYMLINK_INSTALL=${AMENT_CMAKE_SYMLINK_INSTALL}")
endif()
ExternalProject_Add(trc_monitor_msgs
  SOURCE_DIR "${CMAKE_CURRENT_SOURCE_DIR}/msg_defs"
  BINARY_DIR "${_msgs_build}"
  LIST_SEPARATOR "|"
  CMAKE_ARGS ${_msgs_args}
  BUILD_ALWAYS ON
  INSTALL_COMMAND "")
install(CODE "execute_process(COMMAND \"${CMAKE_COMMAND}\" --install \"${_msgs_build}\"
  COMMAND_ERROR_IS_FATAL ANY)")

# 2. The Python package.
ament_python_install_package(${PROJECT_NAME})

# 3. The executables: one wrapper per console script of setup.py, where ros2 run looks.
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS
  "${CMAKE_CURRENT_SOURCE_DIR}/setup.py" "${CMAKE_CURRENT_SOURCE_DIR}/cmake/console_scripts.py")
set(_scripts_dir "${CMAKE_CURRENT_BINARY_DIR}/console_scripts")
file(REMOVE_RECURSE "${_scripts_dir}")
execute_process(
  COMMAND "${Python3_EXECUTABLE}" "${CMAKE_CURRENT_SOURCE_DIR}/cmake/console_scripts.py"
    "${CMAKE_CURRENT_SOURCE_DIR}/setup.py" "${_scripts_dir}" "${Python3_EXECUTABLE}"
  OUTPUT_VARIABLE _scripts
  COMMAND_ERROR_IS_FATAL ANY)
string(REPLACE "\n" ";" _scripts "${_scripts}")
foreach(_script IN LISTS _scripts)
  if(_script)
    install(PROGRAMS "${_scripts_dir}/${_script}" DESTINATION "lib/${PROJECT_NAME}")
  endif()
endforeach()

# 4. Share files.
install(DIRECTORY config launch bags DESTINATION "share/${PROJECT_NAME}")

# 5. colcon test: pytest on a fast subset, against the installed package.
if(BUILD_TESTING)
  find_package(ament_cmake_pytest REQUIRED)
  set(_fast_tests test_sperling test_weighting test_standards test_launch_files
    test_package_deps)
  foreach(_test IN LISTS _fast_tests)
    ament_add_pytest_test(${_test} "${CMAKE_CURRENT_SOURCE_DIR}/test/${_test}.py"
      APPEND_ENV "PYTHONPATH=${CMAKE_INSTALL_PREFIX}/${PYTHON_INSTALL_DIR}"
      "AMENT_PREFIX_PATH=${CMAKE_INSTALL_PREFIX}"
      TIMEOUT 120)
  endforeach()
endif()

ament_package()

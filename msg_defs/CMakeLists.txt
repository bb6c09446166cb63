cmake_minimum_required(VERSION 3.16)
project(trc_monitor_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(std_msgs REQUIRED)

# The PyPI wheels export *__rosidl_generator_py targets whose include directories point at the
# machine that built the wheels; CMake's generate step rejects paths that do not exist. Drop them
# (generator expressions are kept). docs/ros2-setup.md, catch 2.
get_property(_imported DIRECTORY PROPERTY IMPORTED_TARGETS)
foreach(_target IN LISTS _imported)
  get_target_property(_dirs ${_target} INTERFACE_INCLUDE_DIRECTORIES)
  if(_dirs)
    set(_kept "")
    foreach(_dir IN LISTS _dirs)
      if(_dir MATCHES "^\\$<" OR EXISTS "${_dir}")
        list(APPEND _kept "${_dir}")
      endif()
    endforeach()
    set_target_properties(${_target} PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${_kept}")
  endif()
endforeach()

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/ComfortIndex.msg"
  "msg/SegmentComfort.msg"
  "msg/ComfortAlert.msg"
  "msg/SegmentPrediction.msg"
  "msg/ComfortBlock.msg"
  DEPENDENCIES builtin_interfaces std_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()

# Passed by msgbuild.py as -DCMAKE_PROJECT_INCLUDE=... when it builds
# interfaces/gimbal_fsmc against the ROS 2 PyPI wheels. Not needed (and not
# used) with a ROS installation from /opt/ros or a colcon workspace.
#
# The wheels were built in a manylinux container: the CMake targets they
# export for their Python type support (e.g.
# std_msgs::std_msgs__rosidl_generator_py, in
# share/std_msgs/cmake/export_std_msgs__rosidl_generator_pyExport.cmake) list
# /opt/python/cp311-cp311/include/python3.11 and that Python's numpy include
# directory in INTERFACE_INCLUDE_DIRECTORIES. CMake refuses to generate with
# an imported target naming a directory that does not exist ("Imported target
# ... includes non-existent path"). At the end of the top directory, after
# rosidl_generate_interfaces() has imported them, those two entries are
# replaced with this interpreter's include directory and numpy's.
function(_gimbal_fsmc_wheel_fix)
  find_package(Python3 REQUIRED COMPONENTS Interpreter Development.Module NumPy)
  get_property(targets DIRECTORY "${CMAKE_SOURCE_DIR}" PROPERTY IMPORTED_TARGETS)
  foreach(t IN LISTS targets)
    get_target_property(inc ${t} INTERFACE_INCLUDE_DIRECTORIES)
    if(NOT inc OR NOT inc MATCHES "/opt/python/")
      continue()
    endif()
    set(fixed)
    foreach(d IN LISTS inc)
      if(d MATCHES "^/opt/python/.*/numpy/")
        list(APPEND fixed ${Python3_NumPy_INCLUDE_DIRS})
      elseif(d MATCHES "^/opt/python/.*/include/python3")
        list(APPEND fixed ${Python3_INCLUDE_DIRS})
      else()
        list(APPEND fixed "${d}")
      endif()
    endforeach()
    list(REMOVE_DUPLICATES fixed)
    message(STATUS "wheel_fix.cmake: ${t} include directories -> ${fixed}")
    set_target_properties(${t} PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${fixed}")
  endforeach()
endfunction()
cmake_language(DEFER DIRECTORY "${CMAKE_SOURCE_DIR}" CALL _gimbal_fsmc_wheel_fix)

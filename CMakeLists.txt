# Builds the pybsem LAMMPS plugin (bsemplugin.so).
#
#   pip install .                      # the usual route: scikit-build-core runs this file
#   cmake -S . -B build && cmake --build build     # by hand, against the lammps wheel
#   cmake -S . -B build -DBSEM_LAMMPS_DIR=/path/to/lammps/lib/cmake/LAMMPS   # own LAMMPS
#
# Against your own LAMMPS build: it needs the PLUGIN package, the same MPI library that
# LAMMPS was linked with, and the same LAMMPS version (the plugin sees its class layouts).
cmake_minimum_required(VERSION 3.20)
project(pybsem_plugin LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
list(APPEND CMAKE_MODULE_PATH "${CMAKE_CURRENT_SOURCE_DIR}/cmake")

set(BSEM_LAMMPS_DIR "" CACHE PATH
  "Directory with LAMMPSConfig.cmake of your own LAMMPS build (empty: use the lammps wheel)")
if(BSEM_LAMMPS_DIR)
  find_package(MPI REQUIRED COMPONENTS CXX)
  find_package(LAMMPS REQUIRED CONFIG PATHS "${BSEM_LAMMPS_DIR}" NO_DEFAULT_PATH)
  # installed LAMMPS headers include each other as "pair.h": add include/lammps itself
  get_target_property(_bsem_inc LAMMPS::lammps INTERFACE_INCLUDE_DIRECTORIES)
  foreach(_d IN LISTS _bsem_inc)
    if(EXISTS "${_d}/lammps/pair.h")
      set_property(TARGET LAMMPS::lammps APPEND PROPERTY INTERFACE_INCLUDE_DIRECTORIES "${_d}/lammps")
    endif()
  endforeach()
else()
  include(FindWheelLAMMPS)
endif()

file(GLOB BSEM_PLUGIN_SOURCES CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/lammps_plugin/*.cpp")
add_library(bsemplugin MODULE ${BSEM_PLUGIN_SOURCES})
target_link_libraries(bsemplugin PRIVATE LAMMPS::lammps)
target_include_directories(bsemplugin PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}/lammps_plugin")
# LAMMPS auto-loads only files whose names end in plugin.so
set_target_properties(bsemplugin PROPERTIES PREFIX "" SUFFIX ".so")
target_compile_options(bsemplugin PRIVATE -Wall -Wextra -Wno-unused-parameter)

if(SKBUILD)
  install(TARGETS bsemplugin LIBRARY DESTINATION pybsem/lib)
else()
  install(TARGETS bsemplugin LIBRARY DESTINATION lib)
endif()

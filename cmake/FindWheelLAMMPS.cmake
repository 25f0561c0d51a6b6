# Locate LAMMPS and MPICH as shipped by the PyPI wheels `lammps` and `mpich`, and define
# the IMPORTED targets LAMMPS::lammps and MPI::MPI_CXX from them.
#
# The wheel's own LAMMPSConfig.cmake points one directory too high (it was generated for a
# different install layout), so it is not used. We ask the Python interpreter that runs the
# build (scikit-build-core's, or Python3_EXECUTABLE) where the packages are.

find_package(Python3 REQUIRED COMPONENTS Interpreter)

execute_process(
  COMMAND "${Python3_EXECUTABLE}" -c [=[
import os, sys
from importlib import metadata
import importlib.util
spec = importlib.util.find_spec("lammps")
if spec is None:
    sys.exit("the Python package 'lammps' is not installed")
root = os.path.dirname(spec.origin)
print(root, end=";")
try:
    files = metadata.files("mpich") or []
except metadata.PackageNotFoundError:
    sys.exit("the Python package 'mpich' is not installed")
lib = [p for p in files if p.name == "libmpi.so.12"]
inc = [p for p in files if p.name == "mpi.h"]
if not lib or not inc:
    sys.exit("the mpich wheel has no libmpi.so.12 or mpi.h")
print(os.path.realpath(lib[0].locate()), end=";")
print(os.path.dirname(os.path.realpath(inc[0].locate())), end=";")
print(metadata.version("lammps"), end="")
]=]
  OUTPUT_VARIABLE _bsem_wheel
  ERROR_VARIABLE _bsem_wheel_err
  RESULT_VARIABLE _bsem_wheel_rc)
if(NOT _bsem_wheel_rc EQUAL 0)
  message(FATAL_ERROR "pybsem: cannot locate the lammps/mpich wheels with "
    "${Python3_EXECUTABLE}: ${_bsem_wheel_err}\n"
    "Install them (pip install \"lammps[mpi]\") or point the build at your own LAMMPS "
    "with -DBSEM_LAMMPS_DIR=<dir containing LAMMPSConfig.cmake>.")
endif()
list(GET _bsem_wheel 0 BSEM_WHEEL_LAMMPS_ROOT)
list(GET _bsem_wheel 1 BSEM_WHEEL_MPI_LIBRARY)
list(GET _bsem_wheel 2 BSEM_WHEEL_MPI_INCLUDE)
list(GET _bsem_wheel 3 BSEM_WHEEL_LAMMPS_VERSION)

set(_lmp_lib "${BSEM_WHEEL_LAMMPS_ROOT}/liblammps.so.0")
set(_lmp_inc "${BSEM_WHEEL_LAMMPS_ROOT}/include/lammps")
if(NOT EXISTS "${_lmp_lib}" OR NOT EXISTS "${_lmp_inc}/pair.h")
  message(FATAL_ERROR "pybsem: the lammps wheel at ${BSEM_WHEEL_LAMMPS_ROOT} has no "
    "liblammps.so.0 or include/lammps/pair.h")
endif()

if(NOT TARGET MPI::MPI_CXX)
  add_library(MPI::MPI_CXX SHARED IMPORTED)
  set_target_properties(MPI::MPI_CXX PROPERTIES
    IMPORTED_LOCATION "${BSEM_WHEEL_MPI_LIBRARY}"
    IMPORTED_SONAME "libmpi.so.12"
    INTERFACE_INCLUDE_DIRECTORIES "${BSEM_WHEEL_MPI_INCLUDE}")
endif()

add_library(LAMMPS::lammps SHARED IMPORTED)
set_target_properties(LAMMPS::lammps PROPERTIES
  IMPORTED_LOCATION "${_lmp_lib}"
  IMPORTED_SONAME "liblammps.so.0"
  # the headers include each other as "pair.h": the include path is include/lammps itself
  INTERFACE_INCLUDE_DIRECTORIES "${_lmp_inc}"
  INTERFACE_COMPILE_DEFINITIONS "LAMMPS_SMALLBIG"
  INTERFACE_LINK_LIBRARIES "MPI::MPI_CXX")

message(STATUS "pybsem: LAMMPS wheel ${BSEM_WHEEL_LAMMPS_VERSION} at ${BSEM_WHEEL_LAMMPS_ROOT}")
message(STATUS "pybsem: MPICH wheel library ${BSEM_WHEEL_MPI_LIBRARY}")

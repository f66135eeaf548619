add_executable(keylight main.cpp animate.cpp plan_flags.cpp export_paraview.cpp launch.cpp)
target_link_libraries(keylight PRIVATE keylight::plot keylight::planner keylight::render keylight::camera_paths CLI11::CLI11 TBB::tbb)

# `mpirun -np N keylight animate` (docs/animation.md, "Distributed runs"): on when an MPI
# library is found (Debian: libopenmpi-dev), else keylight runs one process and refuses a
# launch of several. Only the command links MPI; the libraries see a WorkGroup.
option(KEYLIGHT_WITH_MPI "Build `keylight animate` for MPI launches when MPI is found" ON)
if(KEYLIGHT_WITH_MPI)
  # The C API from C++ (the project enables no C compiler); not MPI-2's C++ bindings.
  set(MPI_CXX_SKIP_MPICXX ON)
  find_package(MPI COMPONENTS CXX QUIET)
endif()
if(KEYLIGHT_WITH_MPI AND MPI_CXX_FOUND)
  target_sources(keylight PRIVATE launch_mpi.cpp)
  target_link_libraries(keylight PRIVATE MPI::MPI_CXX)
  set(KEYLIGHT_MPIEXEC ${MPIEXEC_EXECUTABLE} CACHE INTERNAL "the MPI launcher the tests run keylight under")
  message(STATUS "Keylight: animate runs across MPI ranks (MPI ${MPI_CXX_VERSION})")
else()
  target_sources(keylight PRIVATE launch_without_mpi.cpp)
  set(KEYLIGHT_MPIEXEC "" CACHE INTERNAL "")
  message(STATUS "Keylight: built without MPI (one process per animate)")
endif()

# All third-party packages come from Debian (scripts/install-deps.sh).
find_package(glm CONFIG REQUIRED)
find_package(Imath CONFIG REQUIRED)
find_package(OpenEXR CONFIG REQUIRED)
find_package(TBB CONFIG REQUIRED)
find_package(nlohmann_json CONFIG REQUIRED)
find_package(CLI11 CONFIG REQUIRED)
# pugixml parses ParaView state files (camera_paths/src/paraview_state.cpp).
find_package(pugixml CONFIG REQUIRED)
find_package(ZLIB REQUIRED)
# Google Highway (libhwy-dev): SIMD kernels with run-time dispatch (render/src/cone_sweep_row.cpp).
find_package(hwy CONFIG REQUIRED)
# libpng writes and reads the PNG frames (render/src/image_io.cpp).
find_package(PNG REQUIRED)

# OpenImageIO is the tests' second reader of the PNG and EXR files Keylight writes
# (tests/render/test_image_io.cpp); the commands themselves do not load it.
# Debian's OpenImageIO config names /usr/include/opencv4 in the interface include
# directories of OpenImageIO::OpenImageIO (it was built with OpenCV support), and CMake
# refuses an imported target whose include directory does not exist. Keylight uses no
# OpenCV API, so rather than installing OpenCV's headers we drop include directories
# that do not exist from the imported target after loading the config.
find_package(OpenImageIO CONFIG REQUIRED)
foreach(_oiio_target OpenImageIO::OpenImageIO OpenImageIO::OpenImageIO_Util)
  if(TARGET ${_oiio_target})
    foreach(_prop INTERFACE_INCLUDE_DIRECTORIES INTERFACE_SYSTEM_INCLUDE_DIRECTORIES)
      get_target_property(_dirs ${_oiio_target} ${_prop})
      if(_dirs)
        set(_kept "")
        foreach(_d IN LISTS _dirs)
          if(EXISTS "${_d}" OR _d MATCHES "^\\$<")
            list(APPEND _kept "${_d}")
          else()
            message(STATUS "Keylight: dropping missing include dir ${_d} from ${_oiio_target}")
          endif()
        endforeach()
        set_target_properties(${_oiio_target} PROPERTIES ${_prop} "${_kept}")
      endif()
    endforeach()
  endif()
endforeach()

# Cairo (Debian's libcairo2-dev, through pkg-config) draws the render overlay: anti-aliased
# arrows and the intensities as text.
find_package(PkgConfig REQUIRED)
pkg_check_modules(CAIRO REQUIRED IMPORTED_TARGET cairo)
# libdeflate (Debian's libdeflate-dev) decompresses gzip NRRD and zlib MetaImage data
# whole-buffer, several times faster than zlib's stream (docs/benchmarks.md); zlib stays
# for writing and for diagnosing a broken stream.
pkg_check_modules(LIBDEFLATE REQUIRED IMPORTED_TARGET libdeflate)

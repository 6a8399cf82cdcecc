# Debian's narrow OpenCV component packages (libopencv-core-dev, ...) ship headers and libraries
# but no OpenCVConfig.cmake (that comes only with the whole libopencv-dev), so the components the
# mapper uses are found here as imported targets ZeneaOpenCV::<component>.
set(_zenea_opencv_components core imgproc imgcodecs features2d calib3d flann)
find_path(ZeneaOpenCV_INCLUDE_DIR opencv2/core.hpp PATH_SUFFIXES opencv4)
set(_zenea_opencv_required ZeneaOpenCV_INCLUDE_DIR)
foreach(component ${_zenea_opencv_components})
  find_library(ZeneaOpenCV_${component}_LIBRARY opencv_${component})
  list(APPEND _zenea_opencv_required ZeneaOpenCV_${component}_LIBRARY)
endforeach()
include(FindPackageHandleStandardArgs)
find_package_handle_standard_args(ZeneaOpenCV REQUIRED_VARS ${_zenea_opencv_required})
if(ZeneaOpenCV_FOUND)
  foreach(component ${_zenea_opencv_components})
    if(NOT TARGET ZeneaOpenCV::${component})
      add_library(ZeneaOpenCV::${component} UNKNOWN IMPORTED)
      set_target_properties(ZeneaOpenCV::${component} PROPERTIES
        IMPORTED_LOCATION ${ZeneaOpenCV_${component}_LIBRARY}
        INTERFACE_INCLUDE_DIRECTORIES ${ZeneaOpenCV_INCLUDE_DIR})
    endif()
  endforeach()
endif()

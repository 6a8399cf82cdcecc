# zenea::mapping: see ../shared/design/architecture.md (the dependency wall) for what it may use.
file(GLOB mapping_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
file(GLOB mapping_headers CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.hpp)
zenea_add_library(mapping mapping SOURCES ${mapping_sources} HEADERS ${mapping_headers})
target_link_libraries(zenea_mapping PUBLIC zenea::sensor Eigen3::Eigen ZeneaOpenCV::core PRIVATE ZeneaOpenCV::imgproc ZeneaOpenCV::imgcodecs ZeneaOpenCV::features2d ZeneaOpenCV::calib3d ZeneaOpenCV::flann nlohmann_json::nlohmann_json TBB::tbb yaml-cpp)

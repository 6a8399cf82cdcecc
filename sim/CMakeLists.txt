# zenea::sim: see ../shared/design/architecture.md (the dependency wall) for what it may use.
file(GLOB sim_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
file(GLOB sim_headers CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.hpp)
zenea_add_library(sim sim SOURCES ${sim_sources} HEADERS ${sim_headers})
target_link_libraries(zenea_sim PUBLIC zenea::sensor zenea::scenes Eigen3::Eigen PRIVATE embree TBB::tbb PkgConfig::BULLET PkgConfig::ZSTD nlohmann_json::nlohmann_json yaml-cpp
                      # the top-view PNG (sim/top_view.cpp) only
                      ZeneaOpenCV::core ZeneaOpenCV::imgproc ZeneaOpenCV::imgcodecs)
zenea_hot_path_sources(${CMAKE_CURRENT_SOURCE_DIR}/chunk_simulator.cpp
                       ${CMAKE_CURRENT_SOURCE_DIR}/counter_rng.cpp)
# LidarSimulator checks that the CPU runs the per-pulse path's instruction set (CMakeLists.txt).
if(ZENEA_HOT_PATH_SET)
  string(TOUPPER "ZENEA_HOT_PATH_${ZENEA_HOT_PATH_SET}" hot_path_definition)
  target_compile_definitions(zenea_sim PRIVATE ${hot_path_definition})
endif()

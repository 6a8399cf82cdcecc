# zenea::sim: see ../shared/design/architecture.md (the dependency wall) for what it may use.
file(GLOB sim_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
file(GLOB sim_headers CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.hpp)
zenea_add_library(sim sim SOURCES ${sim_sources} HEADERS ${sim_headers})
target_link_libraries(zenea_sim PUBLIC zenea::sensor zenea::scenes Eigen3::Eigen PRIVATE embree TBB::tbb PkgConfig::BULLET PkgConfig::ZSTD nlohmann_json::nlohmann_json yaml-cpp
                      # the top-view PNG (sim/top_view.cpp) only
                      ZeneaOpenCV::core ZeneaOpenCV::imgproc ZeneaOpenCV::imgcodecs)
zenea_hot_path_sources(${CMAKE_CURRENT_SOURCE_DIR}/counter_rng.cpp)
zenea_parser_sources(${CMAKE_CURRENT_SOURCE_DIR}/scenario.cpp ${CMAKE_CURRENT_SOURCE_DIR}/ground_truth.cpp)

# The per-pulse path (sim/pulse/), one copy per instruction set (ZENEA_PULSE_DISPATCH,
# cmake/ZeneaWarnings.cmake); the wider copies with their own copies of the lane code they call
# in the beam geometry and the random draws.
file(GLOB pulse_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/pulse/*.cpp)
zenea_pulse_path(portable SOURCES ${pulse_sources})
if(ZENEA_PULSE_DISPATCH)
  set(wide_sources ${pulse_sources} ${PROJECT_SOURCE_DIR}/sensor_model/beam_geometry.cpp
                   ${CMAKE_CURRENT_SOURCE_DIR}/counter_rng.cpp)
  zenea_pulse_path(avx2 SOURCES ${wide_sources})
  zenea_pulse_path(avx512 SOURCES ${wide_sources})
  target_compile_definitions(zenea_sim PRIVATE ZENEA_PULSE_DISPATCH)
endif()

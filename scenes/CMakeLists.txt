# zenea::scenes: see ../shared/design/architecture.md (the dependency wall) for what it may use.
file(GLOB scenes_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
file(GLOB scenes_headers CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.hpp)
zenea_add_library(scenes scenes SOURCES ${scenes_sources} HEADERS ${scenes_headers})
target_link_libraries(zenea_scenes PUBLIC zenea::sensor Eigen3::Eigen PRIVATE assimp::assimp yaml-cpp
                      # texture images (scenes/texture_reflectivity.cpp) only
                      ZeneaOpenCV::core ZeneaOpenCV::imgproc ZeneaOpenCV::imgcodecs)
zenea_parser_sources(${CMAKE_CURRENT_SOURCE_DIR}/route.cpp ${CMAKE_CURRENT_SOURCE_DIR}/scene_loader.cpp
                     ${CMAKE_CURRENT_SOURCE_DIR}/ply_limits.cpp ${CMAKE_CURRENT_SOURCE_DIR}/materials.cpp
                     ${CMAKE_CURRENT_SOURCE_DIR}/assimp_import.cpp)

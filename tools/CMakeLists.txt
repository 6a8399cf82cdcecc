# zenea::evaluation (tools/evaluation/): the truths, the metrics (one function each), the oracle,
# the evaluation of a run and its reports. It sees both the simulator's truth and the mapper, so
# it sits above both, in tools/ (docs/architecture.md); the CLI's eval commands call it.
file(GLOB evaluation_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/evaluation/*.cpp)
file(GLOB evaluation_headers CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/evaluation/*.hpp)
zenea_add_library(evaluation tools/evaluation SOURCES ${evaluation_sources}
                  HEADERS ${evaluation_headers})
target_link_libraries(zenea_evaluation PUBLIC zenea::sensor zenea::scenes zenea::sim zenea::mapping
                                              nlohmann_json::nlohmann_json ZeneaOpenCV::core
                                       PRIVATE ZeneaOpenCV::imgproc TBB::tbb)

# The `zenea` command line: main.cpp plus one file per subcommand in commands/, each registering
# itself (tools/command.hpp), so adding a command touches no other file. zenea_tools holds what
# the commands share and what the tool tests call directly. sweep/ holds the sweeps (the manifest,
# the job runner, the local pool, the Slurm job-array writer and the sweep report) beside the
# commands that drive them (docs/sweeps.md). rosbag/ is zenea::rosbag, the one library that sees
# ROS (docs/rosbag.md).
add_subdirectory(rosbag)
file(GLOB zenea_sweep_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/sweep/*.cpp)
find_package(Boost REQUIRED)  # headers only: Boost.Math's Student t quantiles
add_library(zenea_tools STATIC progress.cpp interruption.cpp revolution_source.cpp map_job.cpp
                               ${zenea_sweep_sources})
target_include_directories(zenea_tools PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(zenea_tools PUBLIC zenea::evaluation zenea::rosbag
                                  PRIVATE ZeneaOpenCV::imgproc TBB::tbb yaml-cpp Boost::headers)
zenea_target_defaults(zenea_tools)

file(GLOB zenea_cli_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/commands/*.cpp)
add_executable(zenea main.cpp ${zenea_cli_sources})
target_link_libraries(zenea PRIVATE zenea_tools CLI11::CLI11)
target_compile_definitions(zenea PRIVATE ZENEA_VERSION="${PROJECT_VERSION}")
zenea_target_defaults(zenea)
install(TARGETS zenea RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

# The default scenes are generated into the build (1.5 MB and 0.8 MB: too large to commit):
# build/scenes/plaza.glb and build/scenes/street_canyon.glb (docs/scenes.md).
set(zenea_default_scenes ${PROJECT_BINARY_DIR}/scenes/plaza.glb
                         ${PROJECT_BINARY_DIR}/scenes/street_canyon.glb)
add_custom_command(OUTPUT ${zenea_default_scenes}
                   COMMAND zenea scene generate plaza -o ${PROJECT_BINARY_DIR}/scenes/plaza.glb
                   COMMAND zenea scene generate street -o ${PROJECT_BINARY_DIR}/scenes/street_canyon.glb
                   DEPENDS zenea COMMENT "Generating the default scenes" VERBATIM)
add_custom_target(zenea_default_scenes ALL DEPENDS ${zenea_default_scenes})

# Top views of the shipped scenarios' scenes (docs/scenes.md), on demand:
# cmake --build build --target zenea_scene_pictures writes build/scenes/<scenario>/top_view.png.
set(zenea_scene_pictures)
foreach(scenario plaza_loop street_canyon hills tunnel open_field interchange)
  set(picture ${PROJECT_BINARY_DIR}/scenes/${scenario}/top_view.png)
  add_custom_command(OUTPUT ${picture}
                     COMMAND ${CMAKE_COMMAND} -E rm -rf ${PROJECT_BINARY_DIR}/scenes/${scenario}
                     COMMAND zenea simulate ${PROJECT_SOURCE_DIR}/scenarios/${scenario}.yaml
                             -o ${PROJECT_BINARY_DIR}/scenes/${scenario} --duration 0.1
                     DEPENDS zenea ${PROJECT_SOURCE_DIR}/scenarios/${scenario}.yaml
                     COMMENT "Top view of ${scenario}" VERBATIM)
  list(APPEND zenea_scene_pictures ${picture})
endforeach()
add_custom_target(zenea_scene_pictures DEPENDS ${zenea_scene_pictures})

# The Python package `zenea` over the same calls (docs/python.md).
if(ZENEA_PYTHON)
  add_subdirectory(python)
endif()

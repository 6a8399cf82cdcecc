# The `zenea` command line: main.cpp plus one file per subcommand in commands/, each registering
# itself (tools/command.hpp), so adding a command touches no other file.
file(GLOB zenea_cli_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/commands/*.cpp)
add_executable(zenea main.cpp progress.cpp ${zenea_cli_sources})
target_include_directories(zenea PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(zenea PRIVATE zenea::sensor zenea::scenes zenea::sim zenea::mapping CLI11::CLI11
                                    nlohmann_json::nlohmann_json)
zenea_target_defaults(zenea)
install(TARGETS zenea EXPORT zeneaTargets RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

# zenea::sensor: see ../shared/design/architecture.md (the dependency wall) for what it may use.
file(GLOB sensor_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
file(GLOB sensor_headers CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.hpp)
zenea_add_library(sensor sensor_model SOURCES ${sensor_sources} HEADERS ${sensor_headers})
target_link_libraries(zenea_sensor PUBLIC Eigen3::Eigen PRIVATE yaml-cpp pugixml::pugixml PkgConfig::PCAP)

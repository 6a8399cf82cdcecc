# Google Benchmark programs (never timed unit tests): tests/benchmark/<name>_benchmark.cpp.
find_package(benchmark REQUIRED)
file(GLOB benchmark_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_benchmark.cpp)
foreach(source ${benchmark_sources})
  get_filename_component(name ${source} NAME_WE)
  add_executable(zenea_${name} ${source})
  target_include_directories(zenea_${name} PRIVATE ${PROJECT_SOURCE_DIR})
  target_link_libraries(zenea_${name} PRIVATE benchmark::benchmark zenea::sensor zenea::scenes
                                              zenea::sim zenea::mapping embree TBB::tbb)
  target_compile_definitions(zenea_${name} PRIVATE ZENEA_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                                   ZENEA_SHARED_DATA_DIR="${ZENEA_SHARED_DATA_DIR}")
  zenea_target_defaults(zenea_${name})
endforeach()

# libFuzzer targets of a sanitizer build (configure with CXX=clang++ -DZENEA_FUZZ=ON):
# tests/fuzz/<name>_fuzz.cpp, seed corpus in tests/fuzz/corpus/<name>/. tools/test.sh runs them all
# at once for a minute.
file(GLOB fuzz_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_fuzz.cpp)
foreach(source ${fuzz_sources})
  get_filename_component(name ${source} NAME_WE)
  add_executable(${name} ${source})
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR})
  target_compile_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_libraries(${name} PRIVATE zenea::sensor zenea::scenes zenea::sim)
endforeach()
# The KITTI reader of the mapping library, without the rest of it (OpenCV).
target_sources(kitti_bin_fuzz PRIVATE ${PROJECT_SOURCE_DIR}/mapping/kitti_scan.cpp)

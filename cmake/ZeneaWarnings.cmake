# zenea_target_defaults(target): warnings for every project target, -Werror when ZENEA_WERROR;
# in a unity build (ZENEA_UNITY_BUILD), the target's sources in ZENEA_UNITY_BATCHES units of
# equal size, so that `make -j2` keeps both cores busy even when one target builds alone.
function(zenea_target_defaults target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic -Wshadow -Wconversion
                                           -Wno-sign-conversion -Wnon-virtual-dtor)
  if(ZENEA_WERROR)
    target_compile_options(${target} PRIVATE -Werror)
  endif()
  get_target_property(sources ${target} SOURCES)
  list(LENGTH sources count)
  math(EXPR batch_size "(${count} + ${ZENEA_UNITY_BATCHES} - 1) / ${ZENEA_UNITY_BATCHES}")
  set_target_properties(${target} PROPERTIES UNITY_BUILD_BATCH_SIZE ${batch_size})
endfunction()

# zenea_add_library(name folder SOURCES ...): the library target of one source folder, with its
# namespaced alias zenea::<name>, headers installed under include/zenea/<folder>/.
function(zenea_add_library name folder)
  cmake_parse_arguments(ARG "" "" "SOURCES;HEADERS" ${ARGN})
  add_library(zenea_${name} ${ARG_SOURCES})
  add_library(zenea::${name} ALIAS zenea_${name})
  set_target_properties(zenea_${name} PROPERTIES EXPORT_NAME ${name} OUTPUT_NAME zenea_${name})
  target_include_directories(zenea_${name} PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>
                                                  $<INSTALL_INTERFACE:${ZENEA_INSTALL_INCLUDEDIR}>)
  target_compile_features(zenea_${name} PUBLIC cxx_std_20)
  zenea_target_defaults(zenea_${name})
  install(TARGETS zenea_${name} EXPORT zeneaTargets ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
          LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
  install(FILES ${ARG_HEADERS} DESTINATION ${ZENEA_INSTALL_INCLUDEDIR}/${folder})
endfunction()

# zenea_hot_path_sources(file ...): sources of the simulator's per-pulse path, built with -O3 in
# the optimised configurations (GCC vectorises their lane loops and inlines more: -8 % of the
# simulator's instructions, docs/performance.md), for ZENEA_HOT_PATH_SET's instruction set (see
# CMakeLists.txt), and outside the unity batches, so that the flags apply to them alone. Neither
# reorders floating-point arithmetic: the output bytes stay.
function(zenea_hot_path_sources)
  set(options "$<$<CONFIG:Release,RelWithDebInfo>:-O3>")
  if(ZENEA_HOT_PATH_SET STREQUAL "avx512")
    list(APPEND options -march=x86-64-v4 -mprefer-vector-width=512)
    # GCC before 12.3 warns about its own AVX-512 intrinsics' deliberately undefined operands
    # (gcc.gnu.org/bugzilla/show_bug.cgi?id=105593); the portable builds keep the warning for
    # these sources.
    if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 12.3)
      list(APPEND options -Wno-uninitialized -Wno-maybe-uninitialized)
    endif()
  elseif(ZENEA_HOT_PATH_SET STREQUAL "avx2")
    list(APPEND options -mavx2)
  endif()
  if(ZENEA_HOT_PATH_SET)
    list(APPEND options -ffp-contract=off -DEIGEN_MAX_ALIGN_BYTES=16)
  endif()
  set_source_files_properties(${ARGN} PROPERTIES COMPILE_OPTIONS "${options}"
                              SKIP_UNITY_BUILD_INCLUSION ON)
endfunction()

# zenea_target_defaults(target): warnings for every project target, -Werror when ZENEA_WERROR;
# in a unity build (ZENEA_UNITY_BUILD), the target's sources in ZENEA_UNITY_BATCHES units of
# equal size. One (the default): headers are parsed and templates instantiated once per target
# (the mapping library compiles in a fifth less CPU than as 2 units), and Ninja keeps both cores
# busy with other targets' units.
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

# zenea_hot_path_sources(file ...): sources outside sim/pulse/ that the simulator's per-pulse path
# calls (their portable copies), built with -O3 in the optimised configurations (GCC vectorises
# their lane loops and inlines more) and outside the unity batches, so that the flag applies to
# them alone. It does not reorder floating-point arithmetic: the output bytes stay.
function(zenea_hot_path_sources)
  set_source_files_properties(${ARGN} PROPERTIES COMPILE_OPTIONS "$<$<CONFIG:Release,RelWithDebInfo>:-O3>"
                              SKIP_UNITY_BUILD_INCLUSION ON)
endfunction()

# zenea_parser_sources(file ...): the sources that tests/fuzz's targets drive (readers of files and
# packets). In a ZENEA_FUZZ build they alone are instrumented for libFuzzer's coverage, outside the
# unity batches so that the flag applies to them only: the sanitised tests elsewhere run at the
# sanitizer build's speed.
function(zenea_parser_sources)
  if(ZENEA_FUZZ)
    set_source_files_properties(${ARGN} PROPERTIES COMPILE_OPTIONS -fsanitize=fuzzer-no-link
                                SKIP_UNITY_BUILD_INCLUSION ON)
  endif()
endfunction()

# zenea_pulse_path(isa SOURCES ...): one copy of the simulator's per-pulse path in zenea_sim, for
# the instruction set `isa` (portable, avx2, avx512; ZENEA_PULSE_DISPATCH in CMakeLists.txt),
# its code in the namespace zenea::sim::<isa> (ZENEA_PULSE_NAMESPACE), with -O3 as
# zenea_hot_path_sources. The AVX2 and AVX-512 copies are linked into one object each (ld -r)
# whose symbols are all made local but its entry, zenea_pulse_worker_<isa> (objcopy): the inline
# functions they instantiate (Eigen's, the standard library's, the project's headers'), compiled
# for their instruction set, are then theirs alone, so the linker cannot keep such a copy for the
# rest of the program (which must run on any x86-64) nor for another copy of the path. Their
# sources list the lane code they call outside sim/pulse/ too, for their own copies of it.
# Contraction stays off (-ffp-contract=off; x86-64-v4 has FMA, which Eigen uses only in packet
# products and transcendental functions: none changes these sources' results) and
# EIGEN_MAX_ALIGN_BYTES=16 keeps every Eigen type's layout the other sources' one: every copy
# simulates the same bytes (tests/sim/pulse_isa_test.cpp).
function(zenea_pulse_path isa)
  cmake_parse_arguments(ARG "" "" "SOURCES" ${ARGN})
  set(objects zenea_sim_pulse_${isa})
  add_library(${objects} OBJECT ${ARG_SOURCES})
  target_link_libraries(${objects} PRIVATE zenea::sensor zenea::scenes Eigen3::Eigen embree)
  target_compile_definitions(${objects} PRIVATE ZENEA_PULSE_NAMESPACE=${isa})
  set(options "$<$<CONFIG:Release,RelWithDebInfo>:-O3>")
  if(isa STREQUAL "avx512")
    list(APPEND options -march=x86-64-v4 -mprefer-vector-width=512)
    # GCC before 12.3 warns about its own AVX-512 intrinsics' deliberately undefined operands
    # (gcc.gnu.org/bugzilla/show_bug.cgi?id=105593); the portable copy keeps the warning.
    if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 12.3)
      list(APPEND options -Wno-uninitialized -Wno-maybe-uninitialized)
    endif()
  elseif(isa STREQUAL "avx2")
    list(APPEND options -mavx2)
  endif()
  if(NOT isa STREQUAL "portable")
    # GCC gives inline functions' static locals "unique" global symbols, which objcopy cannot
    # make local: as weak ones they are made local like the rest.
    list(APPEND options -ffp-contract=off -DEIGEN_MAX_ALIGN_BYTES=16
                $<$<CXX_COMPILER_ID:GNU>:-fno-gnu-unique>)
  endif()
  target_compile_options(${objects} PRIVATE ${options})
  zenea_target_defaults(${objects})
  set_target_properties(${objects} PROPERTIES UNITY_BUILD OFF)
  if(isa STREQUAL "portable")
    target_sources(zenea_sim PRIVATE $<TARGET_OBJECTS:${objects}>)
    return()
  endif()
  set(partial ${CMAKE_CURRENT_BINARY_DIR}/pulse_${isa}_partial.o)
  set(object ${CMAKE_CURRENT_BINARY_DIR}/pulse_${isa}.o)
  add_custom_command(
    OUTPUT ${object}
    COMMAND ${CMAKE_LINKER} -r --force-group-allocation -o ${partial} $<TARGET_OBJECTS:${objects}>
    COMMAND ${CMAKE_OBJCOPY} --keep-global-symbol=zenea_pulse_worker_${isa} ${partial} ${object}
    DEPENDS ${objects} $<TARGET_OBJECTS:${objects}>
    COMMAND_EXPAND_LISTS VERBATIM
    COMMENT "The per-pulse path for ${isa}: one object, every symbol local but its entry")
  set_source_files_properties(${object} PROPERTIES EXTERNAL_OBJECT TRUE GENERATED TRUE)
  target_sources(zenea_sim PRIVATE ${object})
endfunction()

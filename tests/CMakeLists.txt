# Test suites mirror the source tree: tests/<module>/<unit>_test.cpp -> zenea_<module>_tests, with
# any other .cpp of the folder (shared test code such as mapping/synthetic_revolution.cpp).
find_package(GTest REQUIRED)
include(GoogleTest)

set(ZENEA_SHARED_DATA_DIR ${PROJECT_SOURCE_DIR}/../shared/data
    CACHE PATH "Real test data that is not ours (calibrations, captures, KITTI scans)")

function(zenea_add_test_suite module)
  file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${module}/*.cpp)
  if(NOT sources)
    return()
  endif()
  string(REPLACE "/" "_" name ${module})  # tools/evaluation -> zenea_tools_evaluation_tests
  set(target zenea_${name}_tests)
  add_executable(${target} ${sources} ${CMAKE_CURRENT_SOURCE_DIR}/test_support.cpp)
  target_include_directories(${target} PRIVATE ${PROJECT_SOURCE_DIR})
  target_link_libraries(${target} PRIVATE GTest::gtest_main GTest::gmock ${ARGN})
  target_compile_definitions(${target} PRIVATE
    ZENEA_SHARED_DATA_DIR="${ZENEA_SHARED_DATA_DIR}"
    ZENEA_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    ZENEA_BINARY_DIR="${PROJECT_BINARY_DIR}"
    ZENEA_CLI="$<TARGET_FILE:zenea>"
    ZENEA_VERSION="${PROJECT_VERSION}")
  if(module STREQUAL "tools" OR module STREQUAL "scenario")
    add_dependencies(${target} zenea)  # these suites run the real command line
  endif()
  zenea_target_defaults(${target})
  # ctest -j starts the costliest tests first (until it has timings of its own): the end-to-end
  # runs of the command line, up to minutes each under the sanitisers, start at once instead of
  # last, and the short unit tests fill the other core meanwhile.
  set(cost 0)
  if(module STREQUAL "scenario")
    set(cost 100)
  elseif(module STREQUAL "tools")
    set(cost 10)
  endif()
  if(ZENEA_TEST_SHARDS GREATER 0 AND NOT module STREQUAL "tools" AND NOT module STREQUAL "scenario")
    zenea_add_test_shards(${target} ${name})
  else()
    gtest_discover_tests(${target} DISCOVERY_MODE PRE_TEST DISCOVERY_TIMEOUT 60
                         PROPERTIES TIMEOUT 900 LABELS ${name} COST ${cost})
  endif()
endfunction()

# ZENEA_TEST_SHARDS: 0 (the default) registers each gtest test as a ctest test of its own, so that
# `ctest -R` picks one. N > 0 registers each unit-test suite (not the tools and scenario suites:
# end-to-end runs of the command line, left out of the sanitised run by name) as N ctest tests,
# each one gtest shard (GTEST_TOTAL_SHARDS, GTEST_SHARD_INDEX) run in one process: a test
# process that links the scenes starts in up to 0.15 s of CPU (0.3 s under the sanitizers: about
# 150 shared libraries' relocations, the sanitizers' set-up), more than most unit tests take.
# tools/test.sh sets it.
set(ZENEA_TEST_SHARDS 0 CACHE STRING "ctest tests per unit-test suite, one gtest shard each (0: one per gtest test)")
function(zenea_add_test_shards target name)
  foreach(shard RANGE 1 ${ZENEA_TEST_SHARDS})
    math(EXPR index "${shard} - 1")
    set(test ${target}.shard${shard}of${ZENEA_TEST_SHARDS})
    add_test(NAME ${test} COMMAND ${target})
    # COST: started after the scenario suite's long runs, before the tools suite's short ones.
    set_tests_properties(${test} PROPERTIES
      ENVIRONMENT "GTEST_TOTAL_SHARDS=${ZENEA_TEST_SHARDS};GTEST_SHARD_INDEX=${index}"
      TIMEOUT 900 LABELS ${name} COST 50)
  endforeach()
endfunction()

zenea_add_test_suite(sensor_model zenea::sensor)
zenea_add_test_suite(scenes zenea::scenes)
zenea_add_test_suite(sim zenea::sim zenea::scenes embree)
if(ZENEA_PULSE_DISPATCH)
  add_test(NAME sim.PulseCopiesDefineOnlyTheirEntries
           COMMAND ${CMAKE_COMMAND} -DNM=${CMAKE_NM}
                   "-DOBJECTS=${PROJECT_BINARY_DIR}/sim/pulse_avx2.o;${PROJECT_BINARY_DIR}/sim/pulse_avx512.o"
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/sim/pulse_copy_symbols.cmake)
  set_tests_properties(sim.PulseCopiesDefineOnlyTheirEntries PROPERTIES LABELS sim)
endif()
zenea_add_test_suite(mapping zenea::mapping ZeneaOpenCV::core ZeneaOpenCV::imgproc ZeneaOpenCV::imgcodecs)
zenea_add_test_suite(tools zenea_tools)
zenea_add_test_suite(tools/evaluation zenea::evaluation)
# The oracle's tests cast the mapping tests' synthetic revolutions.
target_sources(zenea_tools_evaluation_tests PRIVATE mapping/synthetic_revolution.cpp)
zenea_add_test_suite(scenario zenea::sensor zenea::mapping nlohmann_json::nlohmann_json)

# A real single-node Slurm started and stopped by the test itself (slurm-wlm and munge): a sweep
# submitted as a job array must report the same bytes as the local pool (docs/sweeps.md). Skipped
# (exit 77) without the daemons or root.
add_test(NAME SlurmSweep.ArrayReportEqualsTheLocalPools
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/slurm/slurm_sweep_test.sh $<TARGET_FILE:zenea>
                 ${PROJECT_SOURCE_DIR})
set_tests_properties(SlurmSweep.ArrayReportEqualsTheLocalPools PROPERTIES
                     LABELS slurm SKIP_RETURN_CODE 77 TIMEOUT 1200 COST 100)

# The pytest suites, run by Debian's interpreter (CMakeLists.txt): ROS bags read back with ROS's
# own python3-rosbag and `rosbag info` (docs/rosbag.md), and the Python package (docs/python.md)
# from the build's tools/python/.
function(zenea_add_pytest name label file)
  add_test(NAME ${name} COMMAND ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider
                                --basetemp=${PROJECT_BINARY_DIR}/test_scratch/${name} ${file})
  set_tests_properties(${name} PROPERTIES
    ENVIRONMENT "ZENEA_CLI=$<TARGET_FILE:zenea>;ZENEA_SOURCE_DIR=${PROJECT_SOURCE_DIR};PYTHONPATH=${PROJECT_BINARY_DIR}/tools/python"
    LABELS ${label} TIMEOUT 900 COST 100)
endfunction()
zenea_add_pytest(pytest.rosbag tools ${CMAKE_CURRENT_SOURCE_DIR}/tools/rosbag_test.py)
if(ZENEA_PYTHON)  # label python: the module is loaded into the interpreter, so not sanitised
  zenea_add_pytest(pytest.python python ${CMAKE_CURRENT_SOURCE_DIR}/python/zenea_test.py)
endif()

add_subdirectory(consumer)
if(ZENEA_BUILD_BENCHMARKS)
  add_subdirectory(benchmark)
endif()

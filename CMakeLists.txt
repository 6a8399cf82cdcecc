cmake_minimum_required(VERSION 3.22)
project(zenea VERSION 0.1.0 DESCRIPTION "Velodyne HDL-64E simulation and map building" LANGUAGES C CXX)

# A default only when the user chose none: never overrides an explicit choice.
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
# The static libraries need none of each other to compile: let make build them side by side.
set(CMAKE_OPTIMIZE_DEPENDENCIES ON)
list(APPEND CMAKE_MODULE_PATH ${PROJECT_SOURCE_DIR}/cmake)

option(ZENEA_WERROR "Treat warnings as errors (CI)" OFF)
option(ZENEA_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(ZENEA_BUILD_TESTS "Build the test suite" ON)
option(ZENEA_BUILD_BENCHMARKS "Build the Google Benchmark programs" ON)
# ZENEA_FUZZ: a sanitizer build (it implies ZENEA_SANITIZE) that also builds the libFuzzer targets
# of tests/fuzz, with the parsers they drive instrumented for libFuzzer's coverage
# (zenea_parser_sources) and the rest as in any sanitizer build, so that one build runs both the
# sanitised tests and the fuzz targets (needs clang).
option(ZENEA_FUZZ "Also build the libFuzzer targets (a sanitizer build; needs clang)" OFF)
if(ZENEA_FUZZ)
  set(ZENEA_SANITIZE ON)
endif()
# The Python package (tools/python/, pybind11); never in a sanitizer build: an interpreter that
# is not sanitised cannot load a sanitised module.
include(CMakeDependentOption)
cmake_dependent_option(ZENEA_PYTHON "Build the Python package (tools/python/, pybind11)" ON
                       "NOT ZENEA_SANITIZE" OFF)
# A unity build compiles each target's sources a few at a time in one unit, parsing the shared
# headers (Eigen, OpenCV, gtest, CLI11) once per unit instead of once per file: a full build
# takes far less CPU, a rebuild after editing one file recompiles its whole unit. tools/test.sh
# turns it on.
option(ZENEA_UNITY_BUILD "Unity build: each target in ZENEA_UNITY_BATCHES units" OFF)
set(ZENEA_UNITY_BATCHES 1 CACHE STRING "Unity units per target (zenea_target_defaults)")
set(CMAKE_UNITY_BUILD ${ZENEA_UNITY_BUILD})

# The build machine's whole instruction set (-march=native). Off by default: the binaries then
# run on any x86-64, and their outputs are the ones the docs quote. Still deterministic when on,
# but the wider vectorised code rounds a few results differently: captures, truth and
# trajectories differ from the portable build's in the last bits (~1e-16 relative; FMA
# contraction, which would change more, stays off).
option(ZENEA_NATIVE_ARCH "Compile for the build machine's CPU (-march=native)" OFF)
if(ZENEA_NATIVE_ARCH)
  add_compile_options(-march=native -ffp-contract=off)
endif()

# The simulator's per-pulse path (sim/pulse/) in copies for several instruction sets, the widest
# the CPU runs chosen at run time (sim/pulse_isa.hpp; the environment variable ZENEA_PULSE_ISA
# forces one): the portable x86-64 copy always, and with ZENEA_PULSE_DISPATCH (the default) AVX2
# and AVX-512 (x86-64-v4) copies too, faster per revolution with the same output bytes
# (docs/performance.md, "Simulator"). Everything else is built for any x86-64, so the binaries
# run on any x86-64 CPU. OFF: the portable copy only (a faster build). Not with ZENEA_NATIVE_ARCH
# (everything is built for the machine then), ZENEA_SANITIZE and ZENEA_FUZZ (its copies are not
# partly linked under the sanitizers) nor off x86-64.
option(ZENEA_PULSE_DISPATCH "The per-pulse path also for AVX2 and AVX-512, chosen at run time" ON)
if(ZENEA_PULSE_DISPATCH AND (ZENEA_NATIVE_ARCH OR ZENEA_SANITIZE OR ZENEA_FUZZ OR
                             NOT CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64"))
  set(ZENEA_PULSE_DISPATCH OFF)
endif()
if(ZENEA_PULSE_DISPATCH AND (NOT CMAKE_LINKER OR NOT CMAKE_OBJCOPY))
  message(FATAL_ERROR "ZENEA_PULSE_DISPATCH needs a linker (ld) and objcopy: binutils, or -DZENEA_PULSE_DISPATCH=OFF")
endif()
if(ZENEA_PULSE_DISPATCH)
  message(STATUS "zenea: the simulator's per-pulse path for portable x86-64, AVX2 and AVX-512, chosen at run time")
else()
  message(STATUS "zenea: the simulator's per-pulse path portable only (ZENEA_PULSE_DISPATCH OFF)")
endif()

include(ZeneaWarnings)
if(ZENEA_SANITIZE)
  # float-cast-overflow: part of clang's "undefined", not of GCC's (a NaN converted to int).
  add_compile_options(-fsanitize=address,undefined,float-cast-overflow -fno-omit-frame-pointer
                      -fno-sanitize-recover=undefined,float-cast-overflow)
  add_link_options(-fsanitize=address,undefined,float-cast-overflow)
endif()

include(GNUInstallDirs)
set(ZENEA_INSTALL_CMAKEDIR ${CMAKE_INSTALL_LIBDIR}/cmake/zenea)
set(ZENEA_INSTALL_INCLUDEDIR ${CMAKE_INSTALL_INCLUDEDIR}/zenea)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(yaml-cpp REQUIRED)
find_package(pugixml REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(PCAP REQUIRED IMPORTED_TARGET libpcap)
pkg_check_modules(XXHASH REQUIRED IMPORTED_TARGET libxxhash)
find_package(nlohmann_json 3 REQUIRED)

find_package(TBB REQUIRED)
find_package(embree 3 REQUIRED)
pkg_check_modules(BULLET REQUIRED IMPORTED_TARGET bullet)
pkg_check_modules(ZSTD REQUIRED IMPORTED_TARGET libzstd)
find_package(assimp REQUIRED)
find_package(ZeneaOpenCV REQUIRED)

add_subdirectory(sensor_model)
add_subdirectory(scenes)
add_subdirectory(sim)

find_package(CLI11 REQUIRED)
# Debian's interpreter: the Python package (tools/python/) is built for it, and the pytest suites
# use its numpy, pytest and rosbag modules (a pyenv or virtualenv python3 first on PATH has none).
if(NOT DEFINED Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python3_EXECUTABLE /usr/bin/python3)
endif()
set(zenea_python_components Interpreter)
if(ZENEA_PYTHON)
  list(APPEND zenea_python_components Development.Module)
endif()
find_package(Python3 3.9 REQUIRED COMPONENTS ${zenea_python_components})

add_subdirectory(mapping)
add_subdirectory(tools)

if(ZENEA_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(ZENEA_FUZZ)
  add_subdirectory(tests/fuzz)
endif()

include(CMakePackageConfigHelpers)
install(EXPORT zeneaTargets NAMESPACE zenea:: DESTINATION ${ZENEA_INSTALL_CMAKEDIR})
configure_package_config_file(cmake/zeneaConfig.cmake.in ${PROJECT_BINARY_DIR}/zeneaConfig.cmake
                              INSTALL_DESTINATION ${ZENEA_INSTALL_CMAKEDIR})
write_basic_package_version_file(${PROJECT_BINARY_DIR}/zeneaConfigVersion.cmake
                                 COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/zeneaConfig.cmake ${PROJECT_BINARY_DIR}/zeneaConfigVersion.cmake
              cmake/FindZeneaOpenCV.cmake cmake/FindZeneaRosbag.cmake
        DESTINATION ${ZENEA_INSTALL_CMAKEDIR})

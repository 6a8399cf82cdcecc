# cmake -DNM=nm -DOBJECTS="a.o;b.o" -P pulse_copy_symbols.cmake: each wider copy of the per-pulse
# path (cmake/ZeneaWarnings.cmake, zenea_pulse_path) defines one global symbol, its entry
# zenea_pulse_worker_<isa>: none of the inline functions it compiled for its instruction set can
# stand in for another object's.
foreach(object IN LISTS OBJECTS)
  execute_process(COMMAND ${NM} -g --defined-only ${object} OUTPUT_VARIABLE symbols
                  RESULT_VARIABLE status)
  if(NOT status EQUAL 0)
    message(FATAL_ERROR "${NM} failed on ${object}")
  endif()
  string(REGEX MATCH "pulse_([a-z0-9]+)\\.o$" name ${object})
  set(entry zenea_pulse_worker_${CMAKE_MATCH_1})
  string(REGEX REPLACE "[^\n]* ${entry}\n" "" others "${symbols}")
  if(NOT symbols MATCHES " ${entry}\n")
    message(FATAL_ERROR "${object} does not define its entry ${entry}:\n${symbols}")
  endif()
  if(NOT others STREQUAL "")
    message(FATAL_ERROR "${object} defines global symbols besides ${entry}:\n${others}")
  endif()
  message(STATUS "${object}: ${entry} only")
endforeach()

# Proves that an installed zenea is usable through find_package(zenea) by another project:
# install this build into a scratch prefix, then configure, build and run a tiny consumer, and
# import the installed Python package.
add_test(NAME consumer.find_package
         COMMAND ${CMAKE_COMMAND} -DBUILD_DIR=${PROJECT_BINARY_DIR}
                 -DCONSUMER_SOURCE=${CMAKE_CURRENT_SOURCE_DIR}/project
                 -DSCRATCH=${PROJECT_BINARY_DIR}/test_scratch/consumer
                 -DPYTHON=${Python3_EXECUTABLE} -DPYTHON_DIR=${ZENEA_PYTHON_INSTALL_DIR}
                 -DWITH_PYTHON=${ZENEA_PYTHON}
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/run_consumer.cmake)
set_tests_properties(consumer.find_package PROPERTIES TIMEOUT 600 LABELS consumer)

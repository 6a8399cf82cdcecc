# The Python package `zenea` (docs/python.md): one pybind11 extension module, _zenea, over the
# same library calls as the command line, and the package's __init__.py. The build tree's
# tools/python/ is importable as it is (PYTHONPATH=build/tools/python); `cmake --install` puts
# the package into ZENEA_PYTHON_INSTALL_DIR below the prefix.
find_package(pybind11 2.6 REQUIRED CONFIG)
pybind11_add_module(zenea_python MODULE zenea_module.cpp)
set_target_properties(zenea_python PROPERTIES OUTPUT_NAME _zenea
                      LIBRARY_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}/zenea)
target_link_libraries(zenea_python PRIVATE zenea_tools)
target_compile_definitions(zenea_python PRIVATE ZENEA_VERSION="${PROJECT_VERSION}")
zenea_target_defaults(zenea_python)
configure_file(__init__.py ${CMAKE_CURRENT_BINARY_DIR}/zenea/__init__.py COPYONLY)

set(ZENEA_PYTHON_INSTALL_DIR
    lib/python${Python3_VERSION_MAJOR}.${Python3_VERSION_MINOR}/dist-packages
    CACHE STRING "Where `cmake --install` puts the Python package, below the prefix")
install(TARGETS zenea_python LIBRARY DESTINATION ${ZENEA_PYTHON_INSTALL_DIR}/zenea)
install(FILES __init__.py DESTINATION ${ZENEA_PYTHON_INSTALL_DIR}/zenea)

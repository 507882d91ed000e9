# The Python package `offnet` (pybind11): python/offnet/ (pure Python) and the extension module
# offnet._offnet (python/src/: only the public API of liboffnet.so, checked like an app by
# scripts/check_layers.cmake). In the build tree the package is <build>/python/offnet (use it with
# PYTHONPATH=<build>/python); `cmake --install` puts it in
# <prefix>/lib/python3.X/site-packages/offnet, its RPATH pointing at the installed liboffnet.so.
set(OFFNET_PYTHON_INSTALL_DIR "lib/python${Python3_VERSION_MAJOR}.${Python3_VERSION_MINOR}/site-packages"
    CACHE STRING "Where `cmake --install` puts the Python package offnet (relative to the prefix)")
set(pkg ${CMAKE_CURRENT_BINARY_DIR}/offnet)

file(GLOB OFFNET_PYTHON_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
# NO_EXTRAS: no LTO or strip (a faster build; the binding is not where the time goes).
pybind11_add_module(_offnet MODULE NO_EXTRAS ${OFFNET_PYTHON_SOURCES})
target_link_libraries(_offnet PRIVATE offnet::offnet)
# offnet.__version__: the number `offnet --version` prints (the project's version).
target_compile_definitions(_offnet PRIVATE OFFNET_VERSION="${PROJECT_VERSION}")
add_dependencies(_offnet offnet_check_layers)
# From the installed package folder to the library and to the data (both under the prefix).
file(RELATIVE_PATH to_lib /prefix/${OFFNET_PYTHON_INSTALL_DIR}/offnet /prefix/${CMAKE_INSTALL_LIBDIR})
file(RELATIVE_PATH to_data /prefix/${OFFNET_PYTHON_INSTALL_DIR}/offnet /prefix/${CMAKE_INSTALL_DATADIR}/offnet/data)
set_target_properties(_offnet PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${pkg} INSTALL_RPATH "$ORIGIN/${to_lib}")

# The pure-Python files, copied next to the module (configure_file: a change re-copies them), and
# _paths.py saying where the bundled data is: the source tree's data/ here, share/offnet/data
# (relative to the package) when installed.
file(GLOB OFFNET_PYTHON_FILES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/offnet/*.py)
foreach(f ${OFFNET_PYTHON_FILES})
  get_filename_component(name ${f} NAME)
  configure_file(${f} ${pkg}/${name} COPYONLY)
endforeach()
set(OFFNET_DATA_DIR ${CMAKE_SOURCE_DIR}/data)
configure_file(offnet/_paths.py.in ${pkg}/_paths.py @ONLY)
set(OFFNET_DATA_DIR ${to_data})
configure_file(offnet/_paths.py.in ${CMAKE_CURRENT_BINARY_DIR}/install/_paths.py @ONLY)

install(TARGETS _offnet LIBRARY DESTINATION ${OFFNET_PYTHON_INSTALL_DIR}/offnet)
install(FILES ${OFFNET_PYTHON_FILES} ${CMAKE_CURRENT_BINARY_DIR}/install/_paths.py
        DESTINATION ${OFFNET_PYTHON_INSTALL_DIR}/offnet)

# pytest against the build tree and the offnet CLI (bit-for-bit comparisons), validation layers
# on (conftest.py fails a test on any message). -p no:cacheprovider: nothing written to the source tree.
if(OFFNET_BUILD_TESTS)
  add_test(NAME PythonPackage
    COMMAND ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/tests)
  set_tests_properties(PythonPackage PROPERTIES LABELS python TIMEOUT 1800 ENVIRONMENT
    "PYTHONPATH=${CMAKE_CURRENT_BINARY_DIR};OFFNET_CLI=$<TARGET_FILE:offnet_cli>;OFFNET_VALIDATE=1;OFFNET_PYTHON_SCRATCH=${CMAKE_CURRENT_BINARY_DIR}/test-scratch")
endif()

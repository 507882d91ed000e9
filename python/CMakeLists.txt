# The Python package `offnet` (pybind11): python/offnet/ (pure Python) and the extension module
# offnet._offnet (python/src/: only the public API of liboffnet.so, checked like an app by
# cmake/check_layers.cmake). In the build tree the package is <build>/python/offnet (use it with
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
# The pure-Python files and the stubs, copied next to the module (configure_file: a change
# re-copies them), and _paths.py saying where the bundled data is: the source tree's data/ here,
# relative to the package where it is installed.
file(GLOB OFFNET_PYTHON_FILES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/offnet/*.py
     ${CMAKE_CURRENT_SOURCE_DIR}/offnet/*.pyi ${CMAKE_CURRENT_SOURCE_DIR}/offnet/py.typed)
foreach(f ${OFFNET_PYTHON_FILES})
  get_filename_component(name ${f} NAME)
  configure_file(${f} ${pkg}/${name} COPYONLY)
endforeach()
set(OFFNET_DATA_DIR ${CMAKE_SOURCE_DIR}/data)
configure_file(offnet/_paths.py.in ${pkg}/_paths.py @ONLY)

# The package installed at <prefix>/<dest>/offnet under one install COMPONENT, its _paths.py
# pointing at `data_dir` (relative to the package). The module's RPATH lists $ORIGIN/<to lib> of
# every destination (the same "../../.." for site-packages and dist-packages) and $ORIGIN (the
# wheel, where liboffnet.so.0 sits beside it).
set(OFFNET_PYTHON_RPATH "")
function(offnet_install_python_package dest data_dir component)
  set(OFFNET_DATA_DIR ${data_dir})
  configure_file(offnet/_paths.py.in ${CMAKE_CURRENT_BINARY_DIR}/${component}/_paths.py @ONLY)
  install(TARGETS _offnet LIBRARY DESTINATION ${dest}/offnet COMPONENT ${component} ${ARGN})
  install(FILES ${OFFNET_PYTHON_FILES} ${CMAKE_CURRENT_BINARY_DIR}/${component}/_paths.py
          DESTINATION ${dest}/offnet COMPONENT ${component} ${ARGN})
endfunction()
function(offnet_relative_to_package dest target out)
  file(RELATIVE_PATH rel /prefix/${dest}/offnet /prefix/${target})
  set(${out} ${rel} PARENT_SCOPE)
endfunction()

# `cmake --install`: <prefix>/lib/python3.X/site-packages, beside <prefix>/lib and share/offnet/data.
offnet_relative_to_package(${OFFNET_PYTHON_INSTALL_DIR} ${CMAKE_INSTALL_LIBDIR} to_lib)
offnet_relative_to_package(${OFFNET_PYTHON_INSTALL_DIR} ${CMAKE_INSTALL_DATADIR}/offnet/data to_data)
list(APPEND OFFNET_PYTHON_RPATH "$ORIGIN/${to_lib}")
offnet_install_python_package(${OFFNET_PYTHON_INSTALL_DIR} ${to_data} python)

# The Debian package python3-offnet (CPack): Debian's /usr/lib/python3/dist-packages, the data
# in the offnet package's /usr/share/offnet/data.
set(OFFNET_DEBIAN_PYTHON_DIR lib/python3/dist-packages)
offnet_relative_to_package(${OFFNET_DEBIAN_PYTHON_DIR} ${CMAKE_INSTALL_LIBDIR} to_lib)
offnet_relative_to_package(${OFFNET_DEBIAN_PYTHON_DIR} ${CMAKE_INSTALL_DATADIR}/offnet/data to_data)
list(APPEND OFFNET_PYTHON_RPATH "$ORIGIN/${to_lib}")
offnet_install_python_package(${OFFNET_DEBIAN_PYTHON_DIR} ${to_data} python_deb EXCLUDE_FROM_ALL)

# The wheel's tree (setup.py: `cmake --install BUILD --component python_wheel`): the package with
# liboffnet.so.0 and the bundled data inside it, so that it works wherever pip puts it.
offnet_install_python_package(. data python_wheel EXCLUDE_FROM_ALL)
install(TARGETS offnet LIBRARY DESTINATION offnet NAMELINK_SKIP COMPONENT python_wheel EXCLUDE_FROM_ALL)
install(DIRECTORY ${CMAKE_SOURCE_DIR}/data/ DESTINATION offnet/data COMPONENT python_wheel EXCLUDE_FROM_ALL)
list(APPEND OFFNET_PYTHON_RPATH "$ORIGIN")

list(REMOVE_DUPLICATES OFFNET_PYTHON_RPATH)
set_target_properties(_offnet PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${pkg} INSTALL_RPATH "${OFFNET_PYTHON_RPATH}")

# pytest against the build tree and the offnet CLI (bit-for-bit comparisons), validation layers
# on (conftest.py fails a test on any message). -p no:cacheprovider: nothing written to the source tree.
if(OFFNET_BUILD_TESTS)
  add_test(NAME PythonPackage
    COMMAND ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/tests)
  set_tests_properties(PythonPackage PROPERTIES LABELS python TIMEOUT 1800 ENVIRONMENT
    "PYTHONPATH=${CMAKE_CURRENT_BINARY_DIR};OFFNET_CLI=$<TARGET_FILE:offnet_cli>;OFFNET_VALIDATE=1;OFFNET_PYTHON_SCRATCH=${CMAKE_CURRENT_BINARY_DIR}/test-scratch")
endif()

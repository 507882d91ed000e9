cmake_minimum_required(VERSION 3.20)
project(offnet VERSION 0.1.0 LANGUAGES CXX)

# offnet-vk: OFF-Net freespace detection as Vulkan compute shaders, checked against a CPU reference.
# Layout: shaders/ (GLSL, compiled to SPIR-V here and embedded), host/ (Vulkan runtime + op
# dispatchers), core/ (tensors, errors), reference/ (CPU reference ops, readers, metrics), model/
# (the networks), apps/ (the offnet CLI), tests/.

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)  # for clang-tidy (scripts/ci/lint.sh)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(OFFNET_BUILD_TESTS "Build the GoogleTest suite" ON)
option(OFFNET_SANITIZE "Build with AddressSanitizer + UndefinedBehaviorSanitizer" OFF)
option(OFFNET_TSAN "Build with ThreadSanitizer (scripts/ci/tsan.sh)" OFF)
option(OFFNET_WERROR "Warnings are errors (CI builds: scripts/test.sh)" OFF)
# The Python package (python/): on by default where pybind11 and Python's headers are found, off
# under the sanitizers (an instrumented extension cannot load into an uninstrumented python).
# Debian's pybind11, numpy and pytest belong to /usr/bin/python3: prefer it to a python that
# comes first on PATH (a pyenv shim) without them.
if(NOT DEFINED Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python3_EXECUTABLE /usr/bin/python3)
endif()
find_package(Python3 COMPONENTS Interpreter Development.Module QUIET)
if(Python3_FOUND)
  find_package(pybind11 CONFIG QUIET)
endif()
set(OFFNET_PYTHON_DEFAULT ${pybind11_FOUND})
if(OFFNET_SANITIZE OR OFFNET_TSAN)
  set(OFFNET_PYTHON_DEFAULT OFF)
endif()
option(OFFNET_PYTHON "Build the Python package offnet (python/; needs pybind11)" ${OFFNET_PYTHON_DEFAULT})

if(OFFNET_SANITIZE AND OFFNET_TSAN)
  message(FATAL_ERROR "OFFNET_SANITIZE and OFFNET_TSAN cannot be combined (ASan and TSan exclude each other)")
endif()
if(OFFNET_SANITIZE)
  # -g1 (line tables) after the build type's -g: reports keep file:line stacks, and the build, which
  # CI runs from scratch, compiles and links faster than with full debug information.
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined -g1)
  add_link_options(-fsanitize=address,undefined)
endif()
if(OFFNET_TSAN)
  # -O1 and -g1 after the build type's flags (the last -O and -g win): fast enough, with file:line stacks.
  add_compile_options(-fsanitize=thread -g1 -O1)
  add_link_options(-fsanitize=thread)
endif()
add_compile_options(-Wall -Wextra -Wno-missing-field-initializers)
if(OFFNET_WERROR)
  add_compile_options(-Werror)
endif()

find_package(Vulkan REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)
find_package(PkgConfig REQUIRED)
pkg_check_modules(LIBZIP REQUIRED IMPORTED_TARGET libzip)
pkg_check_modules(QHULL_R REQUIRED IMPORTED_TARGET qhull_r)  # libqhull-dev: Delaunay, as SciPy
find_package(Threads REQUIRED)
find_package(nlohmann_json 3.2 REQUIRED)
find_package(yaml-cpp REQUIRED)  # libyaml-cpp-dev: ROS camera_info YAML (reference/io/camera_yaml.cpp)  # nlohmann-json3-dev: every JSON the tool writes and reads
# The git revision that `offnet --version` and every report print: read at every build (not at
# configure time, which a later commit would leave stale) into generated/offnet_git_revision.h.
set(OFFNET_GIT_REVISION_HEADER ${CMAKE_BINARY_DIR}/generated/offnet_git_revision.h)
add_custom_target(offnet_git_revision
  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${CMAKE_SOURCE_DIR} -DOUT=${OFFNET_GIT_REVISION_HEADER}
          -P ${CMAKE_SOURCE_DIR}/cmake/git_revision.cmake
  BYPRODUCTS ${OFFNET_GIT_REVISION_HEADER}
  COMMENT "git revision for offnet --version" VERBATIM)
find_program(GLSLANG_VALIDATOR glslangValidator REQUIRED)

include(cmake/shaders.cmake)
offnet_compile_shaders(offnet_shaders)

# ---- the layers: each may use only the ones above it in this list ----
# One top-level folder per layer:
#   core       core/: Tensor, .npy, half floats, errors, atomic file output. No Vulkan.
#   reference  reference/ (ops/, io/, eval/, geometric/): the CPU reference of every op and of the
#              sensor pipeline, the checkpoint/calib/scan/image readers, the metrics. No Vulkan.
#   engine     host/ (host/vk: one RAII class per Vulkan object; host/ops: one dispatcher per
#              shader) and the embedded SPIR-V.
#   library    model/ (net/, offnet/, blocks/, sne_roadseg/, fusenet/): the
#              networks, the frame pipeline, validate; liboffnet.so, whose public API is
#              include/offnet/ (everything else is hidden).
# Enforced three ways: cmake/check_layers.cmake fails the build on an include that goes down the
# list (or into host/ or model/ from a public header or an app); the layer link checks below link
# core + reference without Vulkan, and + engine without the library; apps see only include/offnet
# and link only the shared library. docs/architecture.md has the rules.
set(OFFNET_INTERNAL_INCLUDES ${CMAKE_SOURCE_DIR} ${CMAKE_SOURCE_DIR}/shaders ${CMAKE_SOURCE_DIR}/shaders/include
    ${OFFNET_SHADER_INCLUDE_DIR})
function(offnet_layer name)
  cmake_parse_arguments(L "" "" "DIRS;SOURCES;DEPS" ${ARGN})
  set(srcs ${L_SOURCES})
  foreach(d ${L_DIRS})
    file(GLOB_RECURSE found CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/${d}/*.cpp)
    list(APPEND srcs ${found})
  endforeach()
  add_library(${name} OBJECT ${srcs})
  target_include_directories(${name}
    PUBLIC $<BUILD_INTERFACE:${CMAKE_SOURCE_DIR}/include> PRIVATE ${OFFNET_INTERNAL_INCLUDES})
  target_link_libraries(${name} PUBLIC ${L_DEPS})
  target_compile_definitions(${name} PRIVATE EIGEN_DONT_PARALLELIZE=0)
  set_target_properties(${name} PROPERTIES CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)
  add_dependencies(${name} offnet_check_layers)
endfunction()

file(GLOB_RECURSE OFFNET_LAYERED_FILES CONFIGURE_DEPENDS
  ${CMAKE_SOURCE_DIR}/core/*.cpp ${CMAKE_SOURCE_DIR}/core/*.hpp ${CMAKE_SOURCE_DIR}/reference/*.cpp
  ${CMAKE_SOURCE_DIR}/reference/*.hpp ${CMAKE_SOURCE_DIR}/model/*.cpp ${CMAKE_SOURCE_DIR}/model/*.hpp ${CMAKE_SOURCE_DIR}/host/*.cpp
  ${CMAKE_SOURCE_DIR}/host/*.hpp ${CMAKE_SOURCE_DIR}/include/offnet/*.hpp ${CMAKE_SOURCE_DIR}/apps/*.cpp
  ${CMAKE_SOURCE_DIR}/apps/*.hpp ${CMAKE_SOURCE_DIR}/python/src/*.cpp ${CMAKE_SOURCE_DIR}/python/src/*.hpp)
add_custom_command(OUTPUT ${CMAKE_BINARY_DIR}/check_layers.stamp
  COMMAND ${CMAKE_COMMAND} -DROOT=${CMAKE_SOURCE_DIR} -DSTAMP=${CMAKE_BINARY_DIR}/check_layers.stamp
          -P ${CMAKE_SOURCE_DIR}/cmake/check_layers.cmake
  DEPENDS ${OFFNET_LAYERED_FILES} ${CMAKE_SOURCE_DIR}/cmake/check_layers.cmake
  COMMENT "Checking the layers' includes (cmake/check_layers.cmake)" VERBATIM)
add_custom_target(offnet_check_layers DEPENDS ${CMAKE_BINARY_DIR}/check_layers.stamp)

offnet_layer(offnet_core DIRS core DEPS Threads::Threads)
offnet_layer(offnet_reference DIRS reference
  DEPS offnet_core Eigen3::Eigen ${OpenCV_LIBS} PkgConfig::LIBZIP PkgConfig::QHULL_R yaml-cpp
  nlohmann_json::nlohmann_json)
offnet_layer(offnet_engine DIRS host SOURCES ${OFFNET_SHADER_REGISTRY} DEPS offnet_reference Vulkan::Vulkan)
add_dependencies(offnet_engine offnet_shaders)
offnet_layer(offnet_library DIRS model
  DEPS offnet_engine)
set(OFFNET_LAYERS offnet_core offnet_reference offnet_engine offnet_library)

# The layer link checks: every object of the lower layers linked into a program, so a call into
# a layer above (or into Vulkan, for core + reference) is an undefined symbol: a build error.
add_executable(offnet_layer_check_reference cmake/layer_check_main.cpp)
target_link_libraries(offnet_layer_check_reference PRIVATE offnet_core offnet_reference)
add_executable(offnet_layer_check_engine cmake/layer_check_main.cpp)
target_link_libraries(offnet_layer_check_engine PRIVATE offnet_core offnet_reference offnet_engine)
foreach(check offnet_layer_check_reference offnet_layer_check_engine)
  target_link_options(${check} PRIVATE -Wl,--no-undefined)
endforeach()

# The public library: all four layers, only include/offnet's declarations exported.
add_library(offnet SHARED)
add_library(offnet::offnet ALIAS offnet)
target_link_libraries(offnet PRIVATE ${OFFNET_LAYERS})
target_include_directories(offnet PUBLIC $<BUILD_INTERFACE:${CMAKE_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>)
# (Not under the sanitizers: a shared library leaves their runtime's symbols to the executable.)
if(NOT OFFNET_SANITIZE AND NOT OFFNET_TSAN)
  target_link_options(offnet PRIVATE -Wl,--no-undefined)
endif()
set_target_properties(offnet PROPERTIES VERSION ${PROJECT_VERSION} SOVERSION 0 LINKER_LANGUAGE CXX)
# The same objects as one static archive, for the tests (they test internal ops and classes).
add_library(offnet_internal STATIC)
target_link_libraries(offnet_internal PUBLIC ${OFFNET_LAYERS})
target_include_directories(offnet_internal PUBLIC ${OFFNET_INTERNAL_INCLUDES})
set_target_properties(offnet_internal PROPERTIES LINKER_LANGUAGE CXX)

file(GLOB OFFNET_APP_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/apps/*.cpp)
add_executable(offnet_cli ${OFFNET_APP_SOURCES})
add_dependencies(offnet_cli offnet_check_layers offnet_git_revision)
target_include_directories(offnet_cli PRIVATE ${CMAKE_BINARY_DIR}/generated)
set_target_properties(offnet_cli PROPERTIES OUTPUT_NAME offnet)
# Only the public library and its headers: an app including host/ or model/ does not compile.
target_link_libraries(offnet_cli PRIVATE offnet::offnet nlohmann_json::nlohmann_json)
target_compile_definitions(offnet_cli PRIVATE OFFNET_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
  OFFNET_VERSION="${PROJECT_VERSION}")

# ---- install + CMake package (find_package(offnet) from another project) ----
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)
set_target_properties(offnet_cli PROPERTIES INSTALL_RPATH "$ORIGIN/../${CMAKE_INSTALL_LIBDIR}")
# Install components, one per Debian package (below): runtime (liboffnet0), tool (offnet), dev
# (liboffnet-dev), python (python/CMakeLists.txt; python3-offnet is its python_deb copy).
install(TARGETS offnet EXPORT offnetTargets
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR} COMPONENT runtime NAMELINK_COMPONENT dev
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} COMPONENT dev)
install(TARGETS offnet_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR} COMPONENT tool)
install(DIRECTORY include/offnet DESTINATION ${CMAKE_INSTALL_INCLUDEDIR} COMPONENT dev)
# The bundled frames (demo, validate, bench, the Python package's offnet.data_dir()) and the
# scripts the tool runs (bench --compare-torch), found beside the binary (apps/app_common.cpp).
install(DIRECTORY data/ DESTINATION ${CMAKE_INSTALL_DATADIR}/offnet/data COMPONENT tool)
# scripts/ keeps its folders there: bench_torch.py imports the models from ../torch_models.
install(PROGRAMS scripts/bench/bench_torch.py DESTINATION ${CMAKE_INSTALL_DATADIR}/offnet/scripts/bench COMPONENT tool)
install(FILES scripts/torch_models/torch_offnet.py scripts/torch_models/torch_sne_roadseg.py
        scripts/torch_models/torch_fusenet.py scripts/torch_models/bn_calibration.py
        DESTINATION ${CMAKE_INSTALL_DATADIR}/offnet/scripts/torch_models COMPONENT tool)
install(PROGRAMS scripts/golden/make_synthetic_orfd.py scripts/golden/orfd_metrics.py
        DESTINATION ${CMAKE_INSTALL_DATADIR}/offnet/scripts/golden COMPONENT tool)
# Shell completion and a man page made from the tool's own --help (help2man, when installed).
install(FILES scripts/completion/offnet.bash DESTINATION ${CMAKE_INSTALL_DATADIR}/bash-completion/completions
        RENAME offnet COMPONENT tool)
find_program(HELP2MAN help2man)
if(HELP2MAN)
  add_custom_command(OUTPUT ${CMAKE_BINARY_DIR}/offnet.1
    COMMAND ${CMAKE_SOURCE_DIR}/scripts/ci/make_man.sh $<TARGET_FILE:offnet_cli> ${CMAKE_BINARY_DIR}/offnet.1
    DEPENDS offnet_cli ${CMAKE_SOURCE_DIR}/scripts/ci/make_man.sh COMMENT "Man page offnet.1 (help2man)" VERBATIM)
  add_custom_target(offnet_man ALL DEPENDS ${CMAKE_BINARY_DIR}/offnet.1)
  install(FILES ${CMAKE_BINARY_DIR}/offnet.1 DESTINATION ${CMAKE_INSTALL_MANDIR}/man1 COMPONENT tool)
else()
  message(STATUS "help2man not found: no man page (Debian: apt-get install help2man)")
endif()
# pkg-config beside the CMake package: `pkg-config --cflags --libs offnet`.
configure_file(cmake/offnet.pc.in ${CMAKE_BINARY_DIR}/offnet.pc @ONLY)
install(FILES ${CMAKE_BINARY_DIR}/offnet.pc DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig COMPONENT dev)
install(EXPORT offnetTargets NAMESPACE offnet:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/offnet COMPONENT dev)
configure_package_config_file(cmake/offnetConfig.cmake.in ${CMAKE_BINARY_DIR}/offnetConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/offnet)
write_basic_package_version_file(${CMAKE_BINARY_DIR}/offnetConfigVersion.cmake COMPATIBILITY SameMajorVersion)
install(FILES ${CMAKE_BINARY_DIR}/offnetConfig.cmake ${CMAKE_BINARY_DIR}/offnetConfigVersion.cmake
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/offnet COMPONENT dev)

# Debian packages as Debian ships a library (`scripts/ci/package.sh`, or `cmake --build B --target
# package` in a build configured with -DOFFNET_BUILD_TESTS=OFF):
#   liboffnet0      the shared library (runtime), its Vulkan, OpenCV, ... packages from dpkg-shlibdeps;
#   offnet          the tool, its bundled data, scripts, man page and bash completion;
#   liboffnet-dev   headers, the .so link, CMake package and pkg-config file;
#   python3-offnet  the Python package on Debian's /usr/lib/python3/dist-packages.
# Each depends on liboffnet0 of the same version (component DEPENDS).
set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME offnet)
set(CPACK_PACKAGE_CONTACT "offnet-vk developers")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "Off-road freespace detection (OFF-Net, SNE-RoadSeg, FuseNet) on any Vulkan device")
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
set(CPACK_DEB_COMPONENT_INSTALL ON)
set(CPACK_DEBIAN_ENABLE_COMPONENT_DEPENDS ON)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_SECTION science)
set(CPACK_COMPONENTS_ALL runtime tool dev)
set(CPACK_DEBIAN_RUNTIME_PACKAGE_NAME liboffnet0)
set(CPACK_DEBIAN_RUNTIME_PACKAGE_SECTION libs)
set(CPACK_COMPONENT_RUNTIME_DESCRIPTION "offnet-vk runtime library: freespace networks as Vulkan compute shaders")
# The library's shared libraries' packages from dpkg-shlibdeps; a Vulkan driver on top (lavapipe
# or a GPU's). The tool and the module link only liboffnet0 and the C/C++ runtime it pulls in.
set(CPACK_DEBIAN_RUNTIME_PACKAGE_SHLIBDEPS ON)
set(CPACK_DEBIAN_RUNTIME_PACKAGE_DEPENDS "mesa-vulkan-drivers | vulkan-icd")
set(CPACK_DEBIAN_RUNTIME_PACKAGE_SUGGESTS "vulkan-validationlayers")
set(CPACK_DEBIAN_TOOL_PACKAGE_NAME offnet)
set(CPACK_COMPONENT_TOOL_DESCRIPTION "offnet: off-road freespace detection from LiDAR and camera on any Vulkan device")
set(CPACK_COMPONENT_TOOL_DEPENDS runtime)
set(CPACK_DEBIAN_TOOL_PACKAGE_SUGGESTS "python3, python3-numpy, python3-torch")
set(CPACK_DEBIAN_DEV_PACKAGE_NAME liboffnet-dev)
set(CPACK_DEBIAN_DEV_PACKAGE_SECTION libdevel)
set(CPACK_COMPONENT_DEV_DESCRIPTION "offnet-vk development files: headers, CMake package, pkg-config file")
set(CPACK_COMPONENT_DEV_DEPENDS runtime)
if(OFFNET_PYTHON)
  list(APPEND CPACK_COMPONENTS_ALL python_deb)
  set(CPACK_DEBIAN_PYTHON_DEB_PACKAGE_NAME python3-offnet)
  set(CPACK_DEBIAN_PYTHON_DEB_PACKAGE_SECTION python)
  set(CPACK_COMPONENT_PYTHON_DEB_DESCRIPTION "offnet-vk from Python: freespace detection, numpy in and out")
  set(CPACK_COMPONENT_PYTHON_DEB_DEPENDS runtime)
  set(CPACK_DEBIAN_PYTHON_DEB_PACKAGE_DEPENDS "python3, python3-numpy")
  set(CPACK_DEBIAN_PYTHON_DEB_PACKAGE_RECOMMENDS "offnet")  # offnet.data_dir(): the bundled frames
endif()
include(CPack)

if(OFFNET_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(OFFNET_PYTHON)
  if(OFFNET_SANITIZE OR OFFNET_TSAN)
    message(FATAL_ERROR "OFFNET_PYTHON cannot be combined with OFFNET_SANITIZE or OFFNET_TSAN")
  endif()
  if(NOT pybind11_FOUND)
    message(FATAL_ERROR "OFFNET_PYTHON is on but pybind11 (pybind11-dev) or Python's headers were not found")
  endif()
  add_subdirectory(python)
endif()

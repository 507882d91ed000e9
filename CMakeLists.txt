cmake_minimum_required(VERSION 3.20)
project(offnet VERSION 0.1.0 LANGUAGES CXX)

# offnet-vk: OFF-Net freespace detection as Vulkan compute shaders, checked against a CPU reference.
# Layout: shaders/ (GLSL, compiled to SPIR-V here and embedded), host/ (Vulkan runtime + op
# dispatchers), model/ (CPU reference ops, network, readers), apps/ (the offnet CLI), tests/.

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(OFFNET_BUILD_TESTS "Build the GoogleTest suite" ON)
option(OFFNET_SANITIZE "Build with AddressSanitizer + UndefinedBehaviorSanitizer" OFF)
option(OFFNET_TSAN "Build with ThreadSanitizer (scripts/tsan.sh)" OFF)

if(OFFNET_SANITIZE AND OFFNET_TSAN)
  message(FATAL_ERROR "OFFNET_SANITIZE and OFFNET_TSAN cannot be combined (ASan and TSan exclude each other)")
endif()
if(OFFNET_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()
if(OFFNET_TSAN)
  # -O1 after the build type's flags (the last -O wins): fast enough, with usable stacks.
  add_compile_options(-fsanitize=thread -g -O1)
  add_link_options(-fsanitize=thread)
endif()
add_compile_options(-Wall -Wextra -Wno-missing-field-initializers)

find_package(Vulkan REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)
find_package(PkgConfig REQUIRED)
pkg_check_modules(LIBZIP REQUIRED IMPORTED_TARGET libzip)
pkg_check_modules(QHULL_R REQUIRED IMPORTED_TARGET qhull_r)  # libqhull-dev: Delaunay, as SciPy
find_package(Threads REQUIRED)
find_program(GLSLANG_VALIDATOR glslangValidator REQUIRED)

include(cmake/shaders.cmake)
offnet_compile_shaders(offnet_shaders)

file(GLOB_RECURSE OFFNET_SOURCES CONFIGURE_DEPENDS
  ${CMAKE_SOURCE_DIR}/host/*.cpp ${CMAKE_SOURCE_DIR}/model/*.cpp)
add_library(offnet SHARED ${OFFNET_SOURCES} ${OFFNET_SHADER_REGISTRY})
add_library(offnet::offnet ALIAS offnet)
add_dependencies(offnet offnet_shaders)
target_include_directories(offnet
  PUBLIC $<BUILD_INTERFACE:${CMAKE_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>
  PRIVATE ${CMAKE_SOURCE_DIR} ${CMAKE_SOURCE_DIR}/shaders ${CMAKE_SOURCE_DIR}/shaders/include ${OFFNET_SHADER_INCLUDE_DIR})
target_link_libraries(offnet PRIVATE Vulkan::Vulkan Eigen3::Eigen ${OpenCV_LIBS} PkgConfig::LIBZIP PkgConfig::QHULL_R Threads::Threads)
target_compile_definitions(offnet PRIVATE EIGEN_DONT_PARALLELIZE=0)
set_target_properties(offnet PROPERTIES VERSION ${PROJECT_VERSION} SOVERSION 0)

file(GLOB OFFNET_APP_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/apps/*.cpp)
add_executable(offnet_cli ${OFFNET_APP_SOURCES})
set_target_properties(offnet_cli PROPERTIES OUTPUT_NAME offnet)
target_link_libraries(offnet_cli PRIVATE offnet::offnet)
target_include_directories(offnet_cli PRIVATE ${CMAKE_SOURCE_DIR} ${CMAKE_SOURCE_DIR}/shaders/include)
target_link_libraries(offnet_cli PRIVATE Vulkan::Vulkan)
target_compile_definitions(offnet_cli PRIVATE OFFNET_SOURCE_DIR="${CMAKE_SOURCE_DIR}")

# ---- install + CMake package (find_package(offnet) from another project) ----
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)
set_target_properties(offnet_cli PROPERTIES INSTALL_RPATH "$ORIGIN/../${CMAKE_INSTALL_LIBDIR}")
install(TARGETS offnet EXPORT offnetTargets
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR} ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(TARGETS offnet_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY include/offnet DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(EXPORT offnetTargets NAMESPACE offnet:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/offnet)
configure_package_config_file(cmake/offnetConfig.cmake.in ${CMAKE_BINARY_DIR}/offnetConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/offnet)
write_basic_package_version_file(${CMAKE_BINARY_DIR}/offnetConfigVersion.cmake COMPATIBILITY SameMajorVersion)
install(FILES ${CMAKE_BINARY_DIR}/offnetConfig.cmake ${CMAKE_BINARY_DIR}/offnetConfigVersion.cmake
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/offnet)

if(OFFNET_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()

cmake_minimum_required(VERSION 3.20)
project(offnet_fuzz LANGUAGES C CXX)

# libFuzzer targets for offnet-vk's file parsers (issue 13 item 6). A standalone project that
# compiles only the parser sources, with clang's fuzzer + ASan + UBSan instrumentation:
#   cmake -S fuzz -B build-fuzz -DCMAKE_CXX_COMPILER=clang++-14 -DCMAKE_C_COMPILER=clang-14
# scripts/ci/fuzz.sh configures, builds and runs them.

if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "the fuzz targets need clang (libFuzzer): configure with -DCMAKE_CXX_COMPILER=clang++-14")
endif()
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
# No build type needed: FUZZ_COMPILE_FLAGS sets -g -O1 and leaves assert() on (no NDEBUG).

get_filename_component(OFFNET_ROOT ${CMAKE_CURRENT_SOURCE_DIR}/.. ABSOLUTE)

find_package(PkgConfig REQUIRED)
pkg_check_modules(LIBZIP REQUIRED IMPORTED_TARGET libzip)

set(FUZZ_SANITIZERS address,undefined)
set(FUZZ_COMPILE_FLAGS -fsanitize=fuzzer-no-link,${FUZZ_SANITIZERS} -fno-sanitize-recover=undefined
    -fno-omit-frame-pointer -g -O1)

# Every parser, and only what they need to link (no Vulkan, shaders, OpenCV or Eigen).
add_library(offnet_parsers STATIC
  ${OFFNET_ROOT}/core/file_io.cpp  # require_input_file, used by the readers
  ${OFFNET_ROOT}/core/printable.cpp  # printable(), for names from a file in messages
  ${OFFNET_ROOT}/core/tensor.cpp
  ${OFFNET_ROOT}/reference/io/calib.cpp
  ${OFFNET_ROOT}/reference/io/checkpoint_legacy.cpp
  ${OFFNET_ROOT}/reference/io/checkpoint_torch.cpp
  ${OFFNET_ROOT}/reference/io/json_reader.cpp
  ${OFFNET_ROOT}/reference/io/lidar.cpp
  ${OFFNET_ROOT}/reference/io/point_cloud_files.cpp
  ${OFFNET_ROOT}/reference/io/rigid_transform.cpp  # the calib readers' rotation check
  ${OFFNET_ROOT}/reference/io/camera_yaml.cpp
  ${OFFNET_ROOT}/reference/io/pickle_reader.cpp
  ${OFFNET_ROOT}/reference/io/safetensors.cpp
  ${OFFNET_ROOT}/reference/io/state_dict.cpp
  ${OFFNET_ROOT}/reference/io/zip_archive.cpp)
target_include_directories(offnet_parsers PUBLIC ${OFFNET_ROOT}/include ${OFFNET_ROOT})
target_compile_options(offnet_parsers PUBLIC ${FUZZ_COMPILE_FLAGS})
find_package(yaml-cpp REQUIRED)
find_package(nlohmann_json 3.2 REQUIRED)
target_link_libraries(offnet_parsers PUBLIC PkgConfig::LIBZIP yaml-cpp nlohmann_json::nlohmann_json)

# The tool's own readers of what runs write (apps/): the JSONL records and the eval report that
# `merge` and `--resume` read back, and the portability report that `validate --compare` reads. The revision header the build generates is a constant here.
find_package(OpenCV REQUIRED COMPONENTS core imgproc)  # reference/eval/metrics.cpp resizes labels
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/generated/offnet_git_revision.h "#define OFFNET_GIT_REVISION \"fuzz\"\n")
add_library(offnet_app_readers STATIC
  ${OFFNET_ROOT}/apps/eval_records.cpp
  ${OFFNET_ROOT}/apps/eval_report.cpp
  ${OFFNET_ROOT}/apps/report_json.cpp  # tool_json(), in a run header
  ${OFFNET_ROOT}/apps/portability_report.cpp  # validate's report: reader, --compare and the page
  ${OFFNET_ROOT}/apps/portability_compare.cpp
  ${OFFNET_ROOT}/apps/portability_html.cpp
  ${OFFNET_ROOT}/reference/eval/metrics.cpp)
target_include_directories(offnet_app_readers PUBLIC ${OFFNET_ROOT}/apps ${CMAKE_CURRENT_BINARY_DIR}/generated
  ${OpenCV_INCLUDE_DIRS})
target_compile_definitions(offnet_app_readers PUBLIC OFFNET_VERSION="fuzz")
target_link_libraries(offnet_app_readers PUBLIC offnet_parsers ${OpenCV_LIBS})

set(FUZZ_TARGETS npy torch_zip torch_legacy pickle safetensors json orfd_calib kitti_calib lidar_bin checkpoint
    point_cloud camera_yaml records eval_report portability_report)
set(FUZZ_APP_TARGETS records eval_report portability_report)
foreach(t ${FUZZ_TARGETS})
  add_executable(fuzz_${t} ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_${t}.cpp)
  if(t IN_LIST FUZZ_APP_TARGETS)
    target_link_libraries(fuzz_${t} PRIVATE offnet_app_readers)
  else()
    target_link_libraries(fuzz_${t} PRIVATE offnet_parsers)
  endif()
  target_compile_options(fuzz_${t} PRIVATE -Wall -Wextra)
  target_link_options(fuzz_${t} PRIVATE -fsanitize=fuzzer,${FUZZ_SANITIZERS})
endforeach()

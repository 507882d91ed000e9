# Each tests/test_<area>.cpp is one GoogleTest executable; every test case becomes a CTest test.
# Labels: "fast" for the default subset (minutes on 2 cores); tests/full/*.cpp get "full"
# (full-size network parity; run with ctest -L full). Tests always run with Vulkan validation
# on (the test main sets OFFNET_VALIDATE=1) and fail on any validation message.
find_package(GTest REQUIRED)
include(GoogleTest)

add_library(offnet_test_support STATIC support/test_main.cpp support/golden.cpp support/network_parity.cpp support/model_parity.cpp)
# Tests exercise internal ops and classes: they link the layers' objects (offnet_internal), not the
# shared library, whose internals are hidden. (tests/consumer builds against the installed library.)
target_link_libraries(offnet_test_support PUBLIC offnet_internal GTest::gtest Vulkan::Vulkan Eigen3::Eigen
  nlohmann_json::nlohmann_json)
target_include_directories(offnet_test_support PUBLIC ${CMAKE_SOURCE_DIR}/tests)
# Debian's lavapipe manifest is named by the machine (lvp_icd.x86_64.json, lvp_icd.aarch64.json).
set(OFFNET_LAVAPIPE_ICD /usr/share/vulkan/icd.d/lvp_icd.${CMAKE_SYSTEM_PROCESSOR}.json)
target_compile_definitions(offnet_test_support PUBLIC
  OFFNET_SOURCE_DIR="${CMAKE_SOURCE_DIR}" OFFNET_BINARY_DIR="${CMAKE_BINARY_DIR}"
  OFFNET_CLI="$<TARGET_FILE:offnet_cli>" OFFNET_PYTHON="/usr/bin/python3" OFFNET_LAVAPIPE_ICD="${OFFNET_LAVAPIPE_ICD}")

# Test executables a build leaves out of `all` (scripts/test.sh's ASan stage: those whose tests its
# subset never runs). Their tests are then CTest's unlabelled <name>_NOT_BUILT.
set(OFFNET_TESTS_NOT_BUILT "" CACHE STRING "test executables left out of the default build target")

function(offnet_add_test_dir glob label)
  file(GLOB srcs CONFIGURE_DEPENDS ${glob})
  foreach(src ${srcs})
    get_filename_component(name ${src} NAME_WE)
    add_executable(${name} ${src})
    if(name IN_LIST OFFNET_TESTS_NOT_BUILT)
      set_target_properties(${name} PROPERTIES EXCLUDE_FROM_ALL TRUE)
    endif()
    target_link_libraries(${name} PRIVATE offnet_test_support ${OpenCV_LIBS})
    add_dependencies(${name} offnet_cli)
    set(props LABELS ${label} TIMEOUT 1800)
    if(label STREQUAL "full")
      # ctest -j2 (scripts/test.sh): the CPU reference is single-threaded, so one model's CPU run
      # pairs with another model's device run. The runs of one binary (one model: a shared 1280x704
      # golden, the most memory) never overlap, and SNE-RoadSeg's (the longest pair) start first.
      list(APPEND props RESOURCE_LOCK ${name})
      if(name STREQUAL "test_sne_roadseg_full")
        list(APPEND props COST 1000)
      endif()
    endif()
    gtest_discover_tests(${name} PROPERTIES ${props} DISCOVERY_TIMEOUT 60)
  endforeach()
endfunction()
offnet_add_test_dir(${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp fast)
offnet_add_test_dir(${CMAKE_CURRENT_SOURCE_DIR}/full/*.cpp full)

# Hostile inputs (issue 13): tests/hostile/make_cases.py writes crafted files and command lines (bad
# .npy headers, torch zip / legacy / safetensors checkpoints, pickle bombs, calib files, scans,
# images, flags, unwritable and full outputs, SIGINT/SIGTERM) into the build tree, and
# tests/hostile/run_cases.py runs each one under a peak-RSS cap, checking exit code 1 or 2, a message
# naming the file or flag, no signal, no partial file left behind. Results: hostile/report.json.
add_test(NAME HostileInputs
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/hostile/run_cases.py --generate
          --cases ${CMAKE_BINARY_DIR}/hostile/cases --scratch ${CMAKE_BINARY_DIR}/hostile/scratch
          --binary $<TARGET_FILE:offnet_cli> --json ${CMAKE_BINARY_DIR}/hostile/report.json)
set_tests_properties(HostileInputs PROPERTIES LABELS hostile TIMEOUT 1800
  ENVIRONMENT "VK_ICD_FILENAMES=${OFFNET_LAVAPIPE_ICD};OFFNET_VALIDATE=1")

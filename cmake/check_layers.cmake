# Fails the build when an #include crosses the layers the wrong way (run by the build as
# `cmake -DROOT=<source dir> -DSTAMP=<file> -P cmake/check_layers.cmake`; see CMakeLists.txt and
# docs/architecture.md). Layers, lowest first, each a top-level folder: core/, reference/, host/
# (the engine) and model/ (the library). A file may include
# its own layer and the ones below; public headers (include/offnet) belong to the layer that
# implements them and must wrap their declarations in OFFNET_PUBLIC_BEGIN/END; apps (apps/ and the
# Python binding, python/src/) may include only public headers and their own, and may not branch on
# ModelKind or a model's name.
cmake_minimum_required(VERSION 3.20)

set(rank_core 0)
set(rank_reference 1)
set(rank_engine 2)
set(rank_library 3)
# Public headers by layer (any header not listed here is an error: give it a layer).
set(public_core tensor error file_io memory_tuning lavapipe_shader_cache export digest)
set(public_reference checkpoint sensor_io sensor_ref evaluation orfd_dataset geometric)
set(public_engine device)
set(public_library model network net_config frame_pipeline freespace validation kernel_benchmarks)

# The layer of a path relative to ROOT ("" if it is not in one).
function(layer_of rel out)
  set(l "")
  if(rel MATCHES "^core/")
    set(l core)
  elseif(rel MATCHES "^reference/")
    set(l reference)
  elseif(rel MATCHES "^host/" OR rel MATCHES "^params/")
    set(l engine)
  elseif(rel MATCHES "^model/")
    set(l library)
  elseif(rel MATCHES "^(include/)?offnet/([a-z_0-9]+)\\.hpp$")
    set(h ${CMAKE_MATCH_2})
    foreach(cand core reference engine library)
      if(h IN_LIST public_${cand})
        set(l ${cand})
      endif()
    endforeach()
    if(l STREQUAL "")
      message(FATAL_ERROR "check_layers: public header offnet/${h}.hpp has no layer: add it to cmake/check_layers.cmake")
    endif()
  endif()
  set(${out} "${l}" PARENT_SCOPE)
endfunction()

set(errors "")
file(GLOB_RECURSE files RELATIVE ${ROOT}
  ${ROOT}/core/*.cpp ${ROOT}/core/*.hpp ${ROOT}/reference/*.cpp ${ROOT}/reference/*.hpp
  ${ROOT}/model/*.cpp ${ROOT}/model/*.hpp ${ROOT}/host/*.cpp ${ROOT}/host/*.hpp
  ${ROOT}/include/offnet/*.hpp ${ROOT}/apps/*.cpp ${ROOT}/apps/*.hpp ${ROOT}/python/src/*.cpp
  ${ROOT}/python/src/*.hpp)
foreach(rel ${files})
  file(STRINGS ${ROOT}/${rel} includes REGEX "^[ \t]*#[ \t]*include")
  set(is_app OFF)
  set(is_public OFF)
  if(rel MATCHES "^(apps|python/src)/")  # the Python binding is an app of the public API
    set(is_app ON)
    # What a model can do is its registry row's (ModelInfo, model/net/model_registry.cpp): an app
    # that branches on the kind or on a model's name needs changing for the next network.
    file(STRINGS ${ROOT}/${rel} branches REGEX
      "ModelKind|[=!]=[ \t]*\"(b[1-5]|offnet-b[1-5]|sne-roadseg|roadseg-depth|fusenet)\"|\"(b[1-5]|offnet-b[1-5]|sne-roadseg|roadseg-depth|fusenet)\"[ \t]*[=!]=")
    foreach(line ${branches})
      string(STRIP "${line}" line)
      string(APPEND errors "\n  ${rel}: branches on the model (\"${line}\"): read a ModelInfo field instead")
    endforeach()
  elseif(rel MATCHES "^include/offnet/")
    set(is_public ON)
    file(READ ${ROOT}/${rel} text)
    if(NOT rel STREQUAL "include/offnet/export.hpp" AND
       (NOT text MATCHES "OFFNET_PUBLIC_BEGIN" OR NOT text MATCHES "OFFNET_PUBLIC_END"))
      string(APPEND errors "\n  ${rel}: a public header must wrap its declarations in OFFNET_PUBLIC_BEGIN/END")
    endif()
  endif()
  layer_of(${rel} mine)
  foreach(line ${includes})
    if(line MATCHES "#[ \t]*include[ \t]*<vulkan/")
      if(mine STREQUAL "core" OR mine STREQUAL "reference" OR is_app OR is_public)
        string(APPEND errors "\n  ${rel}: includes Vulkan (${mine} layer): only the engine and library may")
      endif()
      continue()
    endif()
    if(NOT line MATCHES "#[ \t]*include[ \t]*\"([^\"]+)\"")
      continue()
    endif()
    set(target ${CMAKE_MATCH_1})
    if(is_app)
      if(NOT target MATCHES "^offnet/" AND target MATCHES "/")
        string(APPEND errors "\n  ${rel}: includes \"${target}\": apps may include only offnet/ (public) headers and their own")
      endif()
      continue()
    endif()
    if(is_public AND NOT target MATCHES "^offnet/")
      string(APPEND errors "\n  ${rel}: public header includes \"${target}\" (internal)")
      continue()
    endif()
    layer_of(${target} theirs)
    if(target MATCHES "^(apps|tests)/")
      string(APPEND errors "\n  ${rel}: includes \"${target}\" (apps and tests sit above the library)")
    elseif(NOT mine STREQUAL "" AND NOT theirs STREQUAL "" AND rank_${theirs} GREATER rank_${mine})
      string(APPEND errors "\n  ${rel} (${mine}) includes \"${target}\" (${theirs}): a layer may use only those below it")
    endif()
  endforeach()
endforeach()
if(NOT errors STREQUAL "")
  message(FATAL_ERROR "Layering violations (see docs/architecture.md):${errors}")
endif()
file(WRITE ${STAMP} "ok\n")

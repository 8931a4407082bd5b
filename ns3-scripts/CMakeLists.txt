# The project's own ns-3 code, built against an installed ns-3 (3.37 or later):
#   cmake -S ns3-scripts -B build/ns3-scripts -G Ninja -DCMAKE_PREFIX_PATH=<ns-3 prefix>
# ./setup.sh does this with the ns-3 it built into the cache.
cmake_minimum_required(VERSION 3.16)
project(vtopa-ns3-scripts LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()

find_package(ns3 REQUIRED)
if(ns3_VERSION VERSION_LESS 3.37)
  message(FATAL_ERROR "ns-3 ${ns3_VERSION} found; this code needs ns-3.37 or later")
endif()
find_package(nlohmann_json 3 REQUIRED)

# Executables and the model library find ns-3's libraries without
# LD_LIBRARY_PATH: RPATH (not RUNPATH) so that it also covers the libraries'
# own dependencies.
get_target_property(_ns3_core_location ns3::libcore LOCATION)
get_filename_component(NS3_LIBRARY_DIR "${_ns3_core_location}" DIRECTORY)
set(CMAKE_BUILD_RPATH "${NS3_LIBRARY_DIR};${CMAKE_CURRENT_BINARY_DIR}")
add_link_options("LINKER:--disable-new-dtags")

# The models, as a shared library so that Python (cppyy) can load them too.
add_library(vtopa-models SHARED
  model/building-prism.cc
  model/obstacle-aware-propagation-loss-model.cc
)
target_include_directories(vtopa-models PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/model)
target_link_libraries(vtopa-models PUBLIC ns3::libpropagation ns3::libmobility ns3::libcore)

# The input formats' schema files, which the Python readers load too, are
# compiled into the scenario program: one source of truth for the fields,
# types, ranges and limits. A change to either file reconfigures.
set(VTOPA_SCENE_SCHEMA "${CMAKE_CURRENT_SOURCE_DIR}/../scenes/scene-schema.json")
set(VTOPA_RUN_SCHEMA "${CMAKE_CURRENT_SOURCE_DIR}/../harness/run-schema.json")
file(READ "${VTOPA_SCENE_SCHEMA}" VTOPA_SCENE_SCHEMA_TEXT)
file(READ "${VTOPA_RUN_SCHEMA}" VTOPA_RUN_SCHEMA_TEXT)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS "${VTOPA_SCENE_SCHEMA}" "${VTOPA_RUN_SCHEMA}")
configure_file(scenario/input-schemas.h.in "${CMAKE_CURRENT_BINARY_DIR}/generated/input-schemas.h" @ONLY)

# The scenario itself (the spec reader, the network, the traffic ledger), as a
# shared library: the scenario program runs it in one go, the co-simulation
# (harness/cosim, through cppyy) loads it and steps it slot by slot.
add_library(vtopa-scenario-core SHARED
  scenario/scenario-network.cc
  scenario/run-spec.cc
  scenario/input-schema.cc
  scenario/itu-parameters.cc
  scenario/traffic-ledger.cc
)
target_include_directories(vtopa-scenario-core
  PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/scenario
  PRIVATE "${CMAKE_CURRENT_BINARY_DIR}/generated")
target_link_libraries(vtopa-scenario-core
  PUBLIC vtopa-models ns3::libwifi ns3::libinternet ns3::libapplications ns3::libtraffic-control
  PRIVATE nlohmann_json::nlohmann_json
)

add_executable(vtopa-scenario
  scenario/vtopa-scenario.cc
)
target_compile_definitions(vtopa-scenario PRIVATE VTOPA_NS3_VERSION="${ns3_VERSION}")
target_include_directories(vtopa-scenario PRIVATE "${CMAKE_CURRENT_BINARY_DIR}/generated")
target_link_libraries(vtopa-scenario PRIVATE
  vtopa-scenario-core
  nlohmann_json::nlohmann_json
)

# am.cmake: link the aerial-manipulator estimator (libam.a) into a CMake
# project: a PX4 module, a ROS 2 package, a lab's C++ stack.
#
#   set(AM_ROOT /path/to/this/repository)        # the Cargo workspace
#   include(${AM_ROOT}/capi/cmake/am.cmake)
#   target_link_libraries(my_node PRIVATE am::am)
#
# It builds the static library with cargo (release, the host target, or
# AM_RUST_TARGET for a cross build, e.g. aarch64-unknown-linux-gnu) as part
# of the build, and gives am::am the header directory and the system
# libraries the static library needs.

if(NOT AM_ROOT)
  get_filename_component(AM_ROOT "${CMAKE_CURRENT_LIST_DIR}/../.." ABSOLUTE)
endif()
set(AM_RUST_TARGET "" CACHE STRING "Rust target triple of libam.a (empty: the host)")
find_program(AM_CARGO cargo REQUIRED)

if(AM_RUST_TARGET)
  set(_am_target_args --target ${AM_RUST_TARGET})
  set(_am_lib_dir "${AM_ROOT}/target/${AM_RUST_TARGET}/release")
else()
  set(_am_target_args "")
  set(_am_lib_dir "${AM_ROOT}/target/release")
endif()
set(AM_LIBRARY "${_am_lib_dir}/libam.a")

# Always ask cargo: it rebuilds only what changed, and knows when that is.
add_custom_target(am_cargo_build
  COMMAND ${AM_CARGO} build --release -p am-capi --lib ${_am_target_args}
  WORKING_DIRECTORY "${AM_ROOT}"
  BYPRODUCTS "${AM_LIBRARY}"
  COMMENT "cargo build -p am-capi (libam.a)"
  VERBATIM)

add_library(am_static STATIC IMPORTED GLOBAL)
set_target_properties(am_static PROPERTIES IMPORTED_LOCATION "${AM_LIBRARY}")
add_dependencies(am_static am_cargo_build)

add_library(am_interface INTERFACE)
target_include_directories(am_interface INTERFACE "${AM_ROOT}/capi/include")
# What `cargo rustc -p am-capi --release -- --print native-static-libs` names on Linux.
find_package(Threads REQUIRED)
target_link_libraries(am_interface INTERFACE am_static Threads::Threads ${CMAKE_DL_LIBS} m rt util)
add_library(am::am ALIAS am_interface)

include(${CMAKE_CURRENT_LIST_DIR}/build_edges.cmake)

# omniloc_module(NAME SOURCES... [PUBLIC_DEPS ...] [PRIVATE_DEPS ...])
# One library per module, alias omniloc::NAME, public headers under NAME/include/omniloc/NAME/.
# Its omniloc:: dependencies must be the modules its files include (cmake/build_edges.cmake).
function(omniloc_module name)
  cmake_parse_arguments(ARG "" "" "SOURCES;PUBLIC_DEPS;PRIVATE_DEPS" ${ARGN})
  omniloc_check_build_edges(${name} "${CMAKE_CURRENT_SOURCE_DIR}" PUBLIC ${ARG_PUBLIC_DEPS} PRIVATE ${ARG_PRIVATE_DEPS})
  set_property(GLOBAL PROPERTY OMNILOC_EDGES_DIR_${name} "${CMAKE_CURRENT_SOURCE_DIR}")
  set_property(GLOBAL PROPERTY OMNILOC_EDGES_PUBLIC_${name} "${ARG_PUBLIC_DEPS}")
  set_property(GLOBAL PROPERTY OMNILOC_EDGES_PRIVATE_${name} "${ARG_PRIVATE_DEPS}")
  if(ARG_SOURCES)
    add_library(omniloc_${name} ${ARG_SOURCES})
    target_include_directories(omniloc_${name} PUBLIC
      $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
    target_link_libraries(omniloc_${name} PUBLIC ${ARG_PUBLIC_DEPS} PRIVATE ${ARG_PRIVATE_DEPS})
    omniloc_warnings(omniloc_${name})
  else()
    # Header-only (or empty): the target exists so that dependants can link it.
    add_library(omniloc_${name} INTERFACE)
    if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/include)
      target_include_directories(omniloc_${name} INTERFACE $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
    endif()
    target_link_libraries(omniloc_${name} INTERFACE ${ARG_PUBLIC_DEPS})
  endif()
  add_library(omniloc::${name} ALIAS omniloc_${name})
endfunction()

# Warnings on our own targets only; -Werror when OMNILOC_WERROR is on (CI).
function(omniloc_warnings target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic
    $<$<BOOL:${OMNILOC_WERROR}>:-Werror>)
  target_compile_definitions(${target} PRIVATE $<$<CONFIG:Debug>:EIGEN_INITIALIZE_MATRICES_BY_NAN>)
endfunction()

cmake_minimum_required(VERSION 3.22)  # script mode: IN_LIST and the other policies of the project
# cmake -DNAME=MODULE -DDIR=MODULE_DIR -DPUBLIC=a|b -DPRIVATE=c|d -P check_build_edges.cmake
# Exits non-zero, listing the violations, when the edges differ from the include edges.
include(${CMAKE_CURRENT_LIST_DIR}/build_edges.cmake)
string(REPLACE "|" ";" public "${PUBLIC}")
string(REPLACE "|" ";" private "${PRIVATE}")
omniloc_build_edge_errors(errors ${NAME} "${DIR}" PUBLIC ${public} PRIVATE ${private})
if(errors)
  list(JOIN errors "\n  " text)
  message(FATAL_ERROR "build edges differ from include edges:\n  ${text}")
endif()
message(STATUS "build edges of ${NAME} match its includes")

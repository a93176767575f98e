# The multigrid error-state bundle adjustment study (docs/multigrid.md): host only, never
if(CMAKE_CROSSCOMPILING)
  return()  # a host study: nothing of it runs on the boards
endif()
# linked by the product. swba_mg: the method and the loop-closure problems (also used by
# tests/test_multigrid.cpp); swba_multigrid: the scaling benchmark against BaSolver.
add_library(swba_mg STATIC mg_levels.cpp mg_solver.cpp loop_problem.cpp)
target_include_directories(swba_mg PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(swba_mg PUBLIC swba_synth swba_estimator PRIVATE swba_warnings)
add_executable(swba_multigrid swba_multigrid.cpp)
target_link_libraries(swba_multigrid PRIVATE swba_mg swba_warnings)
target_compile_definitions(swba_multigrid PRIVATE SWBA_SHARED_DATA_DIR="${CMAKE_SOURCE_DIR}/../shared/data")

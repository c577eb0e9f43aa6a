add_executable(haze-bench haze_bench.cpp)
target_link_libraries(haze-bench PRIVATE haze_renderer haze_command_line haze_options)
target_compile_definitions(haze-bench PRIVATE
  HAZE_BENCH_VOLUME="${PROJECT_SOURCE_DIR}/tests/data/ImageEngine_cortex_smoke.vdb")

add_executable(haze-sweep haze_sweep.cpp)
target_link_libraries(haze-sweep PRIVATE haze_renderer haze_command_line haze_options)
target_compile_definitions(haze-sweep PRIVATE HAZE_BENCH_DATA_DIR="${PROJECT_SOURCE_DIR}/tests/data")

add_executable(haze-stability haze_stability.cpp)
target_link_libraries(haze-stability PRIVATE haze_renderer haze_command_line haze_options)
target_compile_definitions(haze-stability PRIVATE HAZE_BENCH_DATA_DIR="${PROJECT_SOURCE_DIR}/tests/data")

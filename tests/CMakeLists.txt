find_package(GTest REQUIRED)
include(GoogleTest)

add_library(haze_test_support STATIC support.cpp reference.cpp)
target_link_libraries(haze_test_support PUBLIC haze_renderer haze_options GTest::gtest OpenVDB::openvdb)
target_compile_definitions(haze_test_support PUBLIC
  HAZE_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data"
  HAZE_TEST_GOLDEN_DIR="${CMAKE_CURRENT_SOURCE_DIR}/golden"
  HAZE_BENCH_SCENES_DIR="${PROJECT_SOURCE_DIR}/bench/scenes"
  HAZE_TEST_OUTPUT_DIR="${CMAKE_BINARY_DIR}/test-output")

# One binary per suite; each test binary creates one EGL context.
foreach(suite scene loader analytic afm_vs_dual stability golden leave_out sparse reference)
  add_executable(test_${suite} test_${suite}.cpp)
  target_link_libraries(test_${suite} PRIVATE haze_test_support GTest::gtest_main)
  gtest_discover_tests(test_${suite} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
endforeach()

target_link_libraries(test_sparse PRIVATE haze_cloud_bank)

# A compile-time check: the renderer's public headers are GL-free (gl_free_check.cpp).
add_library(gl_free_check OBJECT gl_free_check.cpp)
target_link_libraries(gl_free_check PRIVATE haze_renderer haze_options)

# The command-line parser every program uses; no GL.
add_executable(test_command_line test_command_line.cpp)
target_link_libraries(test_command_line PRIVATE haze_command_line haze_options GTest::gtest_main)
gtest_discover_tests(test_command_line DISCOVERY_TIMEOUT 60)
# Each program's --help and refusals of bad flags (all programs share one bin folder).
add_test(NAME command_lines COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/test_command_lines.sh $<TARGET_FILE_DIR:haze-server>)

add_test(NAME haze_render_cli COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/test_haze_render.sh $<TARGET_FILE:haze-render>
         ${CMAKE_CURRENT_SOURCE_DIR})

# The service, driven over HTTP.
add_executable(test_server test_server.cpp)
target_link_libraries(test_server PRIVATE haze_common haze_options PkgConfig::HTTPLIB nlohmann_json::nlohmann_json
                      GTest::gtest_main)
target_compile_definitions(test_server PRIVATE HAZE_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data"
                           HAZE_SERVER_BINARY="$<TARGET_FILE:haze-server>")
add_dependencies(test_server haze-server)
gtest_discover_tests(test_server DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
add_test(NAME openapi_matches_routes COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_openapi.py ${PROJECT_SOURCE_DIR})

# Deployment: three servers behind nginx on loopback, and the Kubernetes manifests' schemas.
add_test(NAME scale_out COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/test_scale_out.sh $<TARGET_FILE:haze-server>
         ${PROJECT_SOURCE_DIR})
set_tests_properties(scale_out PROPERTIES TIMEOUT 300)
add_test(NAME k8s_manifests COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/test_k8s.sh ${PROJECT_SOURCE_DIR} ${CMAKE_BINARY_DIR})
set_tests_properties(k8s_manifests PROPERTIES TIMEOUT 400)
add_test(NAME python_client COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/test_python_client.py
         $<TARGET_FILE:haze-server> ${PROJECT_SOURCE_DIR})
add_test(NAME blender_addon COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/test_blender.sh $<TARGET_FILE:haze-server>
         ${PROJECT_SOURCE_DIR} ${CMAKE_BINARY_DIR})
set_tests_properties(blender_addon PROPERTIES TIMEOUT 900)

# libFuzzer targets (fuzz/), built with clang by the script; seconds per target as the last argument.
add_test(NAME fuzz COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/test_fuzz.sh ${PROJECT_SOURCE_DIR} ${CMAKE_BINARY_DIR} 10)
set_tests_properties(fuzz PROPERTIES TIMEOUT 600)
# The web page in headless Chromium (skipped without /usr/bin/chromium).
add_test(NAME web_page COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/test_web.sh $<TARGET_FILE:haze-server>
         ${PROJECT_SOURCE_DIR} ${CMAKE_BINARY_DIR})
set_tests_properties(web_page PROPERTIES TIMEOUT 420 SKIP_RETURN_CODE 77)

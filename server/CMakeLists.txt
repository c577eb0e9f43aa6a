add_library(haze_sha256 STATIC sha256.cpp)
target_include_directories(haze_sha256 PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(haze_sha256 PUBLIC OpenSSL::Crypto PRIVATE haze_options)

add_executable(haze-server main.cpp config.cpp store.cpp render_service.cpp metrics.cpp)
target_link_libraries(haze-server PRIVATE haze_renderer haze_sha256 haze_options PkgConfig::HTTPLIB Threads::Threads)

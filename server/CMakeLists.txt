# The store and the child-process reader; haze-inspect must be installed beside haze-server.
add_library(haze_store STATIC store.cpp inspect.cpp)
target_include_directories(haze_store PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(haze_store PUBLIC haze_renderer haze_common nlohmann_json::nlohmann_json PRIVATE haze_options)

# The only program that parses untrusted .vdb files (server/inspect.h).
add_executable(haze-inspect inspect_main.cpp)
target_link_libraries(haze-inspect PRIVATE haze_renderer haze_options)

# The web page, served at / and /web/ (docs/API.md "Web page").
haze_embed(embedded_web Files
  ${CMAKE_CURRENT_SOURCE_DIR}/web/index.html
  ${CMAKE_CURRENT_SOURCE_DIR}/web/style.css
  ${CMAKE_CURRENT_SOURCE_DIR}/web/api.js
  ${CMAKE_CURRENT_SOURCE_DIR}/web/app.js)

add_executable(haze-server main.cpp config.cpp routes.cpp render_service.cpp metrics.cpp ${embedded_web})
target_link_libraries(haze-server PRIVATE haze_store haze_command_line haze_options PkgConfig::HTTPLIB Threads::Threads)
add_dependencies(haze-server haze-inspect)

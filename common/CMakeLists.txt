# What the server and the client share: volume ids and their hashing. No GL, no OpenVDB.
add_library(haze_common STATIC sha256.cpp)
target_include_directories(haze_common PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(haze_common PUBLIC OpenSSL::Crypto PRIVATE haze_options)

# What every program shares: the command-line parser. Nothing but the standard library, so
# the renderer's tools and benches need not link OpenSSL.
add_library(haze_command_line STATIC command_line.cpp)
target_include_directories(haze_command_line PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(haze_command_line PRIVATE haze_options)

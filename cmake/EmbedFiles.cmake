# Embeds arbitrary files (the web page's HTML, CSS, JavaScript, images) as byte arrays into a
# generated C++ source at build time, so the server reads nothing from disk to serve them.
# haze_embed_files(OUT_VAR file...) produces embedded_files.cpp defining haze::embeddedFile(name)
# (declared in server/web_assets.h).
function(haze_embed_files out_var)
  set(generated ${CMAKE_CURRENT_BINARY_DIR}/embedded_files.cpp)
  string(REPLACE ";" "|" inputs "${ARGN}")
  add_custom_command(
    OUTPUT ${generated}
    COMMAND ${CMAKE_COMMAND} -DOUTPUT=${generated} "-DINPUTS=${inputs}"
            -P ${PROJECT_SOURCE_DIR}/cmake/EmbedFilesScript.cmake
    DEPENDS ${ARGN} ${PROJECT_SOURCE_DIR}/cmake/EmbedFilesScript.cmake
    COMMENT "Embedding web files"
    VERBATIM)
  set(${out_var} ${generated} PARENT_SCOPE)
endfunction()

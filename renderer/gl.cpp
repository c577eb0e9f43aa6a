// GL object deleters, creation helpers and the shader builder; see gl.h.
#include "gl.h"

#include <algorithm>
#include <cstdio>
#include <regex>
#include <string>

#include "error.h"

namespace haze {

void deleteTexture(GLuint name) { glDeleteTextures(1, &name); }
void deleteBuffer(GLuint name) { glDeleteBuffers(1, &name); }
void deleteProgram(GLuint name) { glDeleteProgram(name); }

Texture createTexture(GLenum target) {
  GLuint name = 0;
  glCreateTextures(target, 1, &name);
  return Texture(name);
}

Buffer createBuffer(GLsizeiptr bytes, const void* data, GLbitfield flags) {
  GLuint name = 0;
  glCreateBuffers(1, &name);
  glNamedBufferStorage(name, bytes, data, flags);
  return Buffer(name);
}

void checkGl(const char* what) {
  GLenum status = glGetError();
  if (status != GL_NO_ERROR) {
    char code[16];
    std::snprintf(code, sizeof code, "0x%04X", unsigned(status));
    throw Error(ErrorCode::Internal, "", std::string("OpenGL error ") + code + " in " + what);
  }
}

namespace {

// Resolves `#include "file"` lines against the embedded shaders (one level is enough here).
// `#line` directives keep compile errors pointing at the right line: source string 0 is the
// file itself, 1 the included one, and after each include the file's numbering resumes.
std::string expandIncludes(std::string_view file) {
  const std::string source(shaderSource(file));
  static const std::regex include(R"(#include\s+"([^"]+)\"[^\n]*)");
  std::string out = "#line 1 0\n";
  std::smatch match;
  std::string rest = source;
  int line = 1;  // the file's line number at the start of `rest`
  while (std::regex_search(rest, match, include)) {
    const std::string before = match.prefix();
    line += int(std::count(before.begin(), before.end(), '\n'));
    out += before;
    out += "#line 1 1\n" + std::string(shaderSource(match[1].str())) + "\n#line " + std::to_string(line + 1) + " 0\n";
    rest = match.suffix();
    if (!rest.empty() && rest.front() == '\n') rest.erase(0, 1);  // the include's own line end
    ++line;
  }
  return out + rest;
}

}  // namespace

Program buildComputeProgram(std::string_view file, const std::string& defines) {
  std::string source = "#version 430 core\n" + defines + expandIncludes(file);
  GLuint shader = glCreateShader(GL_COMPUTE_SHADER);
  const char* text = source.c_str();
  glShaderSource(shader, 1, &text, nullptr);
  glCompileShader(shader);
  GLint ok = GL_FALSE;
  glGetShaderiv(shader, GL_COMPILE_STATUS, &ok);
  auto infoLog = [](GLuint object, bool isProgram) {
    GLint length = 0;
    isProgram ? glGetProgramiv(object, GL_INFO_LOG_LENGTH, &length) : glGetShaderiv(object, GL_INFO_LOG_LENGTH, &length);
    std::string log(length > 0 ? length : 1, '\0');
    isProgram ? glGetProgramInfoLog(object, length, nullptr, log.data())
              : glGetShaderInfoLog(object, length, nullptr, log.data());
    return log;
  };
  if (!ok) {
    std::string log = infoLog(shader, false);
    glDeleteShader(shader);
    throw Error(ErrorCode::Internal, std::string(file), "compute shader failed to compile:\n" + log);
  }
  Program program(glCreateProgram());
  glAttachShader(program.name(), shader);
  glLinkProgram(program.name());
  glDeleteShader(shader);
  glGetProgramiv(program.name(), GL_LINK_STATUS, &ok);
  if (!ok) throw Error(ErrorCode::Internal, std::string(file), "compute program failed to link:\n" + infoLog(program.name(), true));
  return program;
}

}  // namespace haze

// SHA-256 as 64 lower-case hex digits: the volume ids of the store and client. Streaming, so
// uploads and stored files are hashed without holding them in memory.
#pragma once

#include <filesystem>
#include <memory>
#include <string>
#include <string_view>

namespace haze {

class Sha256 {
 public:
  Sha256();
  ~Sha256();
  Sha256(const Sha256&) = delete;
  Sha256& operator=(const Sha256&) = delete;

  void update(std::string_view bytes);
  std::string hex();  // the digest of everything so far; call once

 private:
  struct Context;
  std::unique_ptr<Context> context_;
};

std::string sha256Hex(std::string_view bytes);
// The file's digest, read in chunks; empty when it cannot be read.
std::string sha256FileHex(const std::filesystem::path& file);

}  // namespace haze

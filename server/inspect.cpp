// The child-process reader of .vdb files; see inspect.h.
#include "inspect.h"

#include <algorithm>

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>

#include "error.h"

#if defined(__SANITIZE_ADDRESS__)
constexpr bool kAddressSanitizer = true;
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
constexpr bool kAddressSanitizer = true;
#else
constexpr bool kAddressSanitizer = false;
#endif
#else
constexpr bool kAddressSanitizer = false;
#endif

namespace haze {
namespace {

ErrorCode errorCodeFromName(const std::string& name) {
  for (ErrorCode code : {ErrorCode::InvalidScene, ErrorCode::InvalidVolume, ErrorCode::NotOpenVdb,
                         ErrorCode::VolumeTooLarge, ErrorCode::NotFound, ErrorCode::GpuUnavailable})
    if (name == errorCodeName(code)) return code;
  return ErrorCode::Internal;
}

}  // namespace

std::filesystem::path defaultInspector() {
  std::error_code error;
  std::filesystem::path self = std::filesystem::read_symlink("/proc/self/exe", error);
  return (error ? std::filesystem::path(".") : self.parent_path()) / "haze-inspect";
}

InspectLimits InspectLimits::forFile(std::uint64_t fileBytes) const {
  InspectLimits scaled = *this;
  const int extraSeconds = int(std::min<std::uint64_t>(fileBytes / (16ull << 20), 1u << 20));
  scaled.cpuSeconds += extraSeconds;
  scaled.wallSeconds += extraSeconds;
  scaled.addressSpaceBytes += 8 * fileBytes;
  return scaled;
}

nlohmann::json inspectVolume(const std::filesystem::path& inspector, const std::filesystem::path& file,
                             const InspectLimits& fileLimits) {
  std::error_code sizeError;
  const std::uint64_t fileBytes = std::filesystem::file_size(file, sizeError);
  const InspectLimits limits = fileLimits.forFile(sizeError ? 0 : fileBytes);
  int out[2];
  if (::pipe2(out, O_CLOEXEC) != 0) throw Error(ErrorCode::Internal, "", "cannot create a pipe for haze-inspect");
  const pid_t child = ::fork();
  if (child < 0) {
    ::close(out[0]);
    ::close(out[1]);
    throw Error(ErrorCode::Internal, "", "cannot start haze-inspect");
  }
  if (child == 0) {  // only async-signal-safe calls until exec: the server has other threads
    ::dup2(out[1], STDOUT_FILENO);
    const rlimit cpu{rlim_t(limits.cpuSeconds), rlim_t(limits.cpuSeconds + 1)};
    const rlimit memory{rlim_t(limits.addressSpaceBytes), rlim_t(limits.addressSpaceBytes)};
    const rlimit noCore{0, 0};
    ::setrlimit(RLIMIT_CPU, &cpu);
    // AddressSanitizer reserves terabytes of shadow address space at start, which no address
    // limit allows: a sanitizer build keeps the CPU and wall-clock limits only.
    if (!kAddressSanitizer) ::setrlimit(RLIMIT_AS, &memory);
    ::setrlimit(RLIMIT_CORE, &noCore);
    const char* argv[] = {inspector.c_str(), file.c_str(), nullptr};
    ::execv(argv[0], const_cast<char* const*>(argv));
    ::_exit(127);
  }
  ::close(out[1]);

  // Read its one line of JSON until it exits or the wall-clock limit passes.
  std::string text;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(limits.wallSeconds);
  bool timedOut = false;
  for (char buffer[4096];;) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now());
    if (left.count() <= 0) {
      timedOut = true;
      break;
    }
    pollfd p{out[0], POLLIN, 0};
    if (::poll(&p, 1, int(left.count())) <= 0) continue;
    const ssize_t n = ::read(out[0], buffer, sizeof buffer);
    if (n <= 0) break;
    if (text.size() < (16u << 20)) text.append(buffer, std::size_t(n));
  }
  ::close(out[0]);
  if (timedOut) ::kill(child, SIGKILL);
  int status = 0;
  while (::waitpid(child, &status, 0) < 0 && errno == EINTR) {
  }

  if (timedOut)
    throw Error(ErrorCode::InvalidVolume, "",
                "reading the file took longer than " + std::to_string(limits.wallSeconds) + " s; refused");
  if (WIFSIGNALED(status)) {
    const int sig = WTERMSIG(status);
    if (sig == SIGXCPU || sig == SIGKILL)
      throw Error(ErrorCode::InvalidVolume, "",
                  "reading the file used more than " + std::to_string(limits.cpuSeconds) + " s of CPU; refused");
    throw Error(ErrorCode::InvalidVolume, "",
                std::string("OpenVDB's reader crashed on this file (") + ::strsignal(sig) + "): it is corrupt");
  }
  if (WIFEXITED(status) && WEXITSTATUS(status) == 127)
    throw Error(ErrorCode::Internal, "", "cannot run " + inspector.string());
  const nlohmann::json reply = nlohmann::json::parse(text, nullptr, false);
  if (WIFEXITED(status) && WEXITSTATUS(status) == 0 && reply.is_object() && reply.contains("description"))
    return reply["description"];
  if (reply.is_object() && reply.contains("error") && reply["error"].is_object()) {
    const nlohmann::json& e = reply["error"];
    throw Error(errorCodeFromName(e.value("code", "")), "", e.value("message", "the file could not be read"));
  }
  throw Error(ErrorCode::InvalidVolume, "", "OpenVDB's reader failed on this file (exit status " +
                                                std::to_string(WIFEXITED(status) ? WEXITSTATUS(status) : -1) +
                                                "): it is corrupt or too large to read");
}

}  // namespace haze

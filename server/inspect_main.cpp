// haze-inspect FILE: reads a .vdb file as a render would and prints one JSON line,
// {"description": ...} (exit 0) or {"error": {"code", "message"}} (exit 1). haze-server runs
// it with resource limits for every file it has not read before (server/inspect.h).
#include <iostream>
#include <new>

#include "error.h"
#include "inspect.h"

int main(int argc, char** argv) {
  if (argc != 2) {
    std::cerr << "usage: haze-inspect FILE.vdb\n";
    return 2;
  }
  using nlohmann::json;
  auto fail = [](const std::string& code, const std::string& message) {
    std::cout << json{{"error", {{"code", code}, {"message", message}}}}.dump() << "\n";
    return 1;
  };
  try {
    std::cout << json{{"description", haze::describeVolume(argv[1])}}.dump() << "\n";
    return 0;
  } catch (const haze::Error& e) {
    // The loader names the file first; the caller knows which file it asked about.
    std::string message = e.what();
    if (!e.subject().empty() && message.rfind(e.subject() + ": ", 0) == 0) message = message.substr(e.subject().size() + 2);
    return fail(haze::errorCodeName(e.code()), message);
  } catch (const std::bad_alloc&) {
    return fail("volume_too_large", "reading the file needs more memory than a volume upload may use");
  } catch (const std::exception& e) {
    return fail("invalid_volume", std::string("the file could not be read (") + e.what() + ")");
  }
}

// haze: the command-line client of haze-server.
//   haze upload FILE.vdb | haze render SCENE.json -o OUT.png|OUT.exr | haze volumes | haze health
// Exit codes: 0 ok; 1 server or network error; 2 bad usage or input.
#include <httplib.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <iostream>
#include <optional>
#include <sstream>

#include <nlohmann/json.hpp>

#include "command_line.h"
#include "sha256.h"
#include "volume_id.h"

namespace {

namespace fs = std::filesystem;
using nlohmann::json;

// Exit with `code` after printing `message`: only main's helpers call this.
struct Failure {
  int code;
  std::string message;
};

std::string readFile(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw Failure{2, file.string() + ": cannot open the file"};
  std::stringstream buffer;
  buffer << in.rdbuf();
  return buffer.str();
}

class Connection {
 public:
  Connection(const std::string& url, const std::string& token) : client_(url), url_(url) {
    client_.set_connection_timeout(10, 0);
    client_.set_read_timeout(600, 0);
    client_.set_write_timeout(600, 0);
    if (!token.empty()) headers_.emplace("Authorization", "Bearer " + token);
  }

  // Sends the request; a transport failure or an error status becomes a Failure carrying
  // the server's message.
  httplib::Result check(httplib::Result result, std::initializer_list<int> accepted) {
    if (!result) throw Failure{1, "cannot reach " + url_ + ": " + httplib::to_string(result.error())};
    for (int status : accepted)
      if (result->status == status) return result;
    json body = json::parse(result->body, nullptr, false);
    std::string message = body.is_object() && body.contains("error") ? body["error"].value("message", "")
                                                                     : result->body;
    std::string field = body.is_object() && body.contains("error") && body["error"]["field"].is_string()
                            ? body["error"]["field"].get<std::string>() + ": "
                            : "";
    throw Failure{1, "server answered " + std::to_string(result->status) + ": " + field + message};
  }

  httplib::Result get(const std::string& path, std::initializer_list<int> accepted = {200}) {
    return check(client_.Get(path.c_str(), headers_), accepted);
  }

  httplib::Result post(const std::string& path, const std::string& body, const std::string& type) {
    return check(client_.Post(path.c_str(), headers_, body, type.c_str()), {200, 201});
  }

  // Uploads with a progress line on stderr when it is a terminal.
  httplib::Result upload(const std::string& bytes) {
    const bool progress = ::isatty(STDERR_FILENO) && bytes.size() > (8u << 20);
    auto provider = [&](std::size_t offset, std::size_t length, httplib::DataSink& sink) {
      std::size_t chunk = std::min<std::size_t>(length, 1u << 20);
      sink.write(bytes.data() + offset, chunk);
      if (progress)
        std::fprintf(stderr, "\ruploading %zu / %zu MiB", (offset + chunk) >> 20, bytes.size() >> 20);
      return true;
    };
    auto result = client_.Post("/v1/volumes", headers_, bytes.size(), provider, "application/octet-stream");
    if (progress) std::fprintf(stderr, "\n");
    return check(std::move(result), {200, 201});
  }

 private:
  httplib::Client client_;
  std::string url_;
  httplib::Headers headers_;
};

int render(Connection& server, const fs::path& scenePath, const fs::path& outPath) {
  const std::string extension = outPath.extension().string();
  if (extension != ".png" && extension != ".exr") throw Failure{2, outPath.string() + ": the output must end in .png or .exr"};
  json scene = json::parse(readFile(scenePath), nullptr, false);
  if (!scene.is_object() || !scene.contains("volume") || !scene["volume"].is_string())
    throw Failure{2, scenePath.string() + ": not a scene (a JSON object with a \"volume\" string)"};
  std::string volume = scene["volume"];
  if (!haze::isVolumeId(volume)) {  // a local file: upload it unless the server has its bytes
    fs::path file = fs::path(volume).is_relative() ? scenePath.parent_path() / volume : fs::path(volume);
    std::string bytes = readFile(file);
    volume = haze::sha256Hex(bytes);
    if (server.get("/v1/volumes/" + volume, {200, 404})->status == 404) server.upload(bytes);
  }
  scene["volume"] = volume;
  if (!scene.contains("output")) scene["output"] = json::object();
  if (scene["output"].is_object()) scene["output"]["format"] = extension.substr(1);
  auto result = server.post("/v1/volumes/" + volume + "/render", scene.dump(), "application/json");
  std::ofstream out(outPath, std::ios::binary);
  out.write(result->body.data(), std::streamsize(result->body.size()));
  if (!out) throw Failure{2, outPath.string() + ": cannot write the file"};
  std::cerr << "haze: wrote " << outPath.string() << " (AFM cache " << result->get_header_value("X-Haze-AFM-Cache")
            << "; " << result->get_header_value("Server-Timing") << ")\n";
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  std::string url = "http://127.0.0.1:8080", token, outPath, command, operand;
  haze::CommandLine options("haze");
  options.operand("COMMAND", "upload, render, volumes or health (below)", haze::text(command));
  options.optionalOperand("FILE", "upload's FILE.vdb or render's SCENE.json", haze::text(operand));
  options.value("--server", "URL", "the server (default http://127.0.0.1:8080)", haze::text(url), "HAZE_SERVER");
  options.value("--token", "TOKEN", "the server's bearer token (default: none)", haze::text(token), "HAZE_TOKEN");
  options.value("-o", "OUT", "render's output: OUT.png or OUT.exr", haze::text(outPath));
  options.notes(
      "commands:\n"
      "  upload FILE.vdb              store a volume; prints its id and description\n"
      "  render SCENE.json -o OUT     render; OUT ends in .png or .exr. A local \"volume\" path is\n"
      "                               uploaded first unless the server already has its sha256\n"
      "  volumes                      list stored volumes\n"
      "  health                       the server's renderer identity\n");
  if (std::optional<int> status = options.parseOrStatus(argc, argv)) return *status;
  const bool takesFile = command == "upload" || command == "render";
  if (!takesFile && command != "volumes" && command != "health")
    return options.fail("unknown command '" + command + "'");
  if (takesFile && operand.empty()) return options.fail(command + ": missing FILE");
  if (!takesFile && !operand.empty()) return options.fail(command + ": unexpected argument '" + operand + "'");
  if (command == "render" && outPath.empty()) return options.fail("render: missing -o OUT");
  if (command != "render" && !outPath.empty()) return options.fail("-o: only render writes a file");
  try {
    Connection server(url, token);
    if (command == "render") return render(server, operand, outPath);
    httplib::Result result = command == "upload"  ? server.upload(readFile(operand))
                             : command == "volumes" ? server.get("/v1/volumes")
                                                    : server.get("/healthz");
    std::cout << json::parse(result->body).dump(2) << "\n";
    return 0;
  } catch (const Failure& f) {
    std::cerr << "haze: " << f.message << "\n";
    return f.code;
  } catch (const std::exception& e) {
    std::cerr << "haze: " << e.what() << "\n";
    return 1;
  }
}

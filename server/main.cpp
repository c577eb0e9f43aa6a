// haze-server: config, then routes, then listen. Handlers never touch GL: renders go through
// the RenderService's queue to its one GL thread.
#include <httplib.h>

#include <atomic>
#include <chrono>
#include <csignal>
#include <iostream>
#include <thread>

#include <nlohmann/json.hpp>

#include "config.h"
#include "error.h"
#include "metrics.h"
#include "render_service.h"
#include "store.h"

namespace {

using haze::Error;
using haze::ErrorCode;
using nlohmann::json;

std::atomic<bool> stopRequested{false};
void onSignal(int) { stopRequested = true; }

void sendError(httplib::Response& res, int status, const std::string& code, const std::string& message,
               const std::string& field = "") {
  res.status = status;
  json body = {{"error", {{"code", code}, {"message", message}, {"field", field.empty() ? json(nullptr) : json(field)}}}};
  res.set_content(body.dump(), "application/json");
}

void sendError(httplib::Response& res, const Error& e) {
  int status = 500;
  switch (e.code()) {
    case ErrorCode::InvalidScene: status = 400; break;
    case ErrorCode::InvalidVolume: status = 400; break;
    case ErrorCode::NotOpenVdb: status = 415; break;
    case ErrorCode::VolumeTooLarge: status = 413; break;
    case ErrorCode::NotFound: status = 404; break;
    case ErrorCode::GpuUnavailable: status = 503; break;
    case ErrorCode::Internal: status = 500; break;
  }
  // The message without the "subject: " prefix; the subject travels as the field.
  std::string message = e.what();
  if (!e.subject().empty() && message.rfind(e.subject() + ": ", 0) == 0) message = message.substr(e.subject().size() + 2);
  sendError(res, status, haze::errorCodeName(e.code()), message, e.subject());
}

json volumeJson(const haze::StoredVolume& v) {
  json out = v.description;
  out["id"] = v.id;
  out["bytes"] = v.bytes;
  return out;
}

// Compares in time that depends on the length only, not on where the strings differ.
bool constantTimeEqual(const std::string& a, const std::string& b) {
  if (a.size() != b.size()) return false;
  unsigned char diff = 0;
  for (std::size_t i = 0; i < a.size(); ++i) diff |= static_cast<unsigned char>(a[i] ^ b[i]);
  return diff == 0;
}

// The route pattern a request matched, for metrics and logs (ids left out).
std::string routeOf(const httplib::Request& req) {
  const std::string& p = req.path;
  if (p.rfind("/v1/volumes/", 0) == 0) return p.size() > 12 + 64 ? "/v1/volumes/{id}/render" : "/v1/volumes/{id}";
  return p;
}

}  // namespace

int main(int argc, char** argv) {
  // 1. Config.
  haze::ServerConfig config;
  std::string usage;
  try {
    if (!haze::parseServerConfig(argc, argv, config, usage)) {
      std::cout << usage;
      return 0;
    }
  } catch (const std::exception& e) {
    std::cerr << "haze-server: " << e.what() << "\n" << usage;
    return 2;
  }
  std::unique_ptr<haze::VolumeStore> store;
  try {
    store = std::make_unique<haze::VolumeStore>(config.dataDir);
  } catch (const std::exception& e) {
    std::cerr << "haze-server: cannot open the data dir " << config.dataDir << ": " << e.what() << "\n";
    return 2;
  }
  haze::RenderService service(*store, config.queueCapacity, config.gpuVolumeBytes, config.afmCacheBytes);
  try {
    const haze::GpuInfo& gpu = service.gpu();
    std::cerr << "haze-server: " << gpu.renderer << " (" << gpu.version << ") on the EGL " << gpu.platform
              << " platform\n";
  } catch (const Error& e) {
    std::cerr << "haze-server: " << e.what() << "\n";
    return 1;
  }
  haze::Metrics metrics;

  // 2. Routes.
  httplib::Server server;
  server.set_payload_max_length(config.maxUploadBytes);
  server.set_read_timeout(config.timeoutSeconds, 0);
  server.set_write_timeout(config.timeoutSeconds, 0);
  thread_local haze::Stopwatch requestClock;
  server.set_pre_routing_handler([&](const httplib::Request& req, httplib::Response& res) {
    requestClock = haze::Stopwatch();
    if (config.token.empty() || req.path == "/healthz") return httplib::Server::HandlerResponse::Unhandled;
    const std::string header = req.get_header_value("Authorization");
    const std::string prefix = "Bearer ";
    bool ok = header.rfind(prefix, 0) == 0 && constantTimeEqual(header.substr(prefix.size()), config.token);
    if (ok) return httplib::Server::HandlerResponse::Unhandled;
    res.set_header("WWW-Authenticate", "Bearer");
    sendError(res, 401, "unauthorized", "a valid 'Authorization: Bearer <token>' header is required");
    return httplib::Server::HandlerResponse::Handled;
  });
  server.set_logger([&](const httplib::Request& req, const httplib::Response& res) {
    double ms = requestClock.ms();
    metrics.request(routeOf(req), res.status);
    std::string cache = res.get_header_value("X-Haze-AFM-Cache");
    std::string volume = res.get_header_value("X-Haze-Volume");
    if (volume.empty() && req.path.rfind("/v1/volumes/", 0) == 0) volume = req.path.substr(12, 64);
    std::fprintf(stderr, "%s %s %d %.1fms cache=%s volume=%s\n", req.method.c_str(), req.path.c_str(), res.status, ms,
                 cache.empty() ? "-" : cache.c_str(), volume.empty() ? "-" : volume.c_str());
  });
  server.set_error_handler([](const httplib::Request& req, httplib::Response& res) {
    if (!res.body.empty()) return;
    if (res.status == 404) sendError(res, 404, "not_found", "no route " + req.method + " " + req.path);
    else if (res.status == 413 && req.get_header_value("Content-Type") == "application/x-www-form-urlencoded")
      // cpp-httplib caps form bodies at 8 KiB; curl's --data-binary sends that type by default.
      sendError(res, 413, "payload_too_large",
                "send the body with 'Content-Type: application/octet-stream' (form-encoded bodies are "
                "limited to 8 KiB)");
    else if (res.status == 413) sendError(res, 413, "payload_too_large", "the request body is over the size limit");
    else sendError(res, res.status, "http_error", "HTTP status " + std::to_string(res.status));
  });
  server.set_exception_handler([](const httplib::Request&, httplib::Response& res, std::exception_ptr ep) {
    try {
      std::rethrow_exception(ep);
    } catch (const Error& e) {
      sendError(res, e);
    } catch (const std::exception& e) {
      sendError(res, 500, "internal", e.what());
    }
  });

  server.Get("/healthz", [&](const httplib::Request&, httplib::Response& res) {
    const haze::GpuInfo& gpu = service.gpu();
    json body = {{"status", "ok"},
                 {"gl", {{"vendor", gpu.vendor}, {"renderer", gpu.renderer}, {"version", gpu.version}}},
                 {"egl_platform", gpu.platform}};
    res.set_content(body.dump(), "application/json");
  });

  server.Post("/v1/volumes", [&](const httplib::Request& req, httplib::Response& res) {
    if (req.body.empty()) return sendError(res, 400, "invalid_volume", "the body must hold the .vdb file's bytes", "body");
    auto [volume, added] = store->put(req.body);
    res.status = added ? 201 : 200;
    res.set_header("X-Haze-Volume", volume.id);
    res.set_content(volumeJson(volume).dump(), "application/json");
  });
  server.Get("/v1/volumes", [&](const httplib::Request&, httplib::Response& res) {
    json list = json::array();
    for (const auto& v : store->list()) list.push_back(volumeJson(v));
    res.set_content(json{{"volumes", list}}.dump(), "application/json");
  });
  auto withVolume = [&](const httplib::Request& req, httplib::Response& res) -> std::optional<haze::StoredVolume> {
    const std::string id = req.matches[1];
    if (!haze::VolumeStore::isValidId(id)) {
      sendError(res, 400, "invalid_id", "a volume id is 64 lower-case hex digits", "id");
      return std::nullopt;
    }
    auto volume = store->find(id);
    if (!volume) sendError(res, 404, "not_found", "no volume " + id, "id");
    return volume;
  };
  server.Get(R"(/v1/volumes/([^/]+))", [&](const httplib::Request& req, httplib::Response& res) {
    if (auto v = withVolume(req, res)) res.set_content(volumeJson(*v).dump(), "application/json");
  });
  server.Delete(R"(/v1/volumes/([^/]+))", [&](const httplib::Request& req, httplib::Response& res) {
    if (auto v = withVolume(req, res)) {
      store->remove(v->id);
      res.set_content(json{{"deleted", v->id}}.dump(), "application/json");
    }
  });

  // Renders `body`; `pathId` is the id from /v1/volumes/{id}/render, empty for /v1/render.
  auto renderRoute = [&](const std::string& body, const std::string& pathId, httplib::Response& res) {
    haze::Stopwatch renderClock;
    if (body.size() > config.maxJsonBytes)
      return sendError(res, 413, "payload_too_large",
                       "render requests are at most " + std::to_string(config.maxJsonBytes) + " bytes");
    json scene = json::parse(body, nullptr, false);
    if (scene.is_discarded()) return sendError(res, 400, "invalid_scene", "the body is not valid JSON", "scene");
    if (!pathId.empty() && scene.is_object()) {
      if (!scene.contains("volume")) scene["volume"] = pathId;
      else if (scene["volume"] != pathId)
        return sendError(res, 400, "invalid_scene", "must match the id in the path", "volume");
    }
    haze::Scene parsed = haze::parseScene(scene);
    if (!haze::VolumeStore::isValidId(parsed.volume))
      return sendError(res, 400, "invalid_scene", "must be a stored volume's id (64 lower-case hex digits)", "volume");
    if (!store->find(parsed.volume)) return sendError(res, 404, "not_found", "no volume " + parsed.volume, "volume");
    auto future = service.submit(parsed);
    if (!future) {
      res.set_header("Retry-After", "1");
      return sendError(res, 503, "queue_full", "the render queue is full; retry shortly");
    }
    haze::RenderResult result = future->get();
    std::string timing;
    for (const auto& [pass, ms] : result.times.ms) {
      char entry[96];
      std::snprintf(entry, sizeof entry, "%s%s;dur=%.2f", timing.empty() ? "" : ", ", pass.c_str(), ms);
      timing += entry;
    }
    res.set_header("Server-Timing", timing);
    const bool mapped = parsed.method == haze::Method::Afm && !parsed.lights.empty();  // else no map exists
    res.set_header("X-Haze-AFM-Cache", !mapped ? "none" : result.afmCacheHit ? "hit" : "miss");
    res.set_header("X-Haze-Volume", parsed.volume);
    const haze::Output& out = parsed.output;
    std::vector<unsigned char> bytes = haze::encodeImage(result.image, out);
    res.set_content(std::string(bytes.begin(), bytes.end()), out.format == "png" ? "image/png" : "image/x-exr");
    metrics.render(renderClock.ms(), result.times);
  };
  server.Post("/v1/render", [&](const httplib::Request& req, httplib::Response& res) { renderRoute(req.body, "", res); });
  server.Post(R"(/v1/volumes/([^/]+)/render)", [&](const httplib::Request& req, httplib::Response& res) {
    if (withVolume(req, res)) renderRoute(req.body, req.matches[1], res);
  });
  server.Get("/metrics", [&](const httplib::Request&, httplib::Response& res) {
    const std::vector<haze::StoredVolume> volumes = store->list();  // one scan of the shared folder
    std::uint64_t bytes = 0;
    for (const haze::StoredVolume& v : volumes) bytes += v.bytes;
    res.set_content(metrics.text(service.stats(), volumes.size(), bytes), "text/plain; version=0.0.4");
  });

  // 3. Listen until SIGTERM or SIGINT; the signal handler only sets a flag.
  std::signal(SIGTERM, onSignal);
  std::signal(SIGINT, onSignal);
  std::signal(SIGPIPE, SIG_IGN);
  const int port = config.port == 0 ? server.bind_to_any_port(config.host) : config.port;
  if (port <= 0 || (config.port != 0 && !server.bind_to_port(config.host, config.port))) {
    std::cerr << "haze-server: cannot listen on " << config.host << ":" << config.port << "\n";
    return 1;
  }
  std::cerr << "haze-server: listening on http://" << config.host << ":" << port << ", data in "
            << config.dataDir << (config.token.empty() ? "" : ", token required") << "\n";
  std::thread watcher([&] {
    while (!stopRequested) std::this_thread::sleep_for(std::chrono::milliseconds(50));
    service.stop();  // queued renders still finish; new ones get 503
    server.stop();
  });
  server.listen_after_bind();
  stopRequested = true;
  watcher.join();
  std::cerr << "haze-server: stopped\n";
  return 0;
}

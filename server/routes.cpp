// The HTTP API; see routes.h. Handlers never touch GL: renders go through the RenderService's
// queue to its one GL thread. Every body is bounded before it is read: the pre-routing handler
// refuses a Content-Length over the route's cap, and bodies are read through content readers
// that stop at the cap (chunked bodies included).
#include "routes.h"

#include <nlohmann/json.hpp>

#include "error.h"
#include "volume_id.h"
#include "web_assets.h"

namespace haze {
namespace {

using nlohmann::json;

constexpr std::size_t kMaxHeaders = 64;

int httpStatus(ErrorCode code) {
  switch (code) {
    case ErrorCode::InvalidScene: return 400;
    case ErrorCode::InvalidVolume: return 400;
    case ErrorCode::NotOpenVdb: return 415;
    case ErrorCode::VolumeTooLarge: return 413;
    case ErrorCode::NotFound: return 404;
    case ErrorCode::GpuUnavailable: return 503;
    case ErrorCode::Internal: return 500;
  }
  return 500;
}

// The error JSON of docs/API.md, for the HTTP-level refusals that are not haze::Errors.
void sendError(httplib::Response& res, int status, const std::string& code, const std::string& message,
               const std::string& field = "") {
  res.status = status;
  json body = {{"error", {{"code", code}, {"message", message}, {"field", field.empty() ? json(nullptr) : json(field)}}}};
  res.set_content(body.dump(), "application/json");
}

void sendError(httplib::Response& res, const Error& e) {
  // The subject travels as the field.
  sendError(res, httpStatus(e.code()), errorCodeName(e.code()), e.message(), e.subject());
}

json volumeJson(const StoredVolume& v) {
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
  if (p.rfind("/web/", 0) == 0) return "/web/{name}";
  if (p.rfind("/v1/volumes/", 0) == 0) return p.size() > 12 + 64 ? "/v1/volumes/{id}/render" : "/v1/volumes/{id}";
  return p;
}

// The declared body size; an unparsable Content-Length counts as too large.
std::uint64_t contentLength(const httplib::Request& req) {
  if (!req.has_header("Content-Length")) return 0;
  const std::string value = req.get_header_value("Content-Length");
  std::uint64_t n = 0;
  for (char c : value) {
    if (c < '0' || c > '9' || n > (std::uint64_t(1) << 60)) return UINT64_MAX;
    n = n * 10 + std::uint64_t(c - '0');
  }
  return value.empty() ? UINT64_MAX : n;
}

// The web page and its assets: static, so they load without the token (the API calls they
// make carry it).
bool isStatic(const httplib::Request& req) {
  return (req.method == "GET" || req.method == "HEAD") && (req.path == "/" || req.path.rfind("/web/", 0) == 0);
}

std::string mimeType(const std::string& name) {
  if (name.ends_with(".html")) return "text/html; charset=utf-8";
  if (name.ends_with(".js")) return "text/javascript; charset=utf-8";
  if (name.ends_with(".css")) return "text/css; charset=utf-8";
  if (name.ends_with(".png")) return "image/png";
  if (name.ends_with(".svg")) return "image/svg+xml";
  return "application/octet-stream";
}

// An embedded file of server/web/, or a 404.
void sendWebFile(const std::string& name, httplib::Response& res) {
  auto file = embeddedFile(name);
  if (!file) return sendError(res, 404, "not_found", "no file web/" + name);
  res.set_header("Cache-Control", "no-cache");
  res.set_header("X-Content-Type-Options", "nosniff");
  res.set_header("Content-Security-Policy",
                 "default-src 'self'; img-src 'self' blob: data:; object-src 'none'; base-uri 'none'; frame-ancestors 'self'");
  res.set_content(file->data(), file->size(), mimeType(name).c_str());
}

bool isUpload(const httplib::Request& req) { return req.method == "POST" && req.path == "/v1/volumes"; }

// The body through `reader`, at most `cap` bytes; a longer one is refused (413) without
// reading on, and nothing is returned.
std::optional<std::string> readBody(const httplib::ContentReader& reader, std::uint64_t cap, httplib::Response& res) {
  std::string body;
  bool over = false;
  reader([&](const char* data, std::size_t length) {
    if (body.size() + length > cap) return !(over = true);
    body.append(data, length);
    return true;
  });
  if (!over) return body;
  res.set_header("Connection", "close");  // the rest of the body is not read
  sendError(res, 413, "payload_too_large", "request bodies other than uploads are at most " + std::to_string(cap) + " bytes");
  return std::nullopt;
}

// The stored volume the path names, or an error response and nothing.
std::optional<StoredVolume> pathVolume(const httplib::Request& req, const VolumeStore& store, httplib::Response& res) {
  const std::string id = req.matches[1];
  if (!isVolumeId(id)) {
    sendError(res, 400, "invalid_id", "a volume id is 64 lower-case hex digits", "id");
    return std::nullopt;
  }
  auto volume = store.find(id);
  if (!volume) sendError(res, 404, "not_found", "no volume " + id, "id");
  return volume;
}

}  // namespace

void addRoutes(httplib::Server& server, const ServerConfig& config, VolumeStore& store, RenderService& service,
               Metrics& metrics) {
  // Bounds and authentication, before any body is read.
  thread_local Stopwatch requestClock;
  server.set_pre_routing_handler([&](const httplib::Request& req, httplib::Response& res) {
    requestClock = Stopwatch();
    using Handled = httplib::Server::HandlerResponse;
    if (req.headers.size() > kMaxHeaders) {
      res.set_header("Connection", "close");
      sendError(res, 431, "headers_too_large", "at most " + std::to_string(kMaxHeaders) + " header fields");
      return Handled::Handled;
    }
    const std::uint64_t cap = isUpload(req) ? config.maxUploadBytes : config.maxJsonBytes;
    if (contentLength(req) > cap) {
      res.set_header("Connection", "close");  // the body is never read
      sendError(res, 413, "payload_too_large",
                isUpload(req) ? "uploads are at most " + std::to_string(cap >> 20) + " MiB"
                              : "request bodies other than uploads are at most " + std::to_string(cap) + " bytes");
      return Handled::Handled;
    }
    if (config.token.empty() || req.path == "/healthz" || isStatic(req)) return Handled::Unhandled;
    const std::string header = req.get_header_value("Authorization");
    const std::string prefix = "Bearer ";
    if (header.rfind(prefix, 0) == 0 && constantTimeEqual(header.substr(prefix.size()), config.token))
      return Handled::Unhandled;
    res.set_header("WWW-Authenticate", "Bearer");
    sendError(res, 401, "unauthorized", "a valid 'Authorization: Bearer <token>' header is required");
    return Handled::Handled;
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
    const GpuInfo& gpu = service.gpu();
    json body = {{"status", "ok"},
                 {"gl", {{"vendor", gpu.vendor}, {"renderer", gpu.renderer}, {"version", gpu.version}}},
                 {"egl_platform", gpu.platform}};
    res.set_content(body.dump(), "application/json");
  });

  // The web page: index.html at / (its URLs are relative, so it works under a proxy's path
  // prefix), the rest under /web/.
  server.Get("/", [](const httplib::Request&, httplib::Response& res) { sendWebFile("index.html", res); });
  server.Get(R"(/web/([^/]+))", [](const httplib::Request& req, httplib::Response& res) {
    const std::string name = req.matches[1];
    if (name == "index.html") return sendError(res, 404, "not_found", "the page is at /");
    sendWebFile(name, res);
  });

  // Uploads stream to the store's temporary file, hashed on the way; never held in memory.
  server.Post("/v1/volumes", [&](const httplib::Request&, httplib::Response& res, const httplib::ContentReader& reader) {
    res.set_header("Connection", "close");  // a refused upload's rest is not read; cleared below
    auto [volume, added] = store.put([&](const ChunkSink& sink) { return reader(sink); }, config.maxUploadBytes);
    res.headers.erase("Connection");
    res.status = added ? 201 : 200;
    res.set_header("X-Haze-Volume", volume.id);
    res.set_content(volumeJson(volume).dump(), "application/json");
  });
  server.Get("/v1/volumes", [&](const httplib::Request&, httplib::Response& res) {
    json list = json::array();
    for (const auto& v : store.list()) list.push_back(volumeJson(v));
    res.set_content(json{{"volumes", list}}.dump(), "application/json");
  });
  server.Get(R"(/v1/volumes/([^/]+))", [&](const httplib::Request& req, httplib::Response& res) {
    if (auto v = pathVolume(req, store, res)) res.set_content(volumeJson(*v).dump(), "application/json");
  });
  server.Delete(R"(/v1/volumes/([^/]+))", [&](const httplib::Request& req, httplib::Response& res) {
    if (auto v = pathVolume(req, store, res)) {
      store.remove(v->id);
      res.set_content(json{{"deleted", v->id}}.dump(), "application/json");
    }
  });

  // Renders `body`; `pathId` is the id from /v1/volumes/{id}/render, empty for /v1/render.
  auto renderRoute = [&](const std::string& body, const std::string& pathId, httplib::Response& res) {
    Stopwatch renderClock;
    json scene = json::parse(body, nullptr, false);
    if (scene.is_discarded()) throw Error(ErrorCode::InvalidScene, "scene", "the body is not valid JSON");
    if (!pathId.empty() && scene.is_object()) {
      if (!scene.contains("volume")) scene["volume"] = pathId;
      else if (scene["volume"] != pathId) throw Error(ErrorCode::InvalidScene, "volume", "must match the id in the path");
    }
    Scene parsed = parseScene(scene);
    if (!isVolumeId(parsed.volume))
      throw Error(ErrorCode::InvalidScene, "volume", "must be a stored volume's id (64 lower-case hex digits)");
    if (!store.find(parsed.volume)) throw Error(ErrorCode::NotFound, "volume", "no volume " + parsed.volume);
    auto future = service.submit(parsed);
    if (!future) {
      res.set_header("Retry-After", "1");
      return sendError(res, 503, "queue_full", "the render queue is full; retry shortly");
    }
    RenderResult result = future->get();
    std::string timing;
    for (const auto& [pass, ms] : result.times.ms) {
      char entry[96];
      std::snprintf(entry, sizeof entry, "%s%s;dur=%.2f", timing.empty() ? "" : ", ", pass.c_str(), ms);
      timing += entry;
    }
    res.set_header("Server-Timing", timing);
    res.set_header("X-Haze-AFM-Cache", !readsLightMaps(parsed) ? "none" : result.afmCacheHit ? "hit" : "miss");
    res.set_header("X-Haze-Level", std::to_string(result.level));
    res.set_header("X-Haze-Volume", parsed.volume);
    const Output& out = parsed.output;
    std::vector<unsigned char> bytes = encodeImage(result.image, out);
    res.set_content(std::string(bytes.begin(), bytes.end()), out.format == "png" ? "image/png" : "image/x-exr");
    metrics.render(renderClock.ms(), result.times);
  };
  // The routes outlive this function: they hold renderRoute by value.
  server.Post("/v1/render", [&, renderRoute](const httplib::Request&, httplib::Response& res, const httplib::ContentReader& reader) {
    if (auto body = readBody(reader, config.maxJsonBytes, res)) renderRoute(*body, "", res);
  });
  server.Post(R"(/v1/volumes/([^/]+)/render)",
              [&, renderRoute](const httplib::Request& req, httplib::Response& res, const httplib::ContentReader& reader) {
                if (auto volume = pathVolume(req, store, res))
                  if (auto body = readBody(reader, config.maxJsonBytes, res)) renderRoute(*body, volume->id, res);
              });
  server.Get("/metrics", [&](const httplib::Request&, httplib::Response& res) {
    const std::vector<StoredVolume> volumes = store.list();  // one scan of the shared folder
    std::uint64_t bytes = 0;
    for (const StoredVolume& v : volumes) bytes += v.bytes;
    res.set_content(metrics.text(service.stats(), volumes.size(), bytes), "text/plain; version=0.0.4");
  });
}

}  // namespace haze

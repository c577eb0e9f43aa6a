// haze-server: config, then the store, the render thread and the routes (routes.cpp), then
// listen until SIGTERM.
#include <httplib.h>

#include <atomic>
#include <chrono>
#include <csignal>
#include <iostream>
#include <optional>
#include <thread>

#include "config.h"
#include "error.h"
#include "metrics.h"
#include "render_service.h"
#include "routes.h"
#include "store.h"

namespace {

std::atomic<bool> stopRequested{false};
void onSignal(int) { stopRequested = true; }

}  // namespace

int main(int argc, char** argv) {
  // 1. Config.
  haze::ServerConfig config;
  if (std::optional<int> status = haze::serverCommandLine(config).parseOrStatus(argc, argv)) return *status;
  std::unique_ptr<haze::VolumeStore> store;
  try {
    store = std::make_unique<haze::VolumeStore>(config.dataDir, haze::defaultInspector(), config.inspectLimits);
  } catch (const std::exception& e) {
    std::cerr << "haze-server: cannot open the data dir " << config.dataDir << ": " << e.what() << "\n";
    return 2;
  }
  haze::RenderService service(*store, config.queueCapacity, config.gpuVolumeBytes, config.afmCacheBytes);
  try {
    const haze::GpuInfo& gpu = service.gpu();
    std::cerr << "haze-server: " << gpu.renderer << " (" << gpu.version << ") on the EGL " << gpu.platform
              << " platform\n";
  } catch (const haze::Error& e) {
    std::cerr << "haze-server: " << e.what() << "\n";
    return 1;
  }
  haze::Metrics metrics;

  // 2. Routes, and enough connection threads that idle or slow clients cannot starve the rest.
  httplib::Server server;
  server.new_task_queue = [&config] { return new httplib::ThreadPool(config.connections); };
  server.set_payload_max_length(config.maxUploadBytes + 1);  // the routes check their own caps first
  // One request per connection: after an early refusal httplib would parse the unread rest of
  // the body as further requests. Renders take far longer than a connection set-up.
  server.set_keep_alive_max_count(1);
  server.set_read_timeout(config.timeoutSeconds, 0);
  server.set_write_timeout(config.timeoutSeconds, 0);
  haze::addRoutes(server, config, *store, service, metrics);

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
  // httplib's stop() does nothing before listen_after_bind() runs, so a signal that arrives
  // right after the "listening" line would be lost: stop until the listen loop has returned.
  std::atomic<bool> listenReturned{false};
  std::thread watcher([&] {
    while (!stopRequested) std::this_thread::sleep_for(std::chrono::milliseconds(50));
    service.stop();  // queued renders still finish; new ones get 503
    while (!listenReturned) {
      server.stop();
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
  });
  server.listen_after_bind();
  listenReturned = true;
  stopRequested = true;
  watcher.join();
  std::cerr << "haze-server: stopped\n";
  return 0;
}

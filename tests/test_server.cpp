// haze-server over HTTP: the real server binary on a free port with a temporary data dir.
#include <httplib.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <netinet/in.h>
#include <unistd.h>

#include <atomic>
#include <cstring>
#include <chrono>
#include <fstream>
#include <sstream>
#include <thread>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "sha256.h"

namespace {

namespace fs = std::filesystem;
using nlohmann::json;

std::string readFile(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  std::stringstream buffer;
  buffer << in.rdbuf();
  return buffer.str();
}

const fs::path kData = HAZE_TEST_DATA_DIR;
const std::string kTorus = readFile(kData / "Autodesk_arnold-usd_torus01.vdb");
const std::string kTorusId = haze::sha256Hex(kTorus);

fs::path makeTempDir() {
  std::string pattern = (fs::temp_directory_path() / "haze-server-test-XXXXXX").string();
  return mkdtemp(pattern.data());
}

// A haze-server child process on a port it picks itself (--port 0), read off the line it
// prints at start; stopped (SIGTERM) when destroyed. Without a data dir it makes a temporary
// one and removes it afterwards. Its stderr (the request log) is passed on to ours.
class Server {
 public:
  explicit Server(std::vector<std::string> extra = {}, fs::path dataDir = {}) : ownsDataDir_(dataDir.empty()) {
    ::signal(SIGPIPE, SIG_IGN);  // a server that closes a refused upload's connection must not kill the test
    dataDir_ = ownsDataDir_ ? makeTempDir() : dataDir;
    std::vector<std::string> args = {HAZE_SERVER_BINARY, "--port", "0", "--data-dir", dataDir_.string()};
    args.insert(args.end(), extra.begin(), extra.end());
    int err[2];
    if (::pipe(err) != 0) throw std::runtime_error("pipe");
    pid_ = ::fork();
    if (pid_ == 0) {
      ::dup2(err[1], STDERR_FILENO);
      ::close(err[0]);
      std::vector<char*> argv;
      for (auto& a : args) argv.push_back(a.data());
      argv.push_back(nullptr);
      ::execv(argv[0], argv.data());
      ::_exit(127);
    }
    ::close(err[1]);
    log_ = ::fdopen(err[0], "r");
    const std::string marker = "listening on http://127.0.0.1:";
    char line[4096];
    while (port_ == 0 && std::fgets(line, sizeof line, log_)) {
      std::fputs(line, stderr);
      if (const char* at = std::strstr(line, marker.c_str())) port_ = std::atoi(at + marker.size());
    }
    forward_ = std::thread([this] {
      char rest[4096];
      while (std::fgets(rest, sizeof rest, log_)) std::fputs(rest, stderr);
    });
    if (port_ == 0) ADD_FAILURE() << "haze-server did not print its port";
  }
  ~Server() {
    stop(SIGTERM);
    if (ownsDataDir_) fs::remove_all(dataDir_);
  }

  // Sends `signal` and waits for the process; returns its wait status.
  int stop(int signal) {
    if (pid_ <= 0) return 0;
    ::kill(pid_, signal);
    int status = 0;
    ::waitpid(pid_, &status, 0);
    pid_ = -1;
    if (forward_.joinable()) forward_.join();  // the pipe ends with the process
    std::fclose(log_);
    return status;
  }

  httplib::Client client(const std::string& token = "") const {
    httplib::Client c("127.0.0.1", port_);
    c.set_read_timeout(120, 0);
    if (!token.empty()) c.set_bearer_token_auth(token.c_str());
    return c;
  }
  int port() const { return port_; }
  const fs::path& dataDir() const { return dataDir_; }

 private:
  int port_ = 0;
  pid_t pid_ = -1;
  bool ownsDataDir_;
  fs::path dataDir_;
  FILE* log_ = nullptr;
  std::thread forward_;
};

// A raw connection to the server, for what an HTTP client library would not send.
class RawConnection {
 public:
  explicit RawConnection(int port) : fd_(::socket(AF_INET, SOCK_STREAM, 0)) {
    sockaddr_in address{};
    address.sin_family = AF_INET;
    address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    address.sin_port = htons(std::uint16_t(port));
    connected_ = ::connect(fd_, reinterpret_cast<sockaddr*>(&address), sizeof address) == 0;
    timeval timeout{10, 0};
    ::setsockopt(fd_, SOL_SOCKET, SO_RCVTIMEO, &timeout, sizeof timeout);
  }
  ~RawConnection() { ::close(fd_); }
  RawConnection(const RawConnection&) = delete;
  RawConnection& operator=(const RawConnection&) = delete;

  bool send(const std::string& bytes) { return connected_ && ::send(fd_, bytes.data(), bytes.size(), MSG_NOSIGNAL) == ssize_t(bytes.size()); }
  // Everything the server sends until it closes the connection or 10 s pass.
  std::string receive() {
    std::string out;
    char buffer[4096];
    for (ssize_t n; (n = ::recv(fd_, buffer, sizeof buffer, 0)) > 0;) out.append(buffer, std::size_t(n));
    return out;
  }

 private:
  int fd_;
  bool connected_ = false;
};

// Seconds /healthz takes to answer 200 on a fresh connection (a failure is a test failure).
// Tests bound it at kHealthzSeconds: a server whose connection slots are all held answers only
// after its 15 s timeout, while a loaded 2-core CI machine has been measured at 1.02 s.
constexpr double kHealthzSeconds = 3.0;
double healthzSeconds(const Server& server) {
  auto c = server.client();
  auto start = std::chrono::steady_clock::now();
  auto health = c.Get("/healthz");
  double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_TRUE(health && health->status == 200) << "/healthz did not answer 200";
  return seconds;
}

httplib::Result upload(httplib::Client& c, const std::string& bytes) {
  return c.Post("/v1/volumes", bytes, "application/octet-stream");
}

httplib::Result render(httplib::Client& c, json scene) {
  return c.Post("/v1/render", scene.dump(), "application/json");
}

json smallScene() {
  return {{"volume", kTorusId},
          {"medium", {{"density_scale", 0.2}}},
          {"quality", "draft"},
          {"output", {{"width", 64}, {"height", 36}}}};
}

json errorOf(const httplib::Result& r) { return json::parse(r->body)["error"]; }

// Width and height from a PNG's IHDR chunk.
std::pair<int, int> pngSize(const std::string& png) {
  auto be32 = [&](std::size_t at) {
    return (std::uint32_t(std::uint8_t(png[at])) << 24) | (std::uint32_t(std::uint8_t(png[at + 1])) << 16) |
           (std::uint32_t(std::uint8_t(png[at + 2])) << 8) | std::uint32_t(std::uint8_t(png[at + 3]));
  };
  return {int(be32(16)), int(be32(20))};
}

TEST(Server, UploadListDescribeDelete) {
  Server server;
  auto c = server.client();
  auto first = upload(c, kTorus);
  ASSERT_EQ(first->status, 201);
  json v = json::parse(first->body);
  EXPECT_EQ(v["id"], kTorusId);
  EXPECT_EQ(v["grid"], "voxel_fog_density");
  EXPECT_EQ(v["active_voxels"], 2450);
  EXPECT_TRUE(v["world_bounds"]["min"].is_array());
  auto again = upload(c, kTorus);
  EXPECT_EQ(again->status, 200);
  EXPECT_EQ(json::parse(again->body)["id"], kTorusId);
  auto list = json::parse(c.Get("/v1/volumes")->body)["volumes"];
  ASSERT_EQ(list.size(), 1u);
  EXPECT_EQ(list[0]["id"], kTorusId);
  EXPECT_EQ(c.Get(("/v1/volumes/" + kTorusId).c_str())->status, 200);
  auto bad = c.Get("/v1/volumes/../../etc/passwd");
  EXPECT_NE(bad->status, 200);
  EXPECT_EQ(c.Get("/v1/volumes/not-an-id")->status, 400);
  EXPECT_EQ(c.Get(("/v1/volumes/" + std::string(64, 'a')).c_str())->status, 404);
  EXPECT_EQ(c.Delete(("/v1/volumes/" + kTorusId).c_str())->status, 200);
  EXPECT_EQ(c.Get(("/v1/volumes/" + kTorusId).c_str())->status, 404);
  EXPECT_FALSE(fs::exists(server.dataDir() / "volumes" / (kTorusId + ".vdb")));
}

TEST(Server, RendersPngAndExrWithTimingsAndTheAfmCache) {
  Server server;
  auto c = server.client();
  ASSERT_EQ(upload(c, kTorus)->status, 201);
  json scene = smallScene();
  auto png = render(c, scene);
  ASSERT_EQ(png->status, 200) << png->body;
  EXPECT_EQ(png->get_header_value("Content-Type"), "image/png");
  EXPECT_EQ(png->body.substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8));
  EXPECT_EQ(pngSize(png->body), std::make_pair(64, 36));
  std::string timing = png->get_header_value("Server-Timing");
  EXPECT_NE(timing.find("light_map_0;dur="), std::string::npos) << timing;
  EXPECT_NE(timing.find("camera;dur="), std::string::npos) << timing;
  EXPECT_EQ(timing.find("shadow_map"), std::string::npos) << "no solids, no shadow-map pass: " << timing;
  EXPECT_EQ(png->get_header_value("X-Haze-AFM-Cache"), "miss");

  scene["camera"] = {{"position", {-6, 2, 25}}, {"look_at", {-6, 0, 5}}};
  auto moved = render(c, scene);
  EXPECT_EQ(moved->get_header_value("X-Haze-AFM-Cache"), "hit");
  EXPECT_EQ(moved->get_header_value("Server-Timing").find("light_map"), std::string::npos);
  scene["lights"] = {{{"type", "directional"}, {"direction", {-1, -1, -0.5}}, {"intensity", 3}, {"color", {1, 0.5, 0.2}}}};
  EXPECT_EQ(render(c, scene)->get_header_value("X-Haze-AFM-Cache"), "hit") << "a colour change keeps the map";
  scene["lights"][0]["direction"] = {1, -1, 0};
  EXPECT_EQ(render(c, scene)->get_header_value("X-Haze-AFM-Cache"), "miss") << "a new direction needs a new map";
  // No map at all: dual, or no lights.
  json dual = scene;
  dual["method"] = "dual";
  EXPECT_EQ(render(c, dual)->get_header_value("X-Haze-AFM-Cache"), "none");
  json dark = scene;
  dark["lights"] = json::array();
  EXPECT_EQ(render(c, dark)->get_header_value("X-Haze-AFM-Cache"), "none");
  // Emission: the torus's own grid made to glow, no lights, rendered through the service.
  dark["emission"] = {{"grid", "voxel_fog_density"}, {"color", {1, 0.5, 0.2}}, {"intensity", 2}};
  auto glow = render(c, dark);
  ASSERT_EQ(glow->status, 200) << glow->body;
  EXPECT_EQ(glow->get_header_value("Server-Timing").find("light_map"), std::string::npos);
  EXPECT_EQ(json::parse(c.Get(("/v1/volumes/" + kTorusId).c_str())->body)["emission_grids"], json::array({"voxel_fog_density"}));

  scene["output"]["format"] = "exr";
  auto exr = c.Post(("/v1/volumes/" + kTorusId + "/render").c_str(), scene.dump(), "application/json");
  ASSERT_EQ(exr->status, 200);
  EXPECT_EQ(exr->get_header_value("Content-Type"), "image/x-exr");
  EXPECT_EQ(exr->body.substr(0, 4), std::string("\x76\x2f\x31\x01", 4));

  auto metrics = c.Get("/metrics");
  ASSERT_EQ(metrics->status, 200);
  EXPECT_NE(metrics->body.find("haze_afm_cache_hits_total 3"), std::string::npos) << metrics->body;  // camera, colour, exr
  EXPECT_NE(metrics->body.find("haze_afm_cache_misses_total 2"), std::string::npos);
  EXPECT_NE(metrics->body.find("haze_requests_total{route=\"/v1/render\",status=\"200\"} 7"), std::string::npos);  // 4 + dual, dark, glow
  EXPECT_NE(metrics->body.find("haze_stored_volumes 1"), std::string::npos);
}

// A light map is the same for every camera, so a camera moved into the volume's box, within
// it or back out is a cache hit, as any change of camera is (docs/API.md).
TEST(Server, ACameraMovedIntoTheBoxIsAHit) {
  Server server;
  auto c = server.client();
  ASSERT_EQ(upload(c, kTorus)->status, 201);
  json scene = smallScene();
  const json outside = {{"position", {-6, 2, 25}}, {"look_at", {-6, 0, 5}}};
  scene["camera"] = outside;
  EXPECT_EQ(render(c, scene)->get_header_value("X-Haze-AFM-Cache"), "miss");
  scene["camera"] = {{"position", {-6, 0.5, 4}}, {"look_at", {-2, 0, 5}}};
  auto inside = render(c, scene);
  ASSERT_EQ(inside->status, 200) << inside->body;
  EXPECT_EQ(inside->get_header_value("X-Haze-AFM-Cache"), "hit") << "into the box";
  scene["camera"]["position"] = {-5, 0.5, 6};
  EXPECT_EQ(render(c, scene)->get_header_value("X-Haze-AFM-Cache"), "hit") << "elsewhere inside";
  scene["camera"] = outside;
  EXPECT_EQ(render(c, scene)->get_header_value("X-Haze-AFM-Cache"), "hit") << "back out";
}

// A light turned off builds no map (X-Haze-AFM-Cache: none, no light_map pass); turned on, it
// builds one, and a second render reuses it.
TEST(Server, ADarkLightBuildsNoMapUntilItIsTurnedOn) {
  Server server;
  auto c = server.client();
  ASSERT_EQ(upload(c, kTorus)->status, 201);
  json scene = smallScene();
  scene["lights"] = {{{"type", "point"}, {"position", {-6, 1, 5}}, {"intensity", 0}}};
  auto off = render(c, scene);
  ASSERT_EQ(off->status, 200) << off->body;
  EXPECT_EQ(off->get_header_value("X-Haze-AFM-Cache"), "none");
  EXPECT_EQ(off->get_header_value("Server-Timing").find("light_map"), std::string::npos);
  scene["lights"][0]["intensity"] = 40;
  auto on = render(c, scene);
  EXPECT_EQ(on->get_header_value("X-Haze-AFM-Cache"), "miss");
  EXPECT_NE(on->get_header_value("Server-Timing").find("light_map_0;dur="), std::string::npos);
  EXPECT_NE(on->body, off->body);
  EXPECT_EQ(render(c, scene)->get_header_value("X-Haze-AFM-Cache"), "hit");
}

// The level of detail a render used comes back in X-Haze-Level; a coarser level than the file's
// shows its coarsening as a `lod` pass; each level is a resident volume of its own.
TEST(Server, TheLevelOfDetailIsReported) {
  Server server;
  auto c = server.client();
  ASSERT_EQ(upload(c, kTorus)->status, 201);
  json scene = smallScene();
  auto automatic = render(c, scene);
  ASSERT_EQ(automatic->status, 200) << automatic->body;
  const std::string level = automatic->get_header_value("X-Haze-Level");
  EXPECT_TRUE(level == "0" || level == "1" || level == "2") << level;
  scene["quality"] = {{"preset", "draft"}, {"lod", 2}};
  auto coarse = render(c, scene);
  ASSERT_EQ(coarse->status, 200) << coarse->body;
  EXPECT_EQ(coarse->get_header_value("X-Haze-Level"), "2");
  EXPECT_NE(coarse->get_header_value("Server-Timing").find("lod;dur="), std::string::npos);
  scene["quality"]["lod"] = 0;
  auto fine = render(c, scene);
  EXPECT_EQ(fine->get_header_value("X-Haze-Level"), "0");
  EXPECT_EQ(fine->get_header_value("Server-Timing").find("lod;dur="), std::string::npos);
  EXPECT_NE(fine->body, coarse->body);
  auto again = render(c, scene);
  EXPECT_EQ(again->get_header_value("Server-Timing").find("load;dur="), std::string::npos) << "level 0 stays resident";
  scene["quality"]["lod"] = "fine";
  auto bad = render(c, scene);
  EXPECT_EQ(bad->status, 400);
  EXPECT_EQ(errorOf(bad)["field"], "quality.lod");
  auto metrics = c.Get("/metrics");
  EXPECT_EQ(metrics->body.find("haze_gpu_volume_bytes 0\n"), std::string::npos) << metrics->body;
}

TEST(Server, ErrorsAreJsonWithTheStatusAndTheField) {
  Server server({"--max-json-kb", "1", "--max-upload-mb", "1"});
  auto c = server.client();
  ASSERT_EQ(upload(c, kTorus)->status, 201);
  auto expect = [&](const httplib::Result& r, int status, const std::string& code, const json& field) {
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, status) << r->body;
    json e = errorOf(r);
    EXPECT_EQ(e["code"], code) << r->body;
    EXPECT_EQ(e["field"], field) << r->body;
    EXPECT_TRUE(e["message"].is_string());
  };
  expect(c.Post("/v1/render", "{not json", "application/json"), 400, "invalid_scene", "scene");
  json s = smallScene();
  s["colour"] = 1;
  expect(render(c, s), 400, "invalid_scene", "colour");
  s = smallScene();
  s["camera"] = {{"fov_y_deg", 180}};
  expect(render(c, s), 400, "invalid_scene", "camera.fov_y_deg");
  s = smallScene();
  s["volume"] = std::string(64, 'b');
  expect(render(c, s), 404, "not_found", "volume");
  s["volume"] = "../etc/passwd";
  expect(render(c, s), 400, "invalid_scene", "volume");
  expect(c.Post(("/v1/volumes/" + std::string(64, 'c') + "/render").c_str(), smallScene().dump(), "application/json"),
         404, "not_found", "id");
  expect(c.Post(("/v1/volumes/" + kTorusId + "/render").c_str(), json{{"volume", std::string(64, 'd')}}.dump(),
                "application/json"),
         400, "invalid_scene", "volume");
  expect(c.Get("/no/such/route"), 404, "not_found", nullptr);
  expect(upload(c, readFile(kData / "elliotchance_vsql_test.vdb")), 415, "not_openvdb", "body");
  expect(upload(c, readFile(kData / "ImageEngine_cortex_sphere.vdb")), 400, "invalid_volume", "body");
  {
    // Over the 1 MiB cap: answered from the headers and the connection closed, so an HTTP
    // library that writes the whole body first sees a reset; this client reads first.
    const std::string smoke = readFile(kData / "ImageEngine_cortex_smoke.vdb");
    RawConnection connection(server.port());
    connection.send("POST /v1/volumes HTTP/1.1\r\nHost: x\r\nContent-Type: application/octet-stream\r\n"
                    "Content-Length: " + std::to_string(smoke.size()) + "\r\n\r\n");
    EXPECT_EQ(connection.receive().rfind("HTTP/1.1 413", 0), 0u);
  }
  s = smallScene();
  s["grid"] = std::string(2000, 'x');
  expect(render(c, s), 413, "payload_too_large", nullptr);
  // A grid the file lacks names the scene's field, not the store's file.
  s = smallScene();
  s["grid"] = "smoke";
  {
    auto r = render(c, s);
    expect(r, 400, "invalid_scene", "grid");
    const std::string message = json::parse(r->body)["error"]["message"];
    EXPECT_EQ(message.find(server.dataDir().string()), std::string::npos) << "the server's path leaked: " << message;
    EXPECT_NE(message.find("volume " + kTorusId), std::string::npos) << message;
  }
  s = smallScene();
  s["emission"] = {{"grid", "heat"}};
  expect(render(c, s), 400, "invalid_scene", "emission.grid");
  // Refused uploads leave nothing behind.
  EXPECT_EQ(json::parse(c.Get("/v1/volumes")->body)["volumes"].size(), 1u);
  std::size_t files = 0;
  for (const auto& e : fs::directory_iterator(server.dataDir() / "volumes")) files += e.is_regular_file();
  EXPECT_EQ(files, 2u) << "the torus and its description";
  EXPECT_TRUE(fs::is_empty(server.dataDir() / "tmp"));
  // And the server still renders.
  EXPECT_EQ(render(c, smallScene())->status, 200);
}

TEST(Server, VolumesSurviveKillNineAndRestart) {
  const fs::path dataDir = makeTempDir();
  {
    Server server({}, dataDir);
    auto c = server.client();
    ASSERT_EQ(upload(c, kTorus)->status, 201);
    server.stop(SIGKILL);
  }
  // A corrupt file in the store is moved aside, never served.
  std::ofstream(dataDir / "volumes" / (std::string(64, 'e') + ".vdb")) << "garbage";
  Server again({}, dataDir);
  auto c = again.client();
  auto list = json::parse(c.Get("/v1/volumes")->body)["volumes"];
  ASSERT_EQ(list.size(), 1u);
  EXPECT_EQ(list[0]["id"], kTorusId);
  EXPECT_EQ(render(c, smallScene())->status, 200);
  EXPECT_FALSE(fs::is_empty(dataDir / "corrupt"));
  again.stop(SIGTERM);
  fs::remove_all(dataDir);
}

TEST(Server, TokenGuardsEverythingButHealthz) {
  Server server({"--token", "s3cret"});
  auto anonymous = server.client();
  EXPECT_EQ(anonymous.Get("/healthz")->status, 200);
  EXPECT_EQ(anonymous.Get("/v1/volumes")->status, 401);
  EXPECT_EQ(errorOf(anonymous.Get("/metrics"))["code"], "unauthorized");
  auto wrong = server.client("s3creT");
  EXPECT_EQ(wrong.Get("/v1/volumes")->status, 401);
  EXPECT_EQ(upload(wrong, kTorus)->status, 401);
  auto right = server.client("s3cret");
  EXPECT_EQ(right.Get("/v1/volumes")->status, 200);
  EXPECT_EQ(upload(right, kTorus)->status, 201);
}

TEST(Server, ConcurrentClientsGetCorrectImagesAndAFloodGets503) {
  Server server({"--queue", "3"});
  auto c = server.client();
  ASSERT_EQ(upload(c, kTorus)->status, 201);
  const std::string expected = render(c, smallScene())->body;
  // Three clients at once fit the queue, even when all three arrive before the first render
  // starts, and get the same image.
  std::vector<std::thread> threads;
  std::atomic<int> same{0};
  for (int i = 0; i < 3; ++i)
    threads.emplace_back([&] {
      auto client = server.client();
      auto r = render(client, smallScene());
      if (r && r->status == 200 && r->body == expected) same++;
    });
  for (auto& t : threads) t.join();
  EXPECT_EQ(same, 3);
  // A flood of slower renders beyond the queue: some are refused with 503 and Retry-After.
  json slow = smallScene();
  slow["method"] = "dual";
  slow["output"] = {{"width", 320}, {"height", 180}};
  std::atomic<int> ok{0}, refused{0}, other{0};
  threads.clear();
  for (int i = 0; i < 12; ++i)
    threads.emplace_back([&] {
      auto client = server.client();
      auto r = render(client, slow);
      if (r && r->status == 200) ok++;
      else if (r && r->status == 503 && r->get_header_value("Retry-After") == "1") refused++;
      else other++;
    });
  for (auto& t : threads) t.join();
  EXPECT_GT(ok, 0);
  EXPECT_GT(refused, 0);
  EXPECT_EQ(other, 0);
  EXPECT_EQ(c.Get("/healthz")->status, 200);
}

TEST(Server, SigtermLetsTheRenderInFlightFinish) {
  Server server;
  auto c = server.client();
  ASSERT_EQ(upload(c, kTorus)->status, 201);
  json slow = smallScene();
  slow["method"] = "dual";
  slow["output"] = {{"width", 640}, {"height", 360}};
  std::atomic<int> status{0};
  std::thread inFlight([&] {
    auto client = server.client();
    auto r = render(client, slow);
    status = r ? r->status : -1;
  });
  // Signal only once the render thread is busy with it (a fixed sleep would let a fast GPU
  // finish first, and the test would test nothing).
  bool seen = false;
  for (auto until = std::chrono::steady_clock::now() + std::chrono::seconds(30);
       !seen && status == 0 && std::chrono::steady_clock::now() < until;) {
    auto metrics = c.Get("/metrics");
    seen = metrics && metrics->body.find("haze_renders_in_flight 1") != std::string::npos;
  }
  int exit = server.stop(SIGTERM);
  inFlight.join();
  ASSERT_TRUE(seen) << "the render was never seen in flight (status " << status << ")";
  EXPECT_TRUE(WIFEXITED(exit) && WEXITSTATUS(exit) == 0) << "wait status " << exit;
  EXPECT_EQ(status, 200);
}

// Bodies over a route's cap are refused from their Content-Length, before a byte is read.
TEST(Server, OversizedBodiesAreRefusedUnread) {
  Server server({"--max-upload-mb", "1", "--max-json-kb", "1"});
  auto refusedWithin = [&](const std::string& head, const std::string& what) {
    RawConnection connection(server.port());
    auto start = std::chrono::steady_clock::now();
    ASSERT_TRUE(connection.send(head)) << what;
    std::string response = connection.receive();  // the server closes after answering
    double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    EXPECT_EQ(response.rfind("HTTP/1.1 413", 0), 0u) << what << ": " << response.substr(0, 200);
    EXPECT_NE(response.find("payload_too_large"), std::string::npos) << what;
    EXPECT_LT(seconds, 1.0) << what;
  };
  refusedWithin("POST /v1/volumes HTTP/1.1\r\nHost: x\r\nContent-Type: application/octet-stream\r\n"
                "Content-Length: 104857600\r\n\r\n",
                "a 100 MB upload over a 1 MiB cap");
  refusedWithin("POST /v1/render HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n"
                "Content-Length: 100000000000000\r\n\r\n",
                "a render body of 1e14 bytes");
  // A chunked render body carries no length: it is read up to the cap, then refused.
  {
    RawConnection connection(server.port());
    std::string chunk(1000, ' ');
    std::string request = "POST /v1/render HTTP/1.1\r\nHost: x\r\nContent-Type: application/json\r\n"
                          "Transfer-Encoding: chunked\r\n\r\n";
    for (int i = 0; i < 3; ++i) request += "3e8\r\n" + chunk + "\r\n";
    ASSERT_TRUE(connection.send(request + "0\r\n\r\n"));
    EXPECT_EQ(connection.receive().rfind("HTTP/1.1 413", 0), 0u);
  }
  // Too many header fields.
  {
    RawConnection connection(server.port());
    std::string request = "GET /v1/volumes HTTP/1.1\r\nHost: x\r\n";
    for (int i = 0; i < 100; ++i) request += "X-Filler-" + std::to_string(i) + ": 1\r\n";
    ASSERT_TRUE(connection.send(request + "\r\n"));
    EXPECT_EQ(connection.receive().rfind("HTTP/1.1 431", 0), 0u);
  }
  auto c = server.client();
  auto health = c.Get("/healthz");
  ASSERT_TRUE(health);
  EXPECT_EQ(health->status, 200);
}

// Clients that connect and go silent hold a connection each, not the server.
TEST(Server, IdleConnectionsLeaveHealthzAnswering) {
  Server server;
  std::vector<std::unique_ptr<RawConnection>> idle;
  for (int i = 0; i < 64; ++i) {
    idle.push_back(std::make_unique<RawConnection>(server.port()));
    ASSERT_TRUE(idle.back()->send("GET /hea")) << "connection " << i;
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(200));  // all 64 accepted and waiting
  EXPECT_LT(healthzSeconds(server), kHealthzSeconds) << "/healthz beside 64 idle connections";
}

// Files that crash or balloon OpenVDB's reader are read in a child process: the upload gets a
// 4xx naming the problem, within 10 s, and the server lives on.
TEST(Server, HostileUploadsLeaveTheServerAlive) {
  Server server;
  auto c = server.client();
  for (const char* name : {"torus01_crashes_reader.vdb", "torus01_balloons_reader.vdb"}) {
    auto start = std::chrono::steady_clock::now();
    auto r = upload(c, readFile(kData / "hostile" / name));
    double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    ASSERT_TRUE(r) << name;
    EXPECT_EQ(r->status / 100, 4) << name << ": " << r->body;
    EXPECT_EQ(json::parse(r->body)["error"]["field"], "body") << name;
    EXPECT_LT(seconds, 10.0) << name;
    std::cerr << name << ": " << r->status << " in " << seconds << " s: " << r->body << "\n";
    auto health = c.Get("/healthz");
    ASSERT_TRUE(health) << "the server died on " << name;
    EXPECT_EQ(health->status, 200);
  }
  EXPECT_EQ(upload(c, kTorus)->status, 201);  // and still stores good files
  EXPECT_TRUE(fs::is_empty(server.dataDir() / "tmp"));
}

// Uploads that trickle in a byte at a time hold a connection each, not the server; uploads
// cut off by SIGKILL leave no volume and no temporary file behind after the restart.
TEST(Server, SlowUploadsAndKillsDuringUploadsLoseNothing) {
  fs::path data = makeTempDir();
  const std::string smoke = readFile(kData / "ImageEngine_cortex_smoke.vdb");
  const std::string head = "POST /v1/volumes HTTP/1.1\r\nHost: x\r\nContent-Type: application/octet-stream\r\n"
                           "Content-Length: " + std::to_string(smoke.size()) + "\r\n\r\n";
  for (int round = 0; round < 3; ++round) {
    Server server({}, data);
    std::vector<std::unique_ptr<RawConnection>> slow;
    for (int i = 0; i < 16; ++i) {
      slow.push_back(std::make_unique<RawConnection>(server.port()));
      ASSERT_TRUE(slow.back()->send(head + smoke.substr(0, std::size_t(1000 * (i + 1)))));
    }
    std::atomic<bool> trickling{true};
    std::thread trickle([&] {  // a byte every 50 ms on each slow upload
      for (std::size_t at = 20000; trickling && at < 20040; ++at) {
        for (auto& connection : slow) connection->send(smoke.substr(at, 1));
        std::this_thread::sleep_for(std::chrono::milliseconds(50));
      }
    });
    EXPECT_LT(healthzSeconds(server), kHealthzSeconds) << "/healthz beside 16 trickling uploads";
    auto c = server.client();
    if (round == 0) {
      EXPECT_EQ(upload(c, kTorus)->status, 201);  // a whole upload still goes through
    }
    trickling = false;
    trickle.join();
    server.stop(SIGKILL);  // mid-upload for all 16
  }
  Server last({}, data);
  auto c = last.client();
  auto list = json::parse(c.Get("/v1/volumes")->body)["volumes"];
  ASSERT_EQ(list.size(), 1u) << "only the complete upload is stored";
  EXPECT_EQ(list[0]["id"], kTorusId);
  EXPECT_TRUE(fs::is_empty(data / "tmp")) << "the killed uploads' temporary files were kept";
  last.stop(SIGTERM);
  fs::remove_all(data);
}

// An upload killed mid-write leaves a temporary file whose lock died with the server: the
// next start removes it at once (another live server's locked files would stay).
TEST(Server, RestartRemovesADeadUploadsTemporaryFile) {
  fs::path data = makeTempDir();
  {
    Server first({}, data);
    fs::path tmp = data / "tmp" / "upload.dead.vdb";
    std::ofstream(tmp) << "half an upload";
    first.stop(SIGKILL);
  }
  EXPECT_FALSE(fs::is_empty(data / "tmp"));
  {
    Server second({}, data);
    EXPECT_TRUE(fs::is_empty(data / "tmp")) << "the dead upload's file was kept";
  }
  fs::remove_all(data);
}

}  // namespace

// Scenario benchmark: the fake controller's memory over many connect/disconnect cycles (each cycle: one connection
// to each of the four ports, closed at once). Prints JSON: RSS and virtual size at start and after each block of
// cycles, and the connection rate. Usage: bench_fake_ur_connections [cycles=10000] [out.json]
#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "leaf_probe/common/json.h"
#include "leaf_probe/fake_ur/fake_ur_controller.h"

namespace {

long statusKb(const std::string& key) {
  std::ifstream in("/proc/self/status");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind(key + ":", 0) == 0) return std::stol(line.substr(key.size() + 1));
  }
  return -1;
}

bool connectAndClose(int port) {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(static_cast<uint16_t>(port));
  ::inet_pton(AF_INET, "127.0.0.1", &addr.sin_addr);
  const bool ok = ::connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)) == 0;
  ::close(fd);
  return ok;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace leaf_probe;
  const int cycles = argc > 1 ? std::stoi(argv[1]) : 10000;
  const std::string out_path = argc > 2 ? argv[2] : "";
  FakeUrControllerConfig config;
  config.urscript_port = config.realtime_port = config.rtde_port = config.dashboard_port = 0;
  config.max_clients_per_port = 64;  // the bound is not under test here: every connection is served
  std::atomic<int> refused{0};
  config.log = [&refused](const std::string& line) {
    if (line.find("refused a connection") != std::string::npos) ++refused;
  };
  auto controller = FakeUrController::start(config);
  if (!controller) {
    std::cerr << controller.error() << "\n";
    return 1;
  }
  const FakeUrPort ports[] = {FakeUrPort::kUrScript, FakeUrPort::kRealtime, FakeUrPort::kRtde, FakeUrPort::kDashboard};
  leaf_probe::Json json;
  json["cycles"] = cycles;
  json["samples"] = leaf_probe::Json::array();
  const auto start = std::chrono::steady_clock::now();
  auto sample = [&](int done) {
    // Let the controller join what has finished before sampling (its listeners reap every <= 50 ms).
    for (int i = 0; i < 200 && (*controller)->clientThreadCount() > 0; ++i) {
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    json["samples"].push_back({{"cycles", done},
                               {"rss_kb", statusKb("VmRSS")},
                               {"vm_size_kb", statusKb("VmSize")},
                               {"threads", statusKb("Threads")},
                               {"client_threads", (*controller)->clientThreadCount()},
                               {"elapsed_s", s}});
  };
  sample(0);
  int failures = 0;
  const int block = std::max(1, cycles / 10);
  for (int c = 1; c <= cycles; ++c) {
    // Keep well fewer connections in flight than the per-port bound, so every one is served (none refused).
    while ((*controller)->clientCount() >= 16) std::this_thread::sleep_for(std::chrono::microseconds(100));
    for (FakeUrPort p : ports) failures += connectAndClose((*controller)->port(p)) ? 0 : 1;
    if (c % block == 0) sample(c);
  }
  if (cycles % block != 0) sample(cycles);
  json["failed_connections"] = failures;
  json["refused_connections"] = refused.load();
  const std::string text = leaf_probe::jsonText(json) + "\n";
  std::cout << text;
  if (!out_path.empty()) std::ofstream(out_path) << text;
  return 0;
}

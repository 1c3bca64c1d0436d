#include "firmware/sim/uwbsim/realtime_run.h"

#include <fcntl.h>
#include <netdb.h>
#include <netinet/in.h>
#include <arpa/inet.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <cctype>
#include <algorithm>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <thread>
#include <memory>
#include <vector>

#include "firmware/sim/uwbsim/pty_console.h"

namespace uwb::sim {
namespace {

std::atomic<bool> g_stop{false};
void OnSignal(int) { g_stop = true; }

int HexDigit(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  return -1;
}

}  // namespace

bool ParseHostPort(const std::string& text, std::string* host, std::string* port) {
  if (text.empty()) return false;
  if (text[0] == '[') {
    const size_t close = text.find(']');
    if (close == std::string::npos) return false;
    *host = text.substr(1, close - 1);
    if (close + 1 < text.size()) {
      if (text[close + 1] != ':' || close + 2 >= text.size()) return false;
      *port = text.substr(close + 2);
    }
    return !host->empty();
  }
  const size_t colon = text.rfind(':');
  if (colon != std::string::npos && text.find(':') == colon) {
    *host = text.substr(0, colon);
    *port = text.substr(colon + 1);
    return !host->empty() && !port->empty();
  }
  *host = text;  // a bare IPv6 address or a host name
  return true;
}

bool LoadPublicKeyHex(const std::string& path, PublicKey* out, std::string* error) {
  std::ifstream in(path);
  if (!in) {
    *error = path + ": cannot read";
    return false;
  }
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::vector<int> digits;
  for (char c : text) {
    if (std::isspace(static_cast<unsigned char>(c))) continue;
    const int d = HexDigit(c);
    if (d < 0) {
      *error = path + ": not a hex public key";
      return false;
    }
    digits.push_back(d);
  }
  if (digits.size() != 2 * out->size()) {
    *error = path + ": expected 64 hex digits, found " + std::to_string(digits.size());
    return false;
  }
  for (size_t i = 0; i < out->size(); ++i) (*out)[i] = uint8_t(digits[2 * i] << 4 | digits[2 * i + 1]);
  return true;
}

int RunRealtime(const Scenario& scenario, const RealtimeOptions& options, std::string* error) {
  addrinfo hints{};
  hints.ai_family = AF_UNSPEC;
  hints.ai_socktype = SOCK_DGRAM;
  addrinfo* res = nullptr;
  const int gai = getaddrinfo(options.gateway_host.c_str(), options.gateway_port.c_str(), &hints, &res);
  if (gai != 0 || res == nullptr) {
    *error = "gateway " + options.gateway_host + ":" + options.gateway_port + ": " + gai_strerror(gai);
    return 2;
  }
  SiteOptions so = options.site;
  so.gateway = true;
  SimSite site(scenario, so);
  std::vector<int> fds;
  const bool loopback_v4 =
      res->ai_family == AF_INET &&
      (ntohl(reinterpret_cast<const sockaddr_in*>(res->ai_addr)->sin_addr.s_addr) >> 24) == 127;
  for (size_t i = 0; i < site.size(); ++i) {
    const int fd = socket(res->ai_family, SOCK_DGRAM, 0);
    if (fd >= 0 && loopback_v4) {
      // Every board from its own address of 127/8 (all of it is the loopback interface on Linux),
      // like boards on a network: uwbd's per-source limits then see boards, not one host. Best
      // effort: without it the board sends from 127.0.0.1.
      sockaddr_in own{};
      own.sin_family = AF_INET;
      own.sin_addr.s_addr = htonl(0x7F000000u | uint32_t((i + 2) & 0x00FFFFFFu));  // 127.0.0.2, ...
      (void)bind(fd, reinterpret_cast<const sockaddr*>(&own), sizeof own);
    }
    if (fd < 0 || connect(fd, res->ai_addr, res->ai_addrlen) != 0) {
      *error = "cannot open a UDP socket to the gateway";
      if (fd >= 0) close(fd);
      for (int f : fds) close(f);
      freeaddrinfo(res);
      return 2;
    }
    fcntl(fd, F_SETFL, fcntl(fd, F_GETFL) | O_NONBLOCK);
    fds.push_back(fd);
    site.platform(i).udp.SetSendHook([fd](const hal::UdpEndpoint&, std::span<const uint8_t> d) {
      (void)send(fd, d.data(), d.size(), 0);  // UDP: a lost datagram is the protocol's business
    });
  }
  freeaddrinfo(res);
  const Status boot = site.Boot();
  if (!boot.ok()) {
    *error = std::string("boot failed: ") + boot.message();
    for (int f : fds) close(f);
    return 2;
  }
  std::vector<std::unique_ptr<PtyConsole>> consoles;
  if (options.console_ptys) {
    for (size_t i = 0; i < site.size(); ++i) {
      ProvisioningRecord rec;
      rec.board = site.firmware(i).provisioning();
      Result<std::unique_ptr<PtyConsole>> c = PtyConsole::Open(rec);
      if (!c.ok()) {
        *error = std::string("console pty: ") + c.status().message();
        for (int f : fds) close(f);
        return 2;
      }
      std::printf("uwbsim: board %#018llx: console %s%s\n",
                  static_cast<unsigned long long>(kDeviceIdBase | site.platform(i).id()), (*c)->slave_path().c_str(),
                  IsFactoryNew(so, site.platform(i).id()) ? " (factory-new)" : "");
      consoles.push_back(std::move(*c));
    }
    std::fflush(stdout);
  }
  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);
  const auto wall0 = std::chrono::steady_clock::now();
  auto last_report = wall0;
  std::vector<uint8_t> buf(2048);
  uint64_t downlinks = 0;
  double max_behind_ms = 0;
  // What the operator would see on the hardware: commands arriving and the identify LED.
  std::vector<uint32_t> commands_seen(site.size(), 0);
  std::vector<bool> led_on(site.size(), false);
  std::vector<uint32_t> boots(site.size(), 0);
  for (size_t i = 0; i < site.size(); ++i) boots[i] = site.firmware(i).counters().boots;
  while (!g_stop) {
    const auto now = std::chrono::steady_clock::now();
    const double elapsed = std::chrono::duration<double>(now - wall0).count();
    if (options.duration_s > 0 && elapsed >= options.duration_s) break;
    for (size_t i = 0; i < fds.size(); ++i) {
      for (;;) {
        const ssize_t n = recv(fds[i], buf.data(), buf.size(), 0);
        if (n <= 0) break;
        ++downlinks;
        site.platform(i).udp.Deliver(std::span<const uint8_t>(buf.data(), size_t(n)));
      }
    }
    for (size_t i = 0; i < consoles.size(); ++i) {
      const GatewaySession& session = site.firmware(i).session();
      if (consoles[i]->Poll(session.has_identity() ? &session.public_key() : nullptr) != PtyConsole::Event::kReboot) {
        continue;
      }
      // The console's "reboot": the board restarts with the record its console saved.
      site.firmware(i).Reprovision(consoles[i]->stored().board);
      const Status s = site.firmware(i).Boot();
      const BoardProvisioning& p = site.firmware(i).provisioning();
      std::printf("uwbsim: board %#018llx: rebooted from its console (%s, hardware revision %u, %u release keys)\n",
                  static_cast<unsigned long long>(kDeviceIdBase | site.platform(i).id()),
                  s.ok() ? "ok" : s.message(), unsigned(p.hardware_revision), unsigned(p.release_key_count));
    }
    site.world().RunUntil(int64_t(elapsed * double(kPsPerS)));
    // How far the simulation fell behind the wall clock (it runs up to `elapsed`, then this much
    // wall time has passed): above a few ms the site is too big to simulate in real time here.
    const double behind_ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - now).count();
    max_behind_ms = std::max(max_behind_ms, behind_ms);
    for (size_t i = 0; i < site.size(); ++i) {
      const unsigned long long id = kDeviceIdBase | site.platform(i).id();
      const uint32_t booted = site.firmware(i).counters().boots;
      if (booted != boots[i]) {
        boots[i] = booted;
        std::printf("uwbsim: board %#018llx: rebooted (boot %u)\n", id, booted);
      }
      const uint32_t commands = site.firmware(i).session().counters().commands;
      if (commands > commands_seen[i]) {
        std::printf("uwbsim: board %#018llx: command received (%u since boot)\n", id, commands);
      }
      commands_seen[i] = commands;  // a reboot starts the session's counters again
      const bool led = site.platform(i).io.led(0);
      if (led != led_on[i]) {
        led_on[i] = led;
        std::printf("uwbsim: board %#018llx: LED 0 %s\n", id, led ? "on (identify)" : "off");
      }
    }
    std::fflush(stdout);
    if (options.verbose && now - last_report > std::chrono::seconds(5)) {
      last_report = now;
      size_t welcomed = 0, configured = 0;
      for (size_t i = 0; i < site.size(); ++i) {
        welcomed += site.firmware(i).session().welcomed() ? 1 : 0;
        configured += site.firmware(i).has_config() ? 1 : 0;
      }
      std::fprintf(stderr, "uwbsim: t=%.0f s, %zu boards, %zu welcomed, %zu configured, %llu frames\n",
                   elapsed, site.size(), welcomed, configured,
                   static_cast<unsigned long long>(site.world().counters().frames_sent));
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  for (int f : fds) close(f);
  uint64_t uplinks = 0;
  size_t configured = 0;
  for (size_t i = 0; i < site.size(); ++i) {
    uplinks += site.platform(i).udp.sent();
    configured += site.firmware(i).has_config() ? 1 : 0;
  }
  const auto& c = site.world().counters();
  std::printf("uwbsim: done: %zu boards (%zu configured), %llu datagrams sent, %llu received, %llu frames, "
              "%llu collisions, simulation behind the wall clock by at most %.1f ms\n",
              site.size(), configured, static_cast<unsigned long long>(uplinks),
              static_cast<unsigned long long>(downlinks), static_cast<unsigned long long>(c.frames_sent),
              static_cast<unsigned long long>(c.collisions), max_behind_ms);
  std::fflush(stdout);
  return 0;
}

}  // namespace uwb::sim

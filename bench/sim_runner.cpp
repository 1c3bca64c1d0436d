#include "bench/sim_runner.h"

#include <spawn.h>
#include <sys/wait.h>
#include <fcntl.h>

#include <cctype>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <vector>

extern char** environ;

namespace uwb::bench {
namespace {

std::string ReadFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::string Tail(const std::string& text, size_t lines) {
  size_t at = text.size();
  for (size_t n = 0; n <= lines && at > 0; ++n) {
    const size_t nl = text.rfind('\n', at - 1);
    if (nl == std::string::npos) return text;
    at = nl;
  }
  return text.substr(at == 0 ? 0 : at + 1);
}

// Runs argv with stdout and stderr to `log_path`; the exit status, or -1 when it could not start.
int Spawn(const std::vector<std::string>& args, const std::string& log_path, std::string* why) {
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 1, log_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_adddup2(&fa, 1, 2);
  std::vector<char*> argv;
  for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  pid_t pid = 0;
  const int rc = posix_spawn(&pid, argv[0], &fa, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  if (rc != 0) {
    *why = std::strerror(rc);
    return -1;
  }
  int status = 0;
  while (waitpid(pid, &status, 0) < 0) {
    if (errno != EINTR) {
      *why = std::strerror(errno);
      return -1;
    }
  }
  if (WIFEXITED(status)) return WEXITSTATUS(status);
  *why = "killed by signal " + std::to_string(WTERMSIG(status));
  return 128 + WTERMSIG(status);
}

std::string Trim(std::string_view s) {
  size_t b = 0, e = s.size();
  while (b < e && (s[b] == ' ' || s[b] == '\t' || s[b] == '\r')) ++b;
  while (e > b && (s[e - 1] == ' ' || s[e - 1] == '\t' || s[e - 1] == '\r')) --e;
  return std::string(s.substr(b, e - b));
}

// `[name]` or `[[name]]` (not a line of a multi-line array such as `[2.0, 3.0],`).
bool IsTableHeader(const std::string& t) {
  size_t i = 0;
  while (i < t.size() && i < 2 && t[i] == '[') ++i;
  if (i == 0 || i == t.size()) return false;
  const char c = t[i];
  return std::isalpha(static_cast<unsigned char>(c)) || c == '_' || c == '"' || c == '\'';
}

}  // namespace

Result<UwbsimInfo> ProbeUwbsim(const std::string& path, const std::string& scratch_dir) {
  const std::string log = (std::filesystem::path(scratch_dir) / "uwbsim-help.txt").string();
  std::string why;
  const int rc = Spawn({path, "--help"}, log, &why);
  if (rc != 0) {
    return Status(StatusCode::kNotFound, path + ": cannot run uwbsim --help (" +
                                             (rc < 0 ? why : "exit code " + std::to_string(rc)) +
                                             "); build the uwbsim target or pass --uwbsim PATH");
  }
  UwbsimInfo info;
  info.path = path;
  info.has_seed_option = ReadFile(log).find("--seed") != std::string::npos;
  return info;
}

std::string ScenarioWithSeed(std::string_view toml, uint64_t seed) {
  const std::string line = "seed = " + std::to_string(seed);
  std::string out;
  bool in_sim = false, done = false;
  size_t pos = 0;
  while (pos < toml.size()) {
    size_t nl = toml.find('\n', pos);
    const std::string_view raw = toml.substr(pos, nl == std::string_view::npos ? std::string_view::npos : nl - pos);
    pos = nl == std::string_view::npos ? toml.size() : nl + 1;
    const std::string t = Trim(raw);
    if (IsTableHeader(t)) {
      if (in_sim && !done) {  // [sim] had no seed: add it at the end of the table
        out += line + "\n";
        done = true;
      }
      const std::string header = Trim(t.substr(0, t.find('#')));
      in_sim = header == "[sim]";
    } else if (in_sim && !done && t.rfind("seed", 0) == 0) {
      const std::string rest = Trim(t.substr(4));
      if (!rest.empty() && rest[0] == '=') {
        out += line + "\n";
        done = true;
        continue;
      }
    }
    out.append(raw.data(), raw.size());
    out += '\n';
  }
  if (!done) out += (in_sim ? "" : "\n[sim]\n") + line + "\n";
  return out;
}

Status RunUwbsim(const UwbsimInfo& sim, const std::string& scenario_path, uint64_t seed, double duration_s,
                 const std::string& out_dir) {
  namespace fs = std::filesystem;
  std::error_code ec;
  fs::create_directories(out_dir, ec);
  if (ec) return Status(StatusCode::kInvalidArgument, out_dir + ": " + ec.message());
  std::string scenario = scenario_path;
  std::vector<std::string> args = {sim.path};
  if (sim.has_seed_option) {
    args.insert(args.end(), {"--seed", std::to_string(seed)});
  } else {
    const std::string text = ReadFile(scenario_path);
    if (text.empty()) return Status(StatusCode::kNotFound, scenario_path + ": cannot read");
    scenario = (fs::path(out_dir) / "scenario.toml").string();
    std::ofstream(scenario, std::ios::binary) << ScenarioWithSeed(text, seed);
  }
  char duration[32];
  std::snprintf(duration, sizeof duration, "%g", duration_s);
  args.insert(args.end(), {"--scenario", scenario, "--offline", "--duration", duration, "--out", out_dir, "--quiet"});
  const std::string log = (fs::path(out_dir) / "uwbsim.log").string();
  std::string why;
  const int rc = Spawn(args, log, &why);
  if (rc != 0) {
    return Status(StatusCode::kInternal, "uwbsim " + scenario + " failed (" +
                                             (rc < 0 ? why : "exit code " + std::to_string(rc)) + "): " +
                                             Tail(ReadFile(log), 5));
  }
  return Status::Ok();
}

}  // namespace uwb::bench

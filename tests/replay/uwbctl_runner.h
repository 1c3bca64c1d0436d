// Runs the real `uwbctl` binary as a child process for the replay tests (test-only helper).
#pragma once

#include <filesystem>
#include <string>
#include <vector>

namespace uwb {

struct ProcessResult {
  int exit_code = -1;  // -1 when the child did not exit normally
  std::string out;     // stdout
  std::string err;     // stderr
};

// Runs UWBCTL_PATH with `args` (argv[1..]); stdout/stderr are captured through files in `scratch`.
ProcessResult RunUwbctl(const std::vector<std::string>& args, const std::filesystem::path& scratch);

// A fresh directory under the system temp dir, removed by the destructor.
class TempDir {
 public:
  explicit TempDir(const std::string& tag);
  ~TempDir();
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  const std::filesystem::path& path() const { return path_; }
  // Writes `text` to path()/name and returns the full path.
  std::string Write(const std::string& name, const std::string& text) const;
  std::string File(const std::string& name) const { return (path_ / name).string(); }

 private:
  std::filesystem::path path_;
};

std::string ReadFile(const std::string& path);

}  // namespace uwb

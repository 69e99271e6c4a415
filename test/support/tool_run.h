// Runs one of the package's command-line tools (build/bin/<name>) from a test and captures what it prints and its
// exit status (header-only).
#pragma once

#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

namespace leaf_probe {
namespace test {

struct ToolRun {
  int exit_code = -1;
  std::string out, err;
};

/// build/bin/<tool> seen from build/tests/unit/<test>.
inline std::filesystem::path toolPath(const std::string& tool) {
  return std::filesystem::read_symlink("/proc/self/exe").parent_path() / ".." / ".." / "bin" / tool;
}

/// `tool arguments` through the shell; stderr goes through a file in the temporary folder.
inline ToolRun runTool(const std::string& tool, const std::string& arguments) {
  namespace fs = std::filesystem;
  const fs::path err_file = fs::temp_directory_path() / (tool + "_test_" + std::to_string(getpid()) + ".err");
  const std::string command = toolPath(tool).string() + " " + arguments + " 2>" + err_file.string();
  ToolRun r;
  FILE* pipe = popen(command.c_str(), "r");
  if (!pipe) return r;
  std::array<char, 4096> buffer{};
  size_t n = 0;
  while ((n = fread(buffer.data(), 1, buffer.size(), pipe)) > 0) r.out.append(buffer.data(), n);
  const int status = pclose(pipe);
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  std::ifstream err(err_file);
  r.err.assign(std::istreambuf_iterator<char>(err), std::istreambuf_iterator<char>());
  fs::remove(err_file);
  return r;
}

}  // namespace test
}  // namespace leaf_probe

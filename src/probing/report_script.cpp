#include "leaf_probe/probing/report_script.h"

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <vector>

extern char** environ;

namespace leaf_probe {

namespace {

std::string lastLines(const std::string& text, size_t n) {
  size_t at = text.size();
  while (at > 0 && (text[at - 1] == '\n' || text[at - 1] == ' ')) --at;
  const size_t end = at;
  for (size_t found = 0; at > 0; --at) {
    if (text[at - 1] == '\n' && ++found == n) break;
  }
  return text.substr(at, end - at);
}

}  // namespace

Result<std::string> runReportScript(const std::string& script, const std::string& results_dir,
                                    const std::string& python) {
  if (access(python.c_str(), X_OK) != 0) return Error{python + " not found: no report (scripts/setup installs it)"};
  if (!std::filesystem::exists(script)) return Error{script + " not found: no report"};
  const std::string log = (std::filesystem::path(results_dir) / "report.log").string();
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_adddup2(&actions, STDOUT_FILENO, STDERR_FILENO);
  posix_spawn_file_actions_addopen(&actions, STDIN_FILENO, "/dev/null", O_RDONLY, 0);
  std::vector<std::string> args = {python, script, results_dir, "--tables-only"};
  std::vector<char*> argv;
  for (std::string& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  pid_t pid = 0;
  const int spawned = posix_spawn(&pid, python.c_str(), &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  if (spawned != 0) return Error{"cannot start " + python + " " + script};
  int wstatus = 0;
  while (waitpid(pid, &wstatus, 0) < 0) {
    if (errno != EINTR) return Error{"waiting for " + script + " failed"};
  }
  std::ifstream in(log);
  std::stringstream output;
  output << in.rdbuf();
  if (WIFEXITED(wstatus) && WEXITSTATUS(wstatus) == 0) return output.str();
  if (WIFEXITED(wstatus) && WEXITSTATUS(wstatus) == kReportMissingLibraryExit) {
    return Error{"no report: " + lastLines(output.str(), 1)};
  }
  const std::string how = WIFEXITED(wstatus) ? "exit status " + std::to_string(WEXITSTATUS(wstatus))
                                             : "signal " + std::to_string(WTERMSIG(wstatus));
  return Error{script + " failed (" + how + "; see " + log + "): " + lastLines(output.str(), 1)};
}

}  // namespace leaf_probe

#pragma once
/// \file cli.hpp
/// Test support: run the lamiflow executable and capture its exit code and output.
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace lamiflow::test {

struct Cmd {
  int rc;
  std::string out;
};

/// Runs `lamiflow ARGS` (stdout and stderr together) through a per-process log file.
inline Cmd run_cli(const std::string& args) {
  const std::filesystem::path log =
      std::filesystem::temp_directory_path() / ("lamiflow_cli_" + std::to_string(::getpid()) + ".log");
  const std::string cmd = std::string(LAMIFLOW_BINARY) + " " + args + " > " + log.string() + " 2>&1";
  const int status = std::system(cmd.c_str());
  std::ifstream in(log);
  std::stringstream ss;
  ss << in.rdbuf();
  return {WEXITSTATUS(status), ss.str()};
}

}  // namespace lamiflow::test

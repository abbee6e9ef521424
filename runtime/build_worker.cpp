#include "runtime/build_worker.hpp"

#include <fcntl.h>
#include <spawn.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <exception>
#include <iostream>
#include <string>

#include "runtime/context.hpp"
#include "runtime/kernel_sources.hpp"

extern char** environ;

namespace rayonet {

namespace {

std::vector<std::string>& worker_command() {
  static std::vector<std::string> command;
  return command;
}

}  // namespace

void set_build_worker_command(std::vector<std::string> command) { worker_command() = std::move(command); }

const std::vector<std::string>& build_worker_command() { return worker_command(); }

BuildWorker::BuildWorker(const DeviceInfo& device, const std::string& disk_dir) {
  const std::vector<std::string>& command = build_worker_command();
  if (command.empty() || disk_dir.empty()) return;
  int fds[2];
  if (socketpair(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0, fds) != 0) return;
  std::vector<std::string> args = command;
  args.push_back(std::to_string(device.index));
  args.push_back(disk_dir);
  std::vector<char*> argv;
  for (std::string& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  // The worker's stdin and stdout are its end of the socket (dup2 clears close-on-exec).
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_adddup2(&actions, fds[1], 0);
  posix_spawn_file_actions_adddup2(&actions, fds[1], 1);
  posix_spawn_file_actions_addopen(&actions, 2, "/dev/null", O_WRONLY, 0);
  pid_t pid = -1;
  const int err = posix_spawn(&pid, argv[0], &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  close(fds[1]);
  if (err != 0) {
    close(fds[0]);
    return;
  }
  socket_ = fds[0];
  pid_ = pid;
}

BuildWorker::~BuildWorker() { stop(); }

void BuildWorker::stop() {
  if (socket_ >= 0) close(socket_);
  socket_ = -1;
  if (pid_ > 0) {
    int status = 0;
    while (waitpid(pid_, &status, 0) < 0 && errno == EINTR) {
    }
  }
  pid_ = -1;
}

bool BuildWorker::compile(const ProgramRequest& request) {
  if (!alive()) return false;
  const std::string line = request.source_name + "\t" + request.options + "\n";
  for (std::size_t sent = 0; sent < line.size();) {
    // MSG_NOSIGNAL: a worker that died answers EPIPE instead of killing this process.
    const ssize_t n = send(socket_, line.data() + sent, line.size() - sent, MSG_NOSIGNAL);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      stop();
      return false;
    }
    sent += static_cast<std::size_t>(n);
  }
  std::string answer;
  char c = 0;
  while (answer.size() < 16) {
    const ssize_t n = recv(socket_, &c, 1, 0);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      stop();
      return false;
    }
    if (c == '\n') break;
    answer += c;
  }
  if (answer == "ok") return true;
  if (answer != "failed") stop();
  return false;
}

int serve_build_requests(int device_index, const std::string& disk_dir) {
  try {
    Context ctx(select_device(std::to_string(device_index)), ContextOptions{disk_dir, false});
    std::string line;
    while (std::getline(std::cin, line)) {
      const std::size_t tab = line.find('\t');
      bool ok = tab != std::string::npos;
      if (ok) {
        try {
          const std::string source_name = line.substr(0, tab);
          ctx.programs().program(source_name, kernel_source(source_name), line.substr(tab + 1));
        } catch (const std::exception&) {
          ok = false;  // the parent compiles it again and reports the error
        }
      }
      std::fputs(ok ? "ok\n" : "failed\n", stdout);
      std::fflush(stdout);
    }
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "rayonet build-worker: %s\n", e.what());
    return 1;
  }
}

}  // namespace rayonet

// External planners: `--planner exec:COMMAND` runs a user's program (any language) and talks to
// it over stdin/stdout, one JSON object per line (the protocol is in
// pipeline/perception/README.md, "External planners"). One program runs per process that plans
// (per campaign worker): it is started on the first plan, kept for the next ones, and replaced
// by a fresh one after it timed out, crashed or replied malformed output. Each of those ends the
// plan with PlannerError (the trial's outcome `planner_error`) naming what went wrong and the
// program's own message (its error reply, or the end of its stderr).
#pragma once

#include <sys/types.h>

#include <cstdint>
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>

#include "pipeline/perception/planner.h"
#include "pipeline/perception/planner_error.h"

namespace pb {

inline constexpr const char* kExecPlannerPrefix = "exec:";
inline constexpr const char* kExecProtocol = "pickbench-planner/1";

struct ExecPlannerConfig {
  std::string command;        // run by /bin/sh -c
  double timeout_s = 30.0;    // per request: from the request written to the reply's newline
  double start_timeout_s = 30.0;  // the first request of a fresh program (interpreter start-up)
  std::size_t max_reply_bytes = 4u << 20;  // a longer line is malformed
  int max_handles = 1000;     // more handles in one reply are out of range
};

// One running program with its pipes and the folder its frames are written to. Not copyable;
// the destructor closes its stdin, waits up to 1 s for it to exit, then kills its process group
// and removes the folder.
class ExecProcess {
 public:
  explicit ExecProcess(const ExecPlannerConfig& config);  // starts it; PlannerError when it cannot
  ~ExecProcess();
  ExecProcess(const ExecProcess&) = delete;
  ExecProcess& operator=(const ExecProcess&) = delete;

  // Writes one request line and waits for one reply line (without the newline). Throws
  // PlannerError on a timeout, an exit, a broken pipe or an over-long line; the process is dead
  // afterwards (alive() false).
  std::string Exchange(const std::string& request_line, double timeout_s);

  bool alive() const { return pid_ > 0; }
  pid_t pid() const { return pid_; }
  pid_t owner() const { return owner_; }  // the process that started it (forks must not share)
  int requests() const { return requests_; }
  const std::filesystem::path& folder() const { return folder_; }
  // The last lines of the program's stderr (at most 2 kB), for messages.
  std::string StderrTail() const;
  // Kills the process group now and reaps the program; `why` goes into later messages.
  void Kill();

 private:
  void DrainStderr();
  std::string ExitDescription();

  ExecPlannerConfig config_;
  pid_t pid_ = -1;
  pid_t owner_ = -1;
  int in_fd_ = -1, out_fd_ = -1, err_fd_ = -1;
  std::string out_buffer_, err_tail_;
  int requests_ = 0;
  std::filesystem::path folder_;
};

class ExecPlanner : public GraspPlanner {
 public:
  // Uses this process's program for config.command (started on the first Plan).
  explicit ExecPlanner(ExecPlannerConfig config);

  std::string name() const override { return kExecPlannerPrefix + config_.command; }
  // Writes the frame (rgb.png, depth.png, camera_info.yaml) into the program's folder, sends the
  // request and parses the reply. Throws PlannerError (see the file comment).
  PlanResult Plan(const RgbdFrame& frame, const std::string& target, const GripperSpec& gripper,
                  std::mt19937_64& rng) override;

  // The program this process uses for `command` (nullptr before the first Plan).
  static std::shared_ptr<ExecProcess> ProcessFor(const std::string& command);

 private:
  ExecPlannerConfig config_;
};

// The request line's JSON for one plan (the frame's files already written to `folder`).
nlohmann::json ExecRequest(int id, const std::filesystem::path& folder, const RgbdFrame& frame,
                           const std::string& target, const GripperSpec& gripper, std::uint64_t seed);
// Parses and checks one reply line against the request: the PlanResult, or PlannerError naming
// the first problem (not JSON, a wrong or missing key, a value out of range, an error reply).
PlanResult ParseExecReply(const std::string& line, int id, const std::string& target, const GripperSpec& gripper,
                          const std::string& planner_name, const ExecPlannerConfig& config);

}  // namespace pb

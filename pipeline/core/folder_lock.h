// An exclusive lock on an output folder, so that two pickbench processes never write into the
// same results at once (a second `run` or `run --resume` into a live run would run its trials
// again and interleave trials.jsonl). flock() on FOLDER/.pickbench.lock: the kernel releases
// it when the holder exits, however it ends (kill -9 included), so a stale lock cannot block a
// later --resume. The lock file holds the holder's process id, for the message; it is left in
// place (removing it would race with a process that just opened it).
#pragma once

#include <filesystem>
#include <string>

namespace pb {

inline constexpr const char* kLockFileName = ".pickbench.lock";

// Closes, in a child just forked, its copies of the descriptors of every FolderLock this
// process holds: a flock() belongs to the open file, which a forked child shares, so a
// campaign worker that kept its copy would hold the folder after its parent was killed.
void CloseFolderLocksAfterFork();

class FolderLock {
 public:
  // Takes the lock on `folder` (which must exist) without waiting. Throws InputError
  // "FOLDER is in use by another pickbench process (pid N): ..." when another process holds
  // it, IoError when the lock file cannot be created.
  explicit FolderLock(const std::filesystem::path& folder);
  ~FolderLock();
  FolderLock(const FolderLock&) = delete;
  FolderLock& operator=(const FolderLock&) = delete;

 private:
  int fd_ = -1;
};

}  // namespace pb

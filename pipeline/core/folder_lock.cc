#include "pipeline/core/folder_lock.h"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include "pipeline/core/check.h"

namespace pb {
namespace {

// The descriptors of the locks this process holds (few; a fixed table, safe after fork()).
constexpr int kMaxLocks = 16;
int g_lock_fds[kMaxLocks] = {-1, -1, -1, -1, -1, -1, -1, -1, -1, -1, -1, -1, -1, -1, -1, -1};

void Register(int fd) {
  for (int& slot : g_lock_fds)
    if (slot < 0) {
      slot = fd;
      return;
    }
}

void Unregister(int fd) {
  for (int& slot : g_lock_fds)
    if (slot == fd) slot = -1;
}

}  // namespace

void CloseFolderLocksAfterFork() {
  for (int& slot : g_lock_fds)
    if (slot >= 0) ::close(slot), slot = -1;
}

FolderLock::FolderLock(const std::filesystem::path& folder) {
  const std::filesystem::path file = folder / kLockFileName;
  fd_ = ::open(file.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (fd_ < 0) throw IoError(file.string() + ": cannot create the lock file: " + std::strerror(errno));
  while (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
    if (errno == EINTR) continue;
    const int e = errno;
    std::string holder;
    char buf[32] = {};
    if (e == EWOULDBLOCK && ::pread(fd_, buf, sizeof buf - 1, 0) > 0) holder = std::string(buf, std::strcspn(buf, "\n"));
    ::close(fd_);
    fd_ = -1;
    if (e == EWOULDBLOCK)
      throw InputError(folder.string() + " is in use by another pickbench process" +
                       (holder.empty() ? "" : " (pid " + holder + ")") +
                       ": wait until it ends (then --resume continues it), or choose another --out");
    throw IoError(file.string() + ": cannot lock: " + std::strerror(e));
  }
  Register(fd_);
  // Ours: note who holds it (best effort, for the message above).
  const std::string pid = std::to_string(::getpid()) + "\n";
  if (::ftruncate(fd_, 0) == 0 && ::pwrite(fd_, pid.data(), pid.size(), 0) < 0) {}
}

FolderLock::~FolderLock() {
  if (fd_ >= 0) Unregister(fd_), ::close(fd_);
}

}  // namespace pb

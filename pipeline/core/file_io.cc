#include "pipeline/core/file_io.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <climits>
#include <cerrno>
#include <cstring>

#include "pipeline/core/check.h"

namespace pb {

namespace {

std::string Errno() { return std::strerror(errno); }

bool WriteAll(int fd, const char* p, std::size_t n) {
  while (n > 0) {
    const ssize_t w = ::write(fd, p, n);
    if (w < 0 && errno == EINTR) continue;
    if (w <= 0) {
      if (w == 0) errno = EIO;
      return false;
    }
    p += w;
    n -= static_cast<std::size_t>(w);
  }
  return true;
}

const char* FileKind(mode_t mode) {
  return S_ISREG(mode)    ? "a regular file"
         : S_ISDIR(mode)  ? "a folder"
         : S_ISFIFO(mode) ? "a FIFO"
         : S_ISCHR(mode)  ? "a character device"
         : S_ISBLK(mode)  ? "a block device"
         : S_ISSOCK(mode) ? "a socket"
                          : "not a regular file or folder";
}

}  // namespace

std::string InputFileProblem(const std::filesystem::path& file) {
  if (file.empty()) return "no file name given";
  struct stat st {};
  if (::stat(file.c_str(), &st) != 0) {
    const int e = errno;
    if (e == ENOENT || e == ENOTDIR) return "no such file";
    return std::string("cannot open: ") + std::strerror(e);
  }
  if (!S_ISREG(st.st_mode)) return std::string("is ") + FileKind(st.st_mode) + ", expected a regular file";
  return "";
}

std::string ReadInputFile(const std::filesystem::path& file, const std::string& what,
                          std::size_t max_bytes) {
  const std::string name = file.string();
  if (name.empty()) throw InputError("(empty path): " + what + ": no file name given");
  // O_NONBLOCK: opening a FIFO must not wait for a writer; it is rejected below.
  const int fd = ::open(file.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) {
    const int e = errno;
    if (e == ENOENT) throw InputError(name + ": " + what + ": no such file");
    throw InputError(name + ": " + what + ": cannot open: " + std::strerror(e));
  }
  struct stat st {};
  if (::fstat(fd, &st) != 0) {
    const std::string err = Errno();
    ::close(fd);
    throw IoError(name + ": " + what + ": cannot stat: " + err);
  }
  if (!S_ISREG(st.st_mode)) {
    ::close(fd);
    throw InputError(name + ": " + what + ": is " + FileKind(st.st_mode) + ", expected a regular file");
  }
  if (static_cast<std::size_t>(st.st_size) > max_bytes) {
    ::close(fd);
    throw InputError(name + ": " + what + ": " + std::to_string(st.st_size) + " bytes, more than the limit of " +
                     std::to_string(max_bytes) + " bytes");
  }
  std::string data(static_cast<std::size_t>(st.st_size), '\0');
  std::size_t got = 0;
  while (true) {
    if (got == data.size()) data.resize(std::min(max_bytes + 1, data.size() + 4096));
    const ssize_t n = ::read(fd, data.data() + got, data.size() - got);
    if (n < 0 && (errno == EINTR || errno == EAGAIN)) continue;
    if (n < 0) {
      const std::string err = Errno();
      ::close(fd);
      throw IoError(name + ": " + what + ": read failed: " + err);
    }
    if (n == 0) break;
    got += static_cast<std::size_t>(n);
    if (got > max_bytes) {
      ::close(fd);
      throw InputError(name + ": " + what + ": grew beyond the limit of " + std::to_string(max_bytes) +
                       " bytes while being read");
    }
  }
  ::close(fd);
  data.resize(got);
  return data;
}

int FirstInvalidUtf8Line(std::string_view s) {
  int line = 1;
  for (std::size_t i = 0; i < s.size();) {
    const unsigned char c = static_cast<unsigned char>(s[i]);
    if (c == '\n') ++line;
    if (c == 0) return line;
    std::size_t len = c < 0x80 ? 1 : (c >> 5) == 0x6 ? 2 : (c >> 4) == 0xe ? 3 : (c >> 3) == 0x1e ? 4 : 0;
    if (len == 0 || i + len > s.size()) return line;
    for (std::size_t k = 1; k < len; ++k)
      if ((static_cast<unsigned char>(s[i + k]) >> 6) != 0x2) return line;
    // Overlong encodings and surrogates are invalid too.
    if (len == 2 && c < 0xc2) return line;
    if (len == 3) {
      const unsigned char c1 = static_cast<unsigned char>(s[i + 1]);
      if ((c == 0xe0 && c1 < 0xa0) || (c == 0xed && c1 >= 0xa0)) return line;
    }
    if (len == 4) {
      const unsigned char c1 = static_cast<unsigned char>(s[i + 1]);
      if ((c == 0xf0 && c1 < 0x90) || (c == 0xf4 && c1 >= 0x90) || c > 0xf4) return line;
    }
    i += len;
  }
  return 0;
}

std::string ReadConfigFile(const std::filesystem::path& file, const std::string& what, std::size_t max_bytes) {
  std::string text = ReadInputFile(file, what, max_bytes);
  if (const int line = FirstInvalidUtf8Line(text))
    throw InputError(file.string() + ":" + std::to_string(line) + ": " + what +
                     ": invalid UTF-8 or a NUL byte (config files are UTF-8 text)");
  return text;
}

void CreateDirectories(const std::filesystem::path& dir) {
  if (dir.empty()) return;
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) throw IoError(dir.string() + ": cannot create the folder: " + ec.message());
  if (!std::filesystem::is_directory(dir, ec))
    throw IoError(dir.string() + ": cannot create the folder: a file of that name is in the way");
}

void PrepareOutputFolder(const std::filesystem::path& dir, const std::string& option) {
  const std::string name = dir.string();
  if (name.empty()) throw InputError(option + ": an empty folder name");
  if (name.size() >= PATH_MAX)
    throw InputError(option + " " + name.substr(0, 60) + "...: the path has " + std::to_string(name.size()) +
                     " characters, more than the system's limit of " + std::to_string(PATH_MAX - 1));
  for (const auto& part : dir)
    if (part.string().size() > NAME_MAX)
      throw InputError(option + " " + name.substr(0, 60) + "...: a folder name of " +
                       std::to_string(part.string().size()) + " characters, more than the limit of " +
                       std::to_string(NAME_MAX));
  struct stat st {};
  if (::stat(dir.c_str(), &st) == 0 && !S_ISDIR(st.st_mode))
    throw InputError(option + " " + name + ": is " + FileKind(st.st_mode) + ", expected a folder");
  CreateDirectories(dir);
}

void WriteFile(const std::filesystem::path& file, std::string_view data, bool sync) {
  const int fd = ::open(file.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) throw IoError(file.string() + ": cannot write: " + Errno());
  bool ok = WriteAll(fd, data.data(), data.size());
  if (ok && sync) ok = ::fsync(fd) == 0;
  const int e = ok ? 0 : errno;
  const bool closed = ::close(fd) == 0;
  if (!ok) throw IoError(file.string() + ": cannot write: " + std::strerror(e));
  if (!closed) throw IoError(file.string() + ": cannot write (close): " + Errno());
}

void WriteFileAtomically(const std::filesystem::path& file, std::string_view data, bool sync) {
  const std::filesystem::path tmp = file.string() + ".tmp";
  try {
    WriteFile(tmp, data, sync);
  } catch (...) {
    std::error_code ec;
    std::filesystem::remove(tmp, ec);
    throw;
  }
  if (::rename(tmp.c_str(), file.c_str()) != 0) {
    const std::string err = Errno();
    std::error_code ec;
    std::filesystem::remove(tmp, ec);
    throw IoError(file.string() + ": cannot replace: " + err);
  }
}

void AppendAndSync(int fd, const std::filesystem::path& file, std::string_view data) {
  // Where the file ended: a write that fails part-way (a full disk) is cut back to it, so the
  // file holds whole records only.
  const off_t end = ::lseek(fd, 0, SEEK_END);
  if (!WriteAll(fd, data.data(), data.size()) || ::fsync(fd) != 0) {
    const std::string err = Errno();
    if (end >= 0 && ::ftruncate(fd, end) == 0) ::fsync(fd);
    throw IoError(file.string() + ": cannot append: " + err);
  }
}

}  // namespace pb

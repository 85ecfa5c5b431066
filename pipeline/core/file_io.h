// Files in and out, checked: every input file of pickbench (cells, scenarios, suites, models,
// meshes, records) is read through ReadInputFile, which accepts regular files only (never a
// FIFO, a device or a folder, so nothing blocks or grows without end) up to a size limit; every
// output goes through the writers below, which check each write and name the path and the errno.
#pragma once

#include <cstddef>
#include <filesystem>
#include <string>
#include <string_view>

namespace pb {

inline constexpr std::size_t kMaxConfigBytes = 16u << 20;   // 16 MiB: cells, scenarios, suites
inline constexpr std::size_t kMaxInputBytes = 512u << 20;   // 512 MiB: meshes, models, records

// The whole content of `file`. Throws InputError "FILE: <what>: problem" when it does not
// exist, is not a regular file, is larger than max_bytes, or cannot be opened; IoError when a
// read fails.
std::string ReadInputFile(const std::filesystem::path& file, const std::string& what,
                          std::size_t max_bytes = kMaxInputBytes);

// Why `file` cannot be used as an input file, or "" when it is a regular file: "no such file",
// "is a folder, expected a regular file", "cannot open: Too many levels of symbolic links",
// "cannot open: File name too long", ... (stat() follows symbolic links). For checks that come
// before the file is read (a mesh named in a scenario), so that the message names the key.
std::string InputFileProblem(const std::filesystem::path& file);

// ReadInputFile for configuration text: also rejects invalid UTF-8 and NUL bytes, naming the line.
std::string ReadConfigFile(const std::filesystem::path& file, const std::string& what,
                           std::size_t max_bytes = kMaxConfigBytes);

// The line (1-based) and byte of the first invalid UTF-8 sequence, or 0 when valid.
int FirstInvalidUtf8Line(std::string_view text);

// Creates `dir` and its parents. Throws IoError naming the path and the errno when it cannot
// (a regular file in the way, a read-only file system, a path too long).
void CreateDirectories(const std::filesystem::path& dir);

// Checks and creates an output folder given as `option` (e.g. "--out"): an empty name, a path
// longer than PATH_MAX (or a name longer than NAME_MAX), or something that is not a folder
// (a regular file, /dev/null) is an InputError "OPTION DIR: problem"; a folder that cannot be
// created (a read-only file system, no permission, a full disk) an IoError naming the errno.
void PrepareOutputFolder(const std::filesystem::path& dir, const std::string& option);

// Writes `data` to `file` (created or truncated), checking every write and the close; with
// `sync`, fsync()s it before returning. Throws IoError "FILE: cannot write: <errno text>".
void WriteFile(const std::filesystem::path& file, std::string_view data, bool sync = false);

// Writes `data` under FILE.tmp, fsync()s it (unless !sync) and renames it over `file`, so a
// reader sees the old or the new content, never a torn one. The temporary file is removed on
// failure.
void WriteFileAtomically(const std::filesystem::path& file, std::string_view data, bool sync = true);

// Appends `data` to the open descriptor `fd` (of `file`, for messages) with one checked write
// loop and an fsync. Throws IoError naming the file and the errno, after cutting a partial
// write back (the file keeps whole records only).
void AppendAndSync(int fd, const std::filesystem::path& file, std::string_view data);

}  // namespace pb

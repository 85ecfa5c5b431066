// Checks that stay on in release builds, and the error types the whole project throws.
//
// PB_CHECK(cond, msg) throws pb::CheckError with the failed condition, the place and a
// message built with stream syntax: PB_CHECK(n > 0, "n = " << n). InputError is bad user
// input (a malformed scenario, a missing file): the command line maps it to exit code 2.
#pragma once

#include <sstream>
#include <stdexcept>
#include <string>

namespace pb {

// A violated invariant or bad argument inside the program.
class CheckError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Bad input from the user: names what and where (file:line: key: problem).
class InputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// The physics became invalid (NaN, blow-up, MuJoCo instability warning).
class SimUnstableError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// A device (camera, controller, gripper) did not answer within its timeout.
class TimeoutError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// A device failed: a dropped connection, a malformed reply, a controller fault.
class DeviceError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Reading or writing a file failed at run time (a full disk, a read-only folder): names the
// path and the errno text. Not bad input: the command line maps it to exit code 1.
class IoError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// A scene could not be brought to rest before a pick (it is that trial's outcome, `unsettled`).
class SceneNotSettledError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

namespace internal {
[[noreturn]] inline void ThrowCheck(const char* cond, const char* file, int line,
                                    const std::string& msg) {
  std::ostringstream os;
  os << file << ":" << line << ": check failed: " << cond;
  if (!msg.empty()) os << ": " << msg;
  throw CheckError(os.str());
}
}  // namespace internal

}  // namespace pb

#define PB_CHECK(cond, msg)                                              \
  do {                                                                   \
    if (!(cond)) {                                                       \
      std::ostringstream pb_check_os_;                                   \
      pb_check_os_ << msg;                                               \
      ::pb::internal::ThrowCheck(#cond, __FILE__, __LINE__, pb_check_os_.str()); \
    }                                                                    \
  } while (false)

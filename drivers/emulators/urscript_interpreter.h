// A small URScript interpreter for the emulated UR controller: it parses a program sent to the
// script port and runs it the way the controller runs a program, one controller step per
// motion call, so that the control program drivers/ur/urscript.h generates is exercised as
// text, not as a hand-written stand-in.
//
// The subset: one `def name():` (or `sec name():`) program, or a single top-level statement;
// `while`, `if`/`elif`/`else`, `break`, `continue`, `halt`, `end`; assignments (optionally
// `global`/`local`), list indexing; expressions with ints, floats, booleans (True/False),
// strings, lists, + - * / %, comparisons, and/or/not, calls with positional and keyword
// arguments; comments with #. Built-ins are the host's (see UrEmulator: register reads and
// writes, rtde_set_watchdog, servoj, stopj, sync, sleep, textmsg, get_actual_joint_positions,
// ...). Anything else is a ScriptError naming the line, like the controller's syntax and
// runtime errors.
#pragma once

#include <memory>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace pb::urscript {

// A syntax or runtime error at a line of the program (1-based, 0 when unknown).
class ScriptError : public std::runtime_error {
 public:
  ScriptError(int line, const std::string& what)
      : std::runtime_error(line > 0 ? "line " + std::to_string(line) + ": " + what : what),
        line_(line) {}
  int line() const { return line_; }

 private:
  int line_;
};

// Thrown by the host out of a built-in or BeforeStatement() to end the program at once
// (stopped, replaced, watchdog, safety stop). Not an error.
class ProgramKilled : public std::exception {
 public:
  const char* what() const noexcept override { return "program killed"; }
};

struct Value {
  enum class Kind { kNone, kBool, kInt, kFloat, kString, kList };
  Kind kind = Kind::kNone;
  bool b = false;
  long long i = 0;
  double f = 0.0;
  std::string s;
  std::vector<Value> list;

  static Value None() { return {}; }
  static Value Bool(bool v) { Value x; x.kind = Kind::kBool; x.b = v; return x; }
  static Value Int(long long v) { Value x; x.kind = Kind::kInt; x.i = v; return x; }
  static Value Float(double v) { Value x; x.kind = Kind::kFloat; x.f = v; return x; }
  static Value String(std::string v) { Value x; x.kind = Kind::kString; x.s = std::move(v); return x; }
  static Value List(std::vector<Value> v) { Value x; x.kind = Kind::kList; x.list = std::move(v); return x; }

  bool IsNumber() const { return kind == Kind::kInt || kind == Kind::kFloat; }
  // Numeric value; throws ScriptError(line) for non-numbers.
  double AsNumber(int line, const char* what) const;
  // Text as textmsg prints it.
  std::string ToText() const;
  static std::string KindName(Kind k);
};

using KeywordArgs = std::vector<std::pair<std::string, Value>>;

// What the program can call. Implemented by the emulated controller.
class ScriptHost {
 public:
  virtual ~ScriptHost() = default;
  // A built-in call. Throws ScriptError for unknown names or bad arguments, ProgramKilled to
  // end the program. Motion calls block until the controller has executed them.
  virtual Value Call(const std::string& name, const std::vector<Value>& args,
                     const KeywordArgs& kwargs, int line) = 0;
  // Before each statement: a chance to end the program or to catch a loop without a motion.
  virtual void BeforeStatement(int line) = 0;
};

class Program {
 public:
  // Parses a program. Throws ScriptError with the line for anything outside the subset.
  static Program Parse(const std::string& text);
  const std::string& name() const { return name_; }
  // Runs it to the end (or a halt). Throws ScriptError on a runtime error; lets ProgramKilled
  // through.
  void Run(ScriptHost& host) const;

  struct Node;
  struct Stmt;

 private:
  std::string name_;
  std::shared_ptr<const std::vector<std::unique_ptr<Stmt>>> body_;
};

// Counts block depth to find where a program sent as a stream of lines ends: returns the
// change of depth for one line (+1 for a line starting with def/sec/while/if/thread/for,
// -1 for end, 0 else).
int BlockDepthChange(const std::string& line);

}  // namespace pb::urscript

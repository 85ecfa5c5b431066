// The generated control program, the emulator's URScript interpreter, and the dashboard
// reply parsers: units and fuzzing.
#include <gtest/gtest.h>

#include <random>

#include "drivers/emulators/urscript_interpreter.h"
#include "drivers/ur/dashboard_client.h"
#include "drivers/ur/urscript.h"
#include "pipeline/core/check.h"

namespace pb {
namespace {

using urscript::KeywordArgs;
using urscript::Program;
using urscript::ProgramKilled;
using urscript::ScriptError;
using urscript::Value;

#define EXPECT_THROW_WITH(stmt, type, text)                                       \
  do {                                                                            \
    try {                                                                         \
      stmt;                                                                       \
      ADD_FAILURE() << "no exception from " #stmt;                                \
    } catch (const type& e) {                                                     \
      EXPECT_NE(std::string(e.what()).find(text), std::string::npos) << e.what(); \
    }                                                                             \
  } while (false)

// A host that records calls; register reads come from a script of values per register.
class RecordingHost : public urscript::ScriptHost {
 public:
  std::map<long long, std::vector<long long>> int_inputs;  // popped front to back, last repeats
  std::map<long long, double> float_inputs;
  std::vector<std::string> calls;
  std::map<long long, long long> int_outputs;
  long budget = 100000;

  Value Call(const std::string& name, const std::vector<Value>& args, const KeywordArgs& kw,
             int line) override {
    std::string rec = name + "(";
    for (std::size_t i = 0; i < args.size(); ++i) rec += (i ? ", " : "") + args[i].ToText();
    for (const auto& [k, v] : kw) rec += ", " + k + "=" + v.ToText();
    calls.push_back(rec + ")");
    auto arg = [&](std::size_t i, Value::Kind kind) -> const Value& {
      if (i >= args.size() || args[i].kind != kind) throw ScriptError(line, name + ": bad arguments");
      return args[i];
    };
    if (name == "read_input_integer_register") {
      auto& q = int_inputs[arg(0, Value::Kind::kInt).i];
      if (q.empty()) return Value::Int(0);
      const long long v = q.front();
      if (q.size() > 1) q.erase(q.begin());
      return Value::Int(v);
    }
    if (name == "read_input_float_register") return Value::Float(float_inputs[arg(0, Value::Kind::kInt).i]);
    if (name == "write_output_integer_register") {
      int_outputs[arg(0, Value::Kind::kInt).i] = arg(1, Value::Kind::kInt).i;
      return Value::None();
    }
    if (name == "double_it") return Value::Float(arg(0, Value::Kind::kFloat).f * 2);
    if (name == "fail") throw ScriptError(line, "host refused");
    for (const char* known : {"rtde_set_watchdog", "servoj", "stopj", "sync", "textmsg", "print"}) {
      if (name == known) return Value::None();
    }
    throw ScriptError(line, "unknown function '" + name + "'");
  }
  void BeforeStatement(int) override {
    if (--budget < 0) throw ProgramKilled();
  }
};

UrControlProgramOptions ProgramOptions() {
  UrControlProgramOptions o;
  o.token = 777;
  return o;
}

TEST(UrControlProgram, RunsAsGeneratedThroughTheInterpreter) {
  const std::string text = MakeControlProgram(ProgramOptions());
  const Program p = Program::Parse(text);
  EXPECT_EQ(p.name(), "pickbench_control");
  RecordingHost host;
  host.int_inputs[24] = {1, 1, 0, 2};  // servo, servo, hold, exit
  host.int_inputs[25] = {10, 11, 12, 13, 14};
  for (int i = 0; i < 6; ++i) host.float_inputs[24 + i] = 0.1 * (i + 1);
  p.Run(host);
  // The watchdog is armed on the sequence register with action stop, before the token shows.
  const auto wd = std::find(host.calls.begin(), host.calls.end(),
                            "rtde_set_watchdog(input_int_register_25, 10, stop)");
  ASSERT_NE(wd, host.calls.end()) << ::testing::PrintToString(host.calls);
  const auto token = std::find(host.calls.begin(), host.calls.end(), "write_output_integer_register(24, 777)");
  ASSERT_NE(token, host.calls.end());
  EXPECT_LT(wd, token);
  int servos = 0, stops = 0, syncs = 0;
  for (const auto& c : host.calls) {
    servos += c.rfind("servoj(", 0) == 0;
    stops += c.rfind("stopj(", 0) == 0;
    syncs += c == "sync()";
  }
  EXPECT_EQ(servos, 2);
  EXPECT_EQ(syncs, 1);
  EXPECT_EQ(stops, 2);  // leaving servo for hold, and on exit
  EXPECT_NE(std::find(host.calls.begin(), host.calls.end(),
                      "servoj([0.1, 0.2, 0.3, 0.4, 0.5, 0.6], t=0.008, lookahead_time=0.1, gain=300)"),
            host.calls.end())
      << ::testing::PrintToString(host.calls);
  EXPECT_EQ(host.int_outputs[24], 0);   // exit path clears the token
  EXPECT_GE(host.int_outputs[25], 12);  // echoed sequence
}

TEST(UrControlProgram, StopsOnStaleSetPointsUntilTheHostHolds) {
  const Program p = Program::Parse(MakeControlProgram(ProgramOptions()));
  RecordingHost host;
  // Servo commands whose sequence number stops changing, a hold, then fresh set-points.
  host.int_inputs[24] = {1, 1, 1, 1, 1, 0, 1, 2};
  host.int_inputs[25] = {5, 5, 5, 5, 5, 5, 5, 6, 7};
  p.Run(host);
  std::vector<std::string> motion;
  for (const auto& c : host.calls) {
    if (c.rfind("servoj(", 0) == 0) motion.push_back("servoj");
    if (c.rfind("stopj(", 0) == 0) motion.push_back("stopj");
    if (c == "write_output_integer_register(26, 2)") motion.push_back("state stale");
  }
  // Three set-points with an unchanged sequence are still servoed (late by up to three
  // steps); the fourth stops the arm; servoing resumes only after a hold and a new sequence.
  EXPECT_EQ(motion, (std::vector<std::string>{"servoj", "servoj", "servoj", "state stale", "stopj",
                                              "state stale", "servoj", "stopj"}))
      << ::testing::PrintToString(host.calls);
  EXPECT_EQ(host.int_outputs[26], 0);
}

TEST(UrControlProgram, OptionsOutsideUrsRangesAreRefused) {
  auto o = ProgramOptions();
  o.token = 0;
  EXPECT_THROW_WITH(MakeControlProgram(o), CheckError, "token must be non-zero");
  o = ProgramOptions();
  o.lookahead_time_s = 0.5;
  EXPECT_THROW_WITH(MakeControlProgram(o), CheckError, "lookahead_time_s");
  o = ProgramOptions();
  o.gain = 50;
  EXPECT_THROW_WITH(MakeControlProgram(o), CheckError, "gain");
  o = ProgramOptions();
  o.register_base = 44;
  EXPECT_THROW_WITH(MakeControlProgram(o), CheckError, "register_base");
  o = ProgramOptions();
  o.stale_steps = 0;
  EXPECT_THROW_WITH(MakeControlProgram(o), CheckError, "stale_steps");
  o = ProgramOptions();
  o.name = "Bad Name";
  EXPECT_THROW_WITH(MakeControlProgram(o), CheckError, "must match");
  o = ProgramOptions();
  o.register_base = 0;
  EXPECT_NE(MakeControlProgram(o).find("read_input_float_register(5)"), std::string::npos);
}

// Evaluates through a tiny program that stores into a register (ints only).
long long EvalInt(const std::string& expr) {
  const Program p = Program::Parse("def t():\n  write_output_integer_register(0, " + expr + ")\nend\n");
  RecordingHost host;
  p.Run(host);
  return host.int_outputs[0];
}

TEST(UrScriptInterpreter, Expressions) {
  EXPECT_EQ(EvalInt("1 + 2 * 3"), 7);
  EXPECT_EQ(EvalInt("(1 + 2) * 3"), 9);
  EXPECT_EQ(EvalInt("10 % 4 - -2"), 4);
  EXPECT_EQ(EvalInt("[4, 5, 6][1]"), 5);
  const Program p = Program::Parse(
      "def t():\n"
      "  a = 2.5\n"
      "  b = double_it(a)\n"
      "  if b == 5 and not (a > 3) or False:\n"
      "    write_output_integer_register(1, 1)\n"
      "  elif True:\n"
      "    write_output_integer_register(1, 2)\n"
      "  else:\n"
      "    write_output_integer_register(1, 3)\n"
      "  end\n"
      "  l = [1, 2, 3]\n"
      "  l[2] = 9\n"
      "  i = 0\n"
      "  s = 0\n"
      "  while i < 3:\n"
      "    s = s + l[i]\n"
      "    i = i + 1\n"
      "    if i == 1:\n"
      "      continue\n"
      "    end\n"
      "  end\n"
      "  write_output_integer_register(2, s)\n"
      "  textmsg(\"a\" + \"b\", 1.5)\n"
      "  halt\n"
      "  write_output_integer_register(3, 1)\n"
      "end\n");
  RecordingHost host;
  p.Run(host);
  EXPECT_EQ(host.int_outputs[1], 1);
  EXPECT_EQ(host.int_outputs[2], 12);
  EXPECT_EQ(host.int_outputs.count(3), 0u);  // after halt
  EXPECT_NE(std::find(host.calls.begin(), host.calls.end(), "textmsg(ab, 1.5)"), host.calls.end());
}

TEST(UrScriptInterpreter, SingleLineProgram) {
  const Program p = Program::Parse("stopj(2.0)\n");
  EXPECT_EQ(p.name(), "<line>");
  RecordingHost host;
  p.Run(host);
  EXPECT_EQ(host.calls, std::vector<std::string>{"stopj(2)"});
}

TEST(UrScriptInterpreter, SyntaxErrorsNameTheLine) {
  EXPECT_THROW_WITH(Program::Parse(""), ScriptError, "empty program");
  EXPECT_THROW_WITH(Program::Parse("def p():\n  sync()\n"), ScriptError, "no closing 'end'");
  EXPECT_THROW_WITH(Program::Parse("def p():\n  while True\n  end\nend\n"), ScriptError, "line 2: 'while' line must end with ':'");
  EXPECT_THROW_WITH(Program::Parse("def p():\n  x = 1 +\nend\n"), ScriptError, "line 2: expression expected");
  EXPECT_THROW_WITH(Program::Parse("def p():\n  else:\nend\n"), ScriptError, "'else' without an 'if'");
  EXPECT_THROW_WITH(Program::Parse("def p():\n  f() = 3\nend\n"), ScriptError, "line 2: cannot assign to this expression");
  EXPECT_THROW_WITH(Program::Parse("def p():\n  textmsg(\"abc)\nend\n"), ScriptError, "line 2: unterminated string");
  EXPECT_THROW_WITH(Program::Parse("def p():\n  def q():\n  end\nend\n"), ScriptError, "line 2: 'def' inside");
  EXPECT_THROW_WITH(Program::Parse("def p():\n  x = 1 $ 2\nend\n"), ScriptError, "unexpected character '$'");
  EXPECT_THROW_WITH(Program::Parse("def p():\n  x = 1\xc3\xa9\nend\n"), ScriptError, "line 2: non-ASCII");
  EXPECT_THROW_WITH(Program::Parse("def p(a):\nend\n"), ScriptError, "line 1: program must start");
  EXPECT_THROW_WITH(Program::Parse("def p():\nend\nsync()\n"), ScriptError, "line 3: text after");
  EXPECT_THROW_WITH(Program::Parse("sync()\nsync()\n"), ScriptError, "several top-level lines");
  EXPECT_THROW_WITH(Program::Parse("def p():\n  x\nend\n"), ScriptError, "must be a call or an assignment");
  EXPECT_THROW_WITH(Program::Parse("def p():\n  movel(p[0,0,0,0,0,0])\nend\n"), ScriptError, "pose literals");
  EXPECT_THROW_WITH(Program::Parse("def p():\n  f(a=1, 2)\nend\n"), ScriptError, "positional argument after");
}

TEST(UrScriptInterpreter, RuntimeErrorsNameTheLine) {
  RecordingHost host;
  EXPECT_THROW_WITH(Program::Parse("def p():\n  sync()\n  x = y\nend\n").Run(host), ScriptError,
                    "line 3: variable 'y' is not defined");
  EXPECT_THROW_WITH(Program::Parse("def p():\n  if 1:\n  end\nend\n").Run(host), ScriptError,
                    "line 2: condition must be a bool, got int");
  EXPECT_THROW_WITH(Program::Parse("def p():\n  x = [1][3]\nend\n").Run(host), ScriptError,
                    "list index 3 out of range");
  EXPECT_THROW_WITH(Program::Parse("def p():\n  x = 1 / 0\nend\n").Run(host), ScriptError, "division by zero");
  EXPECT_THROW_WITH(Program::Parse("def p():\n  movej([0,0,0,0,0,0])\nend\n").Run(host), ScriptError,
                    "line 2: unknown function 'movej'");
  EXPECT_THROW_WITH(Program::Parse("def p():\n  x = \"a\" - 1\nend\n").Run(host), ScriptError,
                    "expected a number, got string");
  // An endless loop meets the host's statement budget.
  RecordingHost tight;
  tight.budget = 50;
  EXPECT_THROW(Program::Parse("def p():\n  while True:\n    x = 1\n  end\nend\n").Run(tight), ProgramKilled);
}

TEST(UrScriptInterpreter, BlockDepthFindsTheProgramEnd) {
  int depth = 0;
  std::vector<int> after;
  for (const std::string line : {"def p():", "  while True:", "    if x:  # comment", "    end", "  end", "end"}) {
    depth += urscript::BlockDepthChange(line);
    after.push_back(depth);
  }
  EXPECT_EQ(after, (std::vector<int>{1, 2, 3, 2, 1, 0}));
  EXPECT_EQ(urscript::BlockDepthChange("  end_of = 1"), 0);
  EXPECT_EQ(urscript::BlockDepthChange("# end"), 0);
}

// Mutated control programs and random text: parsing and running end in ScriptError or
// ProgramKilled only.
TEST(UrScriptFuzz, MutatedProgramsGiveClearErrorsOnly) {
  std::mt19937_64 rng(77);
  const std::string base = MakeControlProgram(ProgramOptions());
  const std::string alphabet = "abcdefxyz_01239()[],:=+-*/%<>\"' \n#.eTF";
  int parsed = 0, syntax = 0, runtime = 0;
  for (int iter = 0; iter < 1500; ++iter) {
    std::string text = base;
    const int edits = 1 + static_cast<int>(rng() % 4);
    for (int e = 0; e < edits; ++e) {
      const std::size_t pos = rng() % text.size();
      switch (rng() % 3) {
        case 0: text.erase(pos, 1 + rng() % 3); break;
        case 1: text = text.substr(0, pos) + alphabet[rng() % alphabet.size()] + text.substr(pos); break;
        default: text[pos] = static_cast<char>(rng() % 256); break;
      }
      if (text.empty()) text.push_back('x');
    }
    if (iter % 5 == 0) {  // pure noise
      text.resize(rng() % 200);
      for (char& c : text) c = alphabet[rng() % alphabet.size()];
    }
    try {
      const Program p = Program::Parse(text);
      ++parsed;
      RecordingHost host;
      host.budget = 2000;
      host.int_inputs[24] = {1, 0, 1, 2};
      try {
        p.Run(host);
      } catch (const ScriptError& e) {
        ++runtime;
        EXPECT_GT(std::string(e.what()).size(), 5u);
      } catch (const ProgramKilled&) {
      }
    } catch (const ScriptError& e) {
      ++syntax;
      EXPECT_GT(std::string(e.what()).size(), 5u);
    }
  }
  EXPECT_GT(syntax, 300);
  EXPECT_GT(parsed, 50);
  RecordProperty("parsed", parsed);
  RecordProperty("runtime_errors", runtime);
}

// ---- dashboard replies --------------------------------------------------------------------
TEST(DashboardReplies, ParseTheDocumentedForms) {
  EXPECT_EQ(ParseRobotModeReply("Robotmode: RUNNING"), UrRobotMode::kRunning);
  EXPECT_EQ(ParseRobotModeReply("Robotmode: POWER_OFF"), UrRobotMode::kPowerOff);
  EXPECT_EQ(ParseSafetyModeReply("Safetymode: PROTECTIVE_STOP"), UrSafetyMode::kProtectiveStop);
  EXPECT_EQ(ParseSafetyModeReply("Safetymode: ROBOT_EMERGENCY_STOP"), UrSafetyMode::kRobotEmergencyStop);
  EXPECT_EQ(ParseSafetyModeReply("Safetymode: UNDEFINED_SAFETY_MODE"), UrSafetyMode::kUndefined);
  const auto ps = ParseProgramStateReply("PLAYING pick_place.urp");
  EXPECT_EQ(ps.state, UrRuntimeState::kPlaying);
  EXPECT_EQ(ps.program, "pick_place.urp");
  EXPECT_EQ(ParseProgramStateReply("STOPPED").state, UrRuntimeState::kStopped);
  EXPECT_TRUE(ParseRunningReply("Program running: true"));
  EXPECT_FALSE(ParseRunningReply("Program running: False"));
  EXPECT_THROW_WITH(ParseRobotModeReply("Robotmode: FLYING"), DashboardError, "unknown robot mode in 'Robotmode: FLYING'");
  EXPECT_THROW_WITH(ParseRobotModeReply("Safetymode: NORMAL"), DashboardError, "starting with 'Robotmode:'");
  EXPECT_THROW_WITH(ParseProgramStateReply("RUNNING x"), DashboardError, "must start with STOPPED");
  EXPECT_THROW_WITH(ParseRunningReply("Program running: maybe"), DashboardError, "true or false");
}

TEST(DashboardFuzz, RandomRepliesGiveClearErrorsOnly) {
  std::mt19937_64 rng(5);
  const std::vector<std::string> seeds = {"Robotmode: RUNNING", "Safetymode: NORMAL", "PLAYING x",
                                          "Program running: true"};
  int ok = 0, errors = 0;
  for (int iter = 0; iter < 4000; ++iter) {
    std::string s = seeds[rng() % seeds.size()];
    for (int e = 0; e < 1 + static_cast<int>(rng() % 3); ++e) {
      const std::size_t pos = rng() % (s.size() + 1);
      if (rng() % 2 && !s.empty() && pos < s.size()) {
        s[pos] = static_cast<char>(rng() % 256);
      } else {
        s = s.substr(0, pos) + static_cast<char>(rng() % 256) + s.substr(pos);
      }
    }
    for (auto parse : {+[](const std::string& r) { ParseRobotModeReply(r); },
                       +[](const std::string& r) { ParseSafetyModeReply(r); },
                       +[](const std::string& r) { ParseProgramStateReply(r); },
                       +[](const std::string& r) { ParseRunningReply(r); }}) {
      try {
        parse(s);
        ++ok;
      } catch (const DashboardError& e) {
        ++errors;
        EXPECT_NE(std::string(e.what()).find("dashboard"), std::string::npos);
      }
    }
  }
  EXPECT_GT(errors, 10000);
  EXPECT_GT(ok, 10);
}

}  // namespace
}  // namespace pb

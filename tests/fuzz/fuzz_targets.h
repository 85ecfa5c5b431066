// One fuzz target per parser of pickbench: the text and bytes that come from files and devices.
// Each target feeds its input to the parser and classifies the outcome the way the command line
// would end: accepted (exit 0), refused as bad input (exit 2: pb::InputError, or the drivers'
// protocol errors, which name the reply or the line), a run-time error (exit 1: pb::IoError).
// Anything else - another exception, a CheckError from a violated invariant, a crash, a hang,
// unbounded memory - is a finding: the libFuzzer entry (fuzz_main.cc) aborts on it, and the
// replay test (fuzz_replay_test.cc) fails on it.
//
// The same functions run in two builds: the libFuzzer executables of the clang build
// (tools/fuzz, CTest label `fuzz`), and the replay of the kept cases under tests/data/fuzz/
// in the normal unit tests.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace pb::fuzz {

enum class Outcome { kAccepted = 0, kRunTimeError = 1, kBadInput = 2 };

using Target = Outcome (*)(const std::uint8_t* data, std::size_t size);

struct TargetInfo {
  const char* name;  // also the folder of its kept cases: tests/data/fuzz/<name>/
  Target run;
};

// Every target, by name.
const std::vector<TargetInfo>& Targets();
Target FindTarget(const std::string& name);

// Thrown by a target for an outcome outside the contract (the message says what).
struct Finding {
  std::string what;
};

// Classifies the current exception (call inside a catch block): bad input, run-time error, or
// throws Finding for anything else.
Outcome Classify();

}  // namespace pb::fuzz

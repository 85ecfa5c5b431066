// The perception subcommands of pickbench: train-gmm and eval-perception.
#pragma once

#include <CLI/CLI.hpp>
#include <functional>

namespace pb {

// Adds the subcommands to `app`; the returned function runs the one that was parsed and
// returns its exit code, or -1 when neither was.
std::function<int()> AddPerceptionCommands(CLI::App& app);

}  // namespace pb

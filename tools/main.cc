// The pickbench command line: parses the options and calls the libraries (one file per command,
// tools/*_command*.cc). Exit codes: 0 success, 1 failure at run time (a failed pick, an unmet
// threshold, an unstable simulation, a write that failed), 2 bad input (a malformed file, a bad
// option, a missing file), with a message that names what and where.
#include <cstdio>

#include "pipeline/core/check.h"
#include "tools/commands.h"

int main(int argc, char** argv) {
  CLI::App app{"pickbench: simulation-driven test harness for vision-based bin picking"};
  app.require_subcommand(1);
  const std::vector<pb::CommandRunner> commands = {
      pb::AddRenderCommand(app),      pb::AddPickCommand(app),    pb::AddRunCommands(app),
      pb::AddPerceptionCommands(app), pb::AddPlannersCommand(app), pb::AddCheckCommand(app),
      pb::AddViewCommand(app), pb::AddValidateCommand(app), pb::AddTrainAntipodalCommand(app),
      pb::AddTwinCommand(app), pb::AddSlurmCommands(app)};
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);
    return rc == 0 ? pb::kExitOk : pb::kExitBadInput;
  }
  try {
    for (const auto& run : commands)
      if (const int rc = run(); rc >= 0) return rc;
  } catch (const pb::InputError& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return pb::kExitBadInput;
  } catch (const pb::SimUnstableError& e) {
    std::fprintf(stderr, "error: unstable simulation: %s\n", e.what());
    return pb::kExitFailure;
  } catch (const pb::SceneNotSettledError& e) {
    std::fprintf(stderr, "error: the scene did not settle: %s\n", e.what());
    return pb::kExitFailure;
  } catch (const pb::IoError& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return pb::kExitFailure;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return pb::kExitFailure;
  }
  return pb::kExitOk;
}

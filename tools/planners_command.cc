// pickbench planners: the registered planners, which need a backend with truth, and the detectors.
#include <cstdio>

#include "pipeline/perception/detector_factory.h"
#include "pipeline/perception/planner_registry.h"
#include "tools/commands.h"

namespace pb {

CommandRunner AddPlannersCommand(CLI::App& app) {
  CLI::App* cmd = app.add_subcommand("planners", "list the grasp planners, the detectors and the backends");
  return [cmd]() -> int {
    if (!cmd->parsed()) return -1;
    std::printf("planners (--planner):\n");
    for (const PlannerInfo& p : RegisteredPlanners())
      std::printf("  %-20s %s%s\n", p.name.c_str(), p.needs_truth ? "[needs truth: sim only] " : "",
                  p.description.c_str());
    std::printf("  %-20s %s\n", "NAME+refine", "the shape-matching refine stage over a perception planner (Hong et al.)");
    std::printf("  %-20s %s\n", "exec:COMMAND", "an external planner over stdin/stdout JSON lines (pipeline/perception/README.md)");
    std::printf("detectors (--detector, for gmm_handles): auto (truth_box with truth, else histogram)");
    for (const auto& d : DetectorNames()) std::printf(", %s%s", d.c_str(), d == "truth_box" ? " [needs truth]" : "");
    std::printf("\nbackends (--backend):");
    for (const auto& b : BackendNames()) {
      const auto backend = MakeBackendByName(b);
      std::printf(" %s (%s truth)", b.c_str(), backend->has_truth() ? "with" : "without");
    }
    std::printf("\n");
    return kExitOk;
  };
}

}  // namespace pb

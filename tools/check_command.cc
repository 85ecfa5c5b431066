// pickbench check: settle N seeds of a scenario and report what would spoil a campaign.
#include <cstdio>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "pipeline/core/file_io.h"
#include "sim/scene_check.h"
#include "tools/commands.h"

namespace pb {
namespace {

struct CheckCommand {
  std::filesystem::path scenario;
  std::filesystem::path cell;
  int seeds = 8;
  std::string seed;  // the campaign seed (default 1, as pickbench run)
  std::filesystem::path out;
};

int RunCheck(const CheckCommand& c) {
  const Scenario sc = LoadScenario(c.scenario, CellOption(c.cell));
  SceneCheckOptions o;
  o.seeds = c.seeds;
  if (!c.seed.empty()) o.suite_seed = ParseSeedOption("--seed", c.seed);
  const SceneCheckReport report = CheckScene(sc, o);
  std::printf("%s", report.Text().c_str());
  if (!c.out.empty()) {
    CreateDirectories(c.out);
    WriteFile(c.out / "check.json", report.ToJson().dump(2) + "\n");
    cv::Mat bgr;
    cv::cvtColor(ContactSheet(report, o), bgr, cv::COLOR_RGB2BGR);
    std::vector<unsigned char> png;
    if (!cv::imencode(".png", bgr, png)) throw IoError((c.out / "contact_sheet.png").string() + ": cannot encode");
    WriteFile(c.out / "contact_sheet.png", std::string_view(reinterpret_cast<const char*>(png.data()), png.size()));
    std::printf("wrote %s and %s\n", (c.out / "check.json").string().c_str(), (c.out / "contact_sheet.png").string().c_str());
  }
  return report.ok() ? kExitOk : kExitFailure;
}

}  // namespace

CommandRunner AddCheckCommand(CLI::App& app) {
  auto o = std::make_shared<CheckCommand>();
  CLI::App* cmd = app.add_subcommand(
      "check", "settle N seeds of a scenario and report objects that do not rest, do not fit the RG2, hide or overlap");
  cmd->add_option("scenario", o->scenario, "scenario YAML file")->required();
  cmd->add_option("--seeds", o->seeds, "scenes to settle (default 8): the first N trials' scenes of pickbench run")
      ->check(CLI::Range(1, 1000));
  cmd->add_option("--seed", o->seed, "the campaign seed the scene seeds derive from (default 1, as pickbench run)");
  cmd->add_option("--cell", o->cell, "cell file in place of the scenario's own (models/cells/NAME.yaml)");
  cmd->add_option("--out", o->out, "folder for check.json and contact_sheet.png");
  return [cmd, o] { return cmd->parsed() ? RunCheck(*o) : -1; };
}

}  // namespace pb

// `pickbench validate`: a coarse validation of the default cell writes its maps and reports and
// exits 0 (go) or 1 (no-go) as its table says; a cell the arm cannot work in exits 1; bad input
// exits 2 naming what.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>

#include "pipeline/core/file_io.h"
#include "pipeline/pick/cell_file.h"
#include "tests/test_data.h"
#include "tests/tools/cli_run.h"

namespace pb {
namespace {

// The default cell with a coarse grid and one simulated pick per map.
std::string CoarseCell(const std::string& extra_rack = "") {
  std::string text = ReadInputFile(DefaultCellPath(), "cell");
  text = text.substr(0, text.find("\nvalidation:"));  // the default cell's own section, replaced below
  if (!extra_rack.empty()) {
    const auto at = text.find("rack:\n");
    text.insert(at + 6, extra_rack);
  }
  return text + "\nvalidation:\n  grid_step: 0.1\n  headings: 2\n  sim_stride: 100\n"
                "  objects:\n    - {name: box, shape: box, size: [0.06, 0.06, 0.10], poses: [standing]}\n";
}

nlohmann::json Report(const std::filesystem::path& out) {
  return nlohmann::json::parse(ReadInputFile(out / "report.json", "report"));
}

TEST(ValidateCli, CoarseDefaultCellWritesMapsAndReportsAndExitsByTheTable) {
  const auto dir = testing::ScratchDir("validate_cli_default");
  WriteFile(dir / "cell.yaml", CoarseCell());
  const CliRun r = Pickbench("validate " + (dir / "cell.yaml").string() + " --out " + (dir / "out").string());
  ASSERT_TRUE(r.code == 0 || r.code == 1) << r.output;
  const nlohmann::json j = Report(dir / "out");
  EXPECT_EQ(j.at("go").get<bool>(), r.code == 0) << r.output;
  for (const auto& row : j.at("table")) {
    if (row.at("status") == "fail") {
      EXPECT_EQ(r.code, 1) << row.dump();
    }
  }
  EXPECT_TRUE(std::filesystem::exists(dir / "out" / "map_box_standing.png"));
  const std::string html = ReadInputFile(dir / "out" / "report.html", "report");
  EXPECT_NE(html.find("data:image/png;base64,"), std::string::npos);
  EXPECT_NE(ReadInputFile(dir / "out" / "report.md", "report").find("map_box_standing.png"), std::string::npos);
  ASSERT_EQ(j.at("sim_picks").size(), 1u);
  EXPECT_FALSE(j.at("sim_picks")[0].at("outcome").get<std::string>().empty());
  EXPECT_GT(j.at("maps")[0].at("pickable").get<double>(), 0.3);
}

// The maps run on --jobs threads and the simulated picks in --jobs worker processes: the
// report's figures are the same for any count.
TEST(ValidateCli, TheSameFiguresForAnyJobsCount) {
  const auto dir = testing::ScratchDir("validate_cli_jobs");
  std::string cell = CoarseCell();
  const auto at = cell.find("sim_stride: 100");
  ASSERT_NE(at, std::string::npos);
  cell.replace(at, 15, "sim_stride: 2");  // 4 of the 4 x 4 grid's points
  WriteFile(dir / "cell.yaml", cell);
  std::vector<nlohmann::json> reports;
  for (const char* jobs : {"1", "3"}) {
    const CliRun r = Pickbench("validate " + (dir / "cell.yaml").string() + " --jobs " + jobs + " --out " +
                               (dir / (std::string("out") + jobs)).string());
    ASSERT_TRUE(r.code == 0 || r.code == 1) << r.output;
    reports.push_back(Report(dir / (std::string("out") + jobs)));
  }
  ASSERT_EQ(reports[0].at("sim_picks").size(), 4u);
  for (const char* key : {"maps", "sim_picks", "safety", "table"}) EXPECT_EQ(reports[0].at(key), reports[1].at(key)) << key;
}

TEST(ValidateCli, ACellTheArmCannotReachIsNoGo) {
  const auto dir = testing::ScratchDir("validate_cli_far");
  // The rack 1.2 m further away: out of the UR10's reach.
  std::string text = CoarseCell();
  const auto at = text.find("xyz: [0.80, 0.0, 0.0]");
  ASSERT_NE(at, std::string::npos);
  text.replace(at, 21, "xyz: [2.00, 0.0, 0.0]");
  const auto q = text.find("  # observe_q:");
  ASSERT_NE(q, std::string::npos);
  text.insert(q, "  observe_q: [2.504672, -2.135533, 2.714638, -3.069159, -1.039078, -0.368960]\n");
  WriteFile(dir / "cell.yaml", text);
  const CliRun r = Pickbench("validate " + (dir / "cell.yaml").string() + " --sim-stride 0 --out " + (dir / "out").string());
  // The far cell's observe pose may itself be out of reach (bad input) - then the message names it.
  if (r.code == 2) {
    EXPECT_NE(r.output.find("observe"), std::string::npos) << r.output;
    return;
  }
  ASSERT_EQ(r.code, 1) << r.output;
  EXPECT_EQ(Report(dir / "out").at("maps")[0].at("pickable").get<double>(), 0.0);
}

TEST(ValidateCli, BadInputExitsTwoNamingWhat) {
  const auto dir = testing::ScratchDir("validate_cli_bad");
  CliRun r = Pickbench("validate " + (dir / "missing.yaml").string() + " --out " + (dir / "o1").string());
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("missing.yaml"), std::string::npos) << r.output;
  const std::string base = ReadInputFile(DefaultCellPath(), "cell");
  WriteFile(dir / "typo.yaml", base.substr(0, base.find("\nvalidation:")) + "\nvalidation:\n  headngs: 3\n");
  r = Pickbench("validate " + (dir / "typo.yaml").string() + " --out " + (dir / "o2").string());
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("headngs"), std::string::npos) << r.output;
  WriteFile(dir / "cell.yaml", CoarseCell());
  r = Pickbench("validate " + (dir / "cell.yaml").string() + " --frames " + (dir / "nothing").string() + " --out " +
                (dir / "o3").string());
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("--frames"), std::string::npos) << r.output;
  r = Pickbench("validate " + (dir / "cell.yaml").string() + " " + (dir / "cell.yaml").string() + " --out " + (dir / "o4").string());
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find("not a suite"), std::string::npos) << r.output;
}

}  // namespace
}  // namespace pb

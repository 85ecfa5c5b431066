// `pickbench twin` and `pickbench pick --backend real` as two processes, as a person runs
// them: the twin on free ports writes the cell file for its client, the client picks through
// the whole network path with the Kinect code path on a live fakenect recording, and every
// record lands in trials.jsonl even when a fault stops the arm. The twin is stopped by its pid.
#include <gtest/gtest.h>

#include <fstream>

#include "drivers/camera/kinect_camera.h"
#include "pipeline/core/file_io.h"
#include "pipeline/results/results.h"
#include "tests/drivers/process_util.h"
#include "tests/test_data.h"
#include "tests/twin/background_process.h"

namespace pb {
namespace {

using testing::BackgroundProcess;
using testing::RepoPath;
using testing::RunProcess;
using testing::ScopedScratchDir;

const std::string kBinary = PICKBENCH_BINARY;

std::vector<nlohmann::json> Lines(const std::filesystem::path& file) {
  std::vector<nlohmann::json> out;
  std::ifstream in(file);
  for (std::string line; std::getline(in, line);)
    if (!line.empty()) out.push_back(nlohmann::json::parse(line));
  return out;
}

TEST(TwinCli, WithoutAnAddressTheRealBackendExitsTwoNamingTheKey) {
  ScopedScratchDir dir("cli_no_address");
  const auto r = RunProcess({kBinary, "pick", RepoPath("scenarios/single_box.yaml").string(), "--backend", "real",
                             "--planner", "gmm_handles", "--out", (dir / "out").string()},
                            60);
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("real.controller.host"), std::string::npos) << r.output;
  const auto e = RunProcess({kBinary, "pick", RepoPath("scenarios/single_box.yaml").string(), "--execute",
                             "--out", (dir / "out").string()},
                            60);
  EXPECT_EQ(e.exit_code, 2) << e.output;  // --execute without the real backend
  const auto f = RunProcess({kBinary, "twin", RepoPath("scenarios/single_box.yaml").string(), "--fault", "lightning@1"},
                            60);
  EXPECT_EQ(f.exit_code, 2) << f.output;
  EXPECT_NE(f.output.find("unknown fault 'lightning'"), std::string::npos) << f.output;
}

TEST(TwinCli, APickThroughTheWholeNetworkPathWithTheKinectCodePath) {
  ScopedScratchDir dir("cli_full_pick");
  BackgroundProcess twin({kBinary, "twin", RepoPath("scenarios/single_cylinder.yaml").string(), "--ports", "0",
                          "--camera", "kinect", "--write-cell", (dir / "cell.yaml").string(), "--camera-dir",
                          (dir / "camera").string(), "--out", (dir / "twin").string()});
  ASSERT_TRUE(twin.WaitFor("ready on 127.0.0.1", 120)) << twin.output();
  // The client with libfreenect's fake library: the frames come through KinectCamera.
  const auto r = RunProcess({kBinary, "pick", RepoPath("scenarios/single_cylinder.yaml").string(), "--backend",
                             "real", "--cell", (dir / "cell.yaml").string(), "--execute", "--planner", "gmm_handles",
                             "--detector", "histogram", "--seed", "3", "--out", (dir / "out").string()},
                            240, {"LD_LIBRARY_PATH=" + FakenectLibraryDir()});
  EXPECT_EQ(r.exit_code, 0) << r.output << "\n--- twin:\n" << twin.output();
  const nlohmann::json trial = nlohmann::json::parse(ReadInputFile(dir / "out" / "trial.json", "trial"));
  EXPECT_EQ(trial.at("outcome"), "success") << trial.dump(2);
  EXPECT_EQ(trial.at("backend"), "real");
  EXPECT_EQ(trial.at("real_mode"), "execute");
  EXPECT_EQ(trial.at("verdicts").at("twin_physics"), "success");
  EXPECT_EQ(trial.at("scored_by").at(0).get<std::string>().rfind("twin physics", 0), 0u);
  EXPECT_TRUE(std::filesystem::exists(dir / "out" / "handle.png"));
  EXPECT_EQ(twin.Stop(), 0) << twin.output();
  const auto verdicts = Lines(dir / "twin" / "verdicts.jsonl");
  ASSERT_EQ(verdicts.size(), 1u);
  EXPECT_EQ(verdicts[0].at("outcome"), "success");
  EXPECT_EQ(verdicts[0].at("scene_seed"), 3);
}

TEST(TwinCli, AProtectiveStopEndsEveryTrialCleanlyAndLosesNoRecord) {
  ScopedScratchDir dir("cli_pstop");
  BackgroundProcess twin({kBinary, "twin", RepoPath("scenarios/single_cylinder.yaml").string(), "--ports", "0",
                          "--camera", "frames", "--write-cell", (dir / "cell.yaml").string(), "--camera-dir",
                          (dir / "camera").string(), "--fault", "protective_stop@0.3"});
  ASSERT_TRUE(twin.WaitFor("ready on 127.0.0.1", 120)) << twin.output();
  const auto r = RunProcess({kBinary, "pick", RepoPath("scenarios/single_cylinder.yaml").string(), "--backend",
                             "real", "--cell", (dir / "cell.yaml").string(), "--execute", "--planner", "gmm_handles",
                             "--detector", "histogram", "--seed", "3", "--trials", "2", "--out",
                             (dir / "out").string()},
                            240);
  EXPECT_EQ(r.exit_code, 1) << r.output;  // the picks failed: a run-time failure, not bad input
  EXPECT_NE(r.output.find("PROTECTIVE STOP"), std::string::npos) << r.output;  // for the operator
  const auto records = ReadTrialsJsonl(dir / "out" / "trials.jsonl", false).records;
  ASSERT_EQ(records.size(), 2u) << r.output;
  for (const auto& rec : records) {
    EXPECT_EQ(rec.at("outcome"), "stopped") << rec.dump(2);
    EXPECT_EQ(rec.at("stop_cause"), "protective_stop");
  }
  // The second trial did not move at all: nothing unlocks the stop but a person.
  EXPECT_NE(records[1].at("message").get<std::string>().find("not moving"), std::string::npos)
      << records[1].at("message");
  EXPECT_EQ(twin.Stop(), 0) << twin.output();
  EXPECT_NE(twin.output().find("safety PROTECTIVE_STOP"), std::string::npos) << twin.output();
}

}  // namespace
}  // namespace pb

// Every simulation test runs with MuJoCo's warnings routed to pickbench's handler; a test
// process that raised any warning fails (ctest runs each test in its own process).
#include <gtest/gtest.h>

#include "sim/scene.h"

namespace pb {
namespace {

class NoMujocoWarnings : public ::testing::Environment {
 public:
  void SetUp() override {
    InstallMujocoHandlers();
    start_ = MujocoWarningCount();
  }
  void TearDown() override {
    EXPECT_EQ(MujocoWarningCount(), start_) << "MuJoCo raised warnings during this test";
  }

 private:
  int start_ = 0;
};

[[maybe_unused]] ::testing::Environment* const kNoMujocoWarnings =
    ::testing::AddGlobalTestEnvironment(new NoMujocoWarnings);

TEST(MujocoWarnings, HandlerCountsWarnings) {
  InstallMujocoHandlers();
  const int before = MujocoWarningCount();
  mju_warning("test warning, expected");
  EXPECT_EQ(MujocoWarningCount(), before + 1);
  // Undo, so that the guard above does not fail this test for its own warning.
  ResetMujocoWarningCountForTest(before);
}

TEST(MujocoWarnings, ErrorsThrow) {
  InstallMujocoHandlers();
  EXPECT_THROW(mju_error("test error, expected"), CheckError);
}

}  // namespace
}  // namespace pb

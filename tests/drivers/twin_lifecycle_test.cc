// Emulators and clients stop their threads and close their sockets when destroyed.
#include <gtest/gtest.h>

#include <filesystem>

#include "drivers/emulators/rg2_emulator.h"
#include "drivers/emulators/ur_emulator.h"
#include "drivers/rg2/rg2_modbus.h"
#include "drivers/ur/dashboard_client.h"
#include "drivers/ur/ur_motion.h"
#include "pipeline/robot/trajectory.h"

namespace pb {
namespace {

std::size_t CountEntries(const char* dir) {
  std::size_t n = 0;
  for ([[maybe_unused]] const auto& e : std::filesystem::directory_iterator(dir)) ++n;
  return n;
}

// What this test checks is the lifecycle, not the timing: the stale threshold and the watchdog
// are widened as in the motion tests (twin_ur_test.cc), so that a host stalled for more than
// the defaults' 32 ms (ctest -j2 beside other work) does not end the motion it needs.
UrMotionOptions LoadTolerantOptions(const UrEmulator& ur) {
  UrMotionOptions o;
  o.rtde.host = "127.0.0.1";
  o.rtde.port = ur.rtde_port();
  o.rtde.stale_periods = 24.0;  // 200 ms
  o.program.stale_steps = 25;
  o.program.watchdog_hz = 2.0;
  o.secondary_port = ur.secondary_port();
  return o;
}

TEST(TwinLifecycle, NoThreadOrDescriptorOutlivesTheEmulatorsAndClients) {
  const std::size_t fds = CountEntries("/proc/self/fd");
  const std::size_t threads = CountEntries("/proc/self/task");
  {
    UrEmulator ur;
    Rg2Emulator rg2;
    EXPECT_GT(CountEntries("/proc/self/task"), threads);
    {
      UrMotionDriver arm(LoadTolerantOptions(ur));
      arm.StartProgram();
      const Ur10Joints q0 = arm.State().actual_q;
      Ur10Joints q1 = q0;
      q1[5] += 0.05;
      const MotionResult r = arm.Follow(PlanJointMove(q0, q1), 5.0);
      EXPECT_TRUE(r.ok()) << r.message;
      DashboardClient dash({"127.0.0.1", ur.dashboard_port()});
      EXPECT_EQ(dash.RobotMode(), UrRobotMode::kRunning);
      Rg2Client gripper({"127.0.0.1", rg2.port()});
      gripper.ReadStatus();
      // Connections the servers dropped, and a program left running at shutdown.
      ur.DropConnections();
      rg2.DropConnections();
    }
    UrMotionDriver again(LoadTolerantOptions(ur));
    again.StartProgram();
    EXPECT_EQ(ur.Status().server_errors, "");
  }
  EXPECT_EQ(CountEntries("/proc/self/task"), threads);
  EXPECT_EQ(CountEntries("/proc/self/fd"), fds);
}

}  // namespace
}  // namespace pb

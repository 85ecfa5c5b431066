// The RG2 Modbus client against the emulated Compute Box, and two Modbus clients nobody here
// wrote (mbpoll and pymodbus, Debian packages) against the same emulator.
#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <regex>
#include <thread>

#include "drivers/emulators/rg2_emulator.h"
#include "drivers/rg2/rg2_modbus.h"
#include "tests/drivers/process_util.h"

namespace pb {
namespace {

using namespace std::chrono_literals;

#define EXPECT_CONTAINS(text, part) \
  EXPECT_NE(std::string(text).find(part), std::string::npos) << "in: " << (text)

Rg2Options ClientOptions(const Rg2Emulator& emu) {
  Rg2Options o;
  o.host = "127.0.0.1";
  o.port = emu.port();
  o.response_timeout_s = 0.3;
  return o;
}

std::string Endpoint(const Rg2Emulator& emu) { return "127.0.0.1:" + std::to_string(emu.port()); }

void PlaceObject(Rg2Emulator& emu, double width) {
  emu.WithModel([&](EmulatedGripperModel& m) { dynamic_cast<KinematicGripperModel&>(m).SetObjectWidth(width); });
}

TEST(Rg2Command, ClampsToTheGrippersRangesAndRejectsNaN) {
  const auto c = MakeRg2Command(0.05, 20.0, false);
  EXPECT_EQ(c.width_tenth_mm, 500);
  EXPECT_EQ(c.force_tenth_n, 200);
  EXPECT_EQ(c.control, kRg2ControlGrip);
  EXPECT_FALSE(c.clamped);
  const auto wide = MakeRg2Command(0.2, 100.0, true);
  EXPECT_EQ(wide.width_tenth_mm, 1100);
  EXPECT_EQ(wide.force_tenth_n, 400);
  EXPECT_EQ(wide.control, kRg2ControlGripWithOffset);
  EXPECT_TRUE(wide.clamped);
  const auto neg = MakeRg2Command(-0.01, -5.0, false);
  EXPECT_EQ(neg.width_tenth_mm, 0);
  EXPECT_EQ(neg.force_tenth_n, 0);
  EXPECT_THROW(MakeRg2Command(std::nan(""), 10.0, false), Rg2Error);
  EXPECT_THROW(MakeRg2Command(0.05, INFINITY, false), Rg2Error);
  EXPECT_EQ(DescribeRg2Status(kRg2StatusBusy | kRg2StatusSafetyError), "busy, safety error (0x0041)");
  EXPECT_EQ(DescribeRg2Status(0), "idle (0x0000)");
}

TEST(TwinRg2, ReadsTheStatusBlockAndProductCode) {
  Rg2Emulator emu;
  Rg2Client rg2(ClientOptions(emu));
  const Rg2Status s = rg2.ReadStatus();
  EXPECT_NEAR(s.width_m, 0.1, 1e-9);
  EXPECT_NEAR(s.fingertip_offset_m, 0.0045, 1e-9);
  EXPECT_NEAR(s.width_with_offset_m, 0.1 - 0.009, 1e-9);
  EXPECT_EQ(s.status, 0);
  EXPECT_EQ(rg2.ReadProductCode(), 0x20);
}

TEST(TwinRg2, MovesAtTheFingerSpeedAndReportsBusyMeanwhile) {
  Rg2Emulator emu;
  Rg2Client rg2(ClientOptions(emu));
  rg2.SendGrip(0.05, 20.0);
  const Rg2Status during = rg2.ReadStatus();
  EXPECT_TRUE(during.busy());
  EXPECT_GT(during.width_m, 0.05);
  // A second command while busy would be ignored by the gripper: refused here.
  try {
    rg2.SendGrip(0.02, 20.0);
    ADD_FAILURE() << "no exception";
  } catch (const Rg2Error& e) {
    EXPECT_CONTAINS(e.what(), "busy");
    EXPECT_CONTAINS(e.what(), Endpoint(emu));
  }
  // Move() waits for the first motion to end, then runs its own.
  const Rg2MoveResult r = rg2.Move(0.08, 10.0, 3.0);
  EXPECT_EQ(r.status, Rg2MoveStatus::kReached) << r.message;
  EXPECT_NEAR(r.final_status.width_m, 0.08, 1e-4);
  // 0.1 -> 0.05 (0.5 s) then 0.05 -> 0.08 (0.3 s) at 0.1 m/s.
  EXPECT_GT(r.elapsed_s, 0.6);
  EXPECT_LT(r.elapsed_s, 1.3);
  const auto st = emu.Status();
  EXPECT_EQ(st.commands_accepted, 2u);
  EXPECT_NEAR(st.target_force_n, 10.0, 1e-9);
}

TEST(TwinRg2, StopsOnAnObjectWithGripDetected) {
  Rg2Emulator emu;
  PlaceObject(emu, 0.062);
  Rg2Client rg2(ClientOptions(emu));
  const Rg2MoveResult r = rg2.Move(0.0, 40.0, 3.0);
  EXPECT_EQ(r.status, Rg2MoveStatus::kGripped) << r.message;
  EXPECT_NEAR(r.final_status.width_m, 0.062, 1e-4);
  EXPECT_TRUE(r.final_status.grip_detected());
  // Opening releases it.
  const Rg2MoveResult open = rg2.Move(0.1, 40.0, 3.0);
  EXPECT_EQ(open.status, Rg2MoveStatus::kReached) << open.message;
  EXPECT_FALSE(open.final_status.grip_detected());
}

TEST(TwinRg2, GripWithOffsetTargetsTheFingertips) {
  Rg2Emulator emu;
  Rg2Client rg2(ClientOptions(emu));
  rg2.SendGrip(0.05, 20.0, /*with_offset=*/true);
  std::this_thread::sleep_for(700ms);
  const Rg2Status s = rg2.ReadStatus();
  EXPECT_FALSE(s.busy());
  EXPECT_NEAR(s.width_with_offset_m, 0.05, 1e-4);
  EXPECT_NEAR(s.width_m, 0.05 + 2 * 0.0045, 1e-4);
}

TEST(TwinRg2, SafetyErrorEndsTheMoveAndNeedsAPowerCycle) {
  Rg2EmulatorOptions o;
  o.faults.safety_error_after_s = 0.15;
  Rg2Emulator emu(o);
  Rg2Client rg2(ClientOptions(emu));
  const Rg2MoveResult r = rg2.Move(0.0, 20.0, 3.0);
  EXPECT_EQ(r.status, Rg2MoveStatus::kSafetyError) << r.message;
  EXPECT_CONTAINS(r.message, "safety error");
  EXPECT_GT(r.final_status.width_m, 0.05);  // stopped part way
  EXPECT_THROW(rg2.SendGrip(0.05, 10.0), Rg2Error);
  EXPECT_EQ(rg2.Move(0.05, 10.0, 1.0).status, Rg2MoveStatus::kSafetyError);
  // Only an explicit power cycle clears it.
  rg2.PowerCycleTools();
  EXPECT_FALSE(rg2.ReadStatus().safety_error());
  EXPECT_EQ(rg2.Move(0.05, 10.0, 2.0).status, Rg2MoveStatus::kReached);
}

TEST(TwinRg2, SlowRepliesTimeOutNamingTheRegisterAndRecover) {
  Rg2Emulator emu;
  Rg2Client rg2(ClientOptions(emu));
  emu.SetReplyDelay(0.6);
  try {
    rg2.ReadStatus();
    ADD_FAILURE() << "no exception";
  } catch (const Rg2Error& e) {
    EXPECT_CONTAINS(e.what(), Endpoint(emu));
    EXPECT_CONTAINS(e.what(), "register 258..275");
    EXPECT_CONTAINS(e.what(), "no reply within 0.3 s");
  }
  // The server is single-threaded like the Compute Box: let it finish the late reply.
  std::this_thread::sleep_for(400ms);
  emu.SetReplyDelay(0.05);  // slow but within the timeout: fine
  EXPECT_NO_THROW(rg2.ReadStatus());
  emu.SetReplyDelay(0.0);
  EXPECT_NEAR(rg2.ReadStatus().width_m, 0.1, 1e-9);
}

TEST(TwinRg2, MissingRepliesAreAnErrorNotAHang) {
  Rg2Emulator emu;
  Rg2Client rg2(ClientOptions(emu));
  emu.SetDropReplies(true);
  const auto t0 = std::chrono::steady_clock::now();
  try {
    rg2.SendGrip(0.05, 10.0);
    ADD_FAILURE() << "no exception";
  } catch (const Rg2Error& e) {
    EXPECT_CONTAINS(e.what(), "timed out");
  }
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 1.0);
  emu.SetDropReplies(false);
  EXPECT_NO_THROW(rg2.ReadStatus());
  EXPECT_EQ(emu.Status().commands_accepted, 0u);
}

TEST(TwinRg2, DroppedConnectionIsAnErrorThenReconnects) {
  Rg2Emulator emu;
  Rg2Client rg2(ClientOptions(emu));
  emu.DropConnections();
  std::this_thread::sleep_for(50ms);
  EXPECT_THROW(rg2.ReadStatus(), Rg2Error);
  EXPECT_NO_THROW(rg2.ReadStatus());  // reconnects
}

TEST(TwinRg2, WrongUnitIsRefusedByTheComputeBox) {
  Rg2Emulator emu;
  auto o = ClientOptions(emu);
  o.unit = 66;
  try {
    Rg2Client rg2(o);
    ADD_FAILURE() << "no exception";
  } catch (const Rg2Error& e) {
    EXPECT_CONTAINS(e.what(), "unit 66");
    EXPECT_CONTAINS(e.what(), "Target device failed to respond");
  }
}

TEST(TwinRg2, ConnectionRefusedNamesHostAndPort) {
  uint16_t port = 0;
  {
    Rg2Emulator emu;
    port = emu.port();
  }
  Rg2Options o;
  o.host = "127.0.0.1";
  o.port = port;
  try {
    Rg2Client rg2(o);
    ADD_FAILURE() << "no exception";
  } catch (const Rg2Error& e) {
    EXPECT_CONTAINS(e.what(), "127.0.0.1:" + std::to_string(port));
    EXPECT_CONTAINS(e.what(), "connect failed");
  }
}

// ---- clients nobody here wrote --------------------------------------------------------------
TEST(TwinRg2External, MbpollReadsAndWritesTheRegisterMap) {
  ASSERT_TRUE(testing::OnPath("mbpoll")) << "mbpoll missing: run tools/setup (Debian package mbpoll)";
  Rg2Emulator emu;
  const std::string port = std::to_string(emu.port());
  // Read 258..275 once, zero-based (-0) PDU addresses.
  const auto read = testing::RunProcess(
      {"mbpoll", "-m", "tcp", "-p", port, "-a", "65", "-0", "-r", "258", "-c", "18", "-t", "4", "-1", "127.0.0.1"},
      10.0);
  ASSERT_FALSE(read.timed_out) << read.output;
  ASSERT_EQ(read.exit_code, 0) << read.output;
  EXPECT_TRUE(std::regex_search(read.output, std::regex(R"(\[258\]:\s+45\b)"))) << read.output;
  EXPECT_TRUE(std::regex_search(read.output, std::regex(R"(\[267\]:\s+1000\b)"))) << read.output;
  EXPECT_TRUE(std::regex_search(read.output, std::regex(R"(\[268\]:\s+0\b)"))) << read.output;
  EXPECT_TRUE(std::regex_search(read.output, std::regex(R"(\[275\]:\s+910\b)"))) << read.output;
  // Write force 20 N, width 50 mm, grip in one function-16 request.
  const auto write = testing::RunProcess(
      {"mbpoll", "-m", "tcp", "-p", port, "-a", "65", "-0", "-r", "0", "-t", "4", "-1", "127.0.0.1", "200", "500", "1"},
      10.0);
  ASSERT_EQ(write.exit_code, 0) << write.output;
  const auto st = emu.Status();
  EXPECT_EQ(st.commands_accepted, 1u);
  EXPECT_NEAR(st.target_width_m, 0.05, 1e-9);
  EXPECT_NEAR(st.target_force_n, 20.0, 1e-9);
  EXPECT_TRUE(st.busy);
  // An address outside the RG2's map is an exception, not a silent zero.
  const auto bad = testing::RunProcess(
      {"mbpoll", "-m", "tcp", "-p", port, "-a", "65", "-0", "-r", "100", "-c", "1", "-t", "4", "-1", "127.0.0.1"},
      10.0);
  EXPECT_NE(bad.exit_code, 0);
  EXPECT_CONTAINS(bad.output, "Illegal data address");
}

TEST(TwinRg2External, PymodbusReadsWritesAndSeesExceptions) {
  // Debian's interpreter, where python3-pymodbus installs (not a python3 earlier on PATH).
  const std::string python = "/usr/bin/python3";
  ASSERT_TRUE(std::filesystem::exists(python)) << "run tools/setup (python3, python3-pymodbus)";
  Rg2Emulator emu;
  PlaceObject(emu, 0.07);
  // pymodbus 3.0 (Debian 12): the unit keyword is `slave=`.
  const std::string script = R"(
import sys, time
from pymodbus.client import ModbusTcpClient
c = ModbusTcpClient('127.0.0.1', port=int(sys.argv[1]), timeout=2)
assert c.connect(), 'connect'
r = c.read_holding_registers(258, 18, slave=65)
assert not r.isError(), r
print('status-block', r.registers[0], r.registers[9], r.registers[10], r.registers[17])
w = c.write_registers(0, [300, 0, 1], slave=65)
assert not w.isError(), w
time.sleep(0.5)
r = c.read_holding_registers(267, 2, slave=65)
print('after-grip', r.registers[0], r.registers[1])
e = c.read_holding_registers(100, 1, slave=65)
print('illegal-address', e.isError(), getattr(e, 'exception_code', None))
u = c.read_holding_registers(268, 1, slave=66)
print('other-unit', u.isError(), getattr(u, 'exception_code', None))
c.close()
)";
  const auto r = testing::RunProcess({python, "-c", script, std::to_string(emu.port())}, 20.0);
  ASSERT_FALSE(r.timed_out) << r.output;
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_CONTAINS(r.output, "status-block 45 1000 0 910");
  // Closed on the 70 mm object: width 700 (0.1 mm), status busy off + grip detected = 2.
  EXPECT_CONTAINS(r.output, "after-grip 700 2");
  EXPECT_CONTAINS(r.output, "illegal-address True 2");
  EXPECT_CONTAINS(r.output, "other-unit True 11");
  EXPECT_NEAR(emu.Status().target_force_n, 30.0, 1e-9);
}

}  // namespace
}  // namespace pb

// The real cell's connections: the `real:` section of a cell file, read by the real backend
// (drivers/real_backend.h) and written by the twin (`pickbench twin`) for its loopback
// servers. There is no default address anywhere: an empty host means "not given", and the
// real backend refuses to start without it (bad input naming the key).
//
// Units: s, m; ports are TCP ports (1-65535).
#pragma once

#include <filesystem>
#include <optional>
#include <string>

#include "pipeline/core/config.h"

namespace pb {

// The UR controller (CB3): RTDE, the secondary interface that takes the control program, and
// the dashboard server (read only here: robot and safety mode for the operator's messages).
struct RealControllerConfig {
  std::string host;           // the controller's address; no default
  int rtde_port = 30004;
  int script_port = 30002;    // the secondary interface (the control program is sent here)
  int dashboard_port = 29999;
  // RTDE data late by more than this many controller periods is stale: the motion ends (and
  // the control program brakes after as many steps without a new set-point; its watchdog
  // stops it after about twice as long). 3 is the rule; a loaded test machine running the
  // twin may need more.
  double stale_periods = 3;

  PB_CONFIG_STRUCT;
  template <class V>
  void Fields(V& v) {
    v("host", host);
    v("rtde_port", rtde_port, Between(1, 65535));
    v("script_port", script_port, Between(1, 65535));
    v("dashboard_port", dashboard_port, Between(1, 65535));
    v("stale_periods", stale_periods, Between(1.0, 50.0));
  }
};

// The OnRobot RG2 behind its Compute Box (Modbus TCP).
struct RealGripperConfig {
  std::string host;          // the Compute Box's address; no default
  int port = 502;
  int unit = 65;             // 65: a single tool or quick changer
  double timeout = 0.5;      // s, per Modbus request
  // m: a grip the RG2 reports at a smaller width (between the fingertips) is the fingers on
  // each other or on a sliver, not an object (pipeline/pick/grip_scorer.h).
  double min_grip_width = 0.005;

  PB_CONFIG_STRUCT;
  template <class V>
  void Fields(V& v) {
    v("host", host);
    v("port", port, Between(1, 65535));
    v("unit", unit, Between(0, 255));
    v("timeout", timeout, Between(0.01, 10.0));
    v("min_grip_width", min_grip_width, Between(0.0, 0.1));
  }
};

// The wrist camera: a Kinect v1 through libfreenect (or a fakenect recording with
// libfreenect's fake library on the library path), or frame folders a recorder writes.
struct RealCameraConfig {
  std::string source = "kinect";  // kinect | frames
  // frames: a frame folder (rgb.png, depth.png, camera_info.yaml) or a folder of numbered
  // frame folders that a recorder keeps adding (the newest one after the capture call is
  // used). kinect: a fakenect recording, used as FAKENECT_PATH when the fake library is loaded.
  std::filesystem::path folder;
  int device_index = 0;           // kinect: libfreenect's device index
  // s waited after the call before the frame is taken: the arm's vibration after it stopped,
  // and the lag of a frame stream (the twin's fakenect stream lags up to ~0.6 s).
  double settle = 0.1;
  double timeout = 5.0;           // s, for a frame to arrive

  PB_CONFIG_STRUCT;
  template <class V>
  void Fields(V& v) {
    v("source", source, OneOf{{"kinect", "frames"}});
    v("folder", folder);
    v("device_index", device_index, Between(0, 16));
    v("settle", settle, Between(0.0, 10.0));
    v("timeout", timeout, AboveUpTo(0.0, 60.0));
  }
};

// The loopback twin's own control port (`pickbench twin`): places the seeded scene for each
// trial, tells the twin which object a pick is for, and returns the twin's physical verdict.
// Not part of UR's or OnRobot's protocols; a real cell has no such section.
struct TwinControlConfig {
  std::string host = "127.0.0.1";
  int port = 30500;

  PB_CONFIG_STRUCT;
  template <class V>
  void Fields(V& v) {
    v("host", host);
    v("port", port, Between(1, 65535));
  }
};

struct RealConfig {
  RealControllerConfig controller;
  RealGripperConfig gripper;
  RealCameraConfig camera;
  std::optional<TwinControlConfig> twin;

  PB_CONFIG_STRUCT;
  template <class V>
  void Fields(V& v) {
    v("controller", controller);
    v("gripper", gripper);
    v("camera", camera);
    v("twin", twin);
  }
};

}  // namespace pb

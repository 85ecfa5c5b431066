// The twin's wrist camera: renders the simulated cell from the wrist camera a few times a
// second (a copy of the state, so the physics never waits for the renderer), applies the
// scenario's depth noise with the pick's seed (the same noise the simulator's camera draws
// for its first capture of that pick), and feeds one client's stream: a live fakenect
// recording (drivers/camera/fakenect_stream.h; the client plays it through libfreenect's fake
// library, the real Kinect code path) or a frame stream (drivers/camera/frame_stream.h).
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "sim/twin/twin_models.h"

namespace pb {

class FakenectLiveWriter;
class FrameStreamWriter;

struct TwinCameraOptions {
  std::filesystem::path dir;   // each client's stream is dir/stream_N (the old one is removed)
  double render_hz = 4.0;      // renders per second while a stream runs
  double fakenect_hz = 10.0;   // fakenect: frames listed per second
  double lead_s = 0.5;         // fakenect: listed before the stream is handed out (the reader's lag)
};

class TwinCamera {
 public:
  TwinCamera(TwinWorld& world, TwinCameraOptions options);
  ~TwinCamera();
  TwinCamera(const TwinCamera&) = delete;
  TwinCamera& operator=(const TwinCamera&) = delete;

  // A fresh stream ("kinect": live fakenect recording; "frames": frame stream), ready to be
  // read when this returns (its first frame is there). Throws InputError for another source.
  std::filesystem::path StartStream(const std::string& source);
  // The lights and depth noise of the pick with this seed.
  void SetPick(std::uint64_t seed);
  // The fault of a camera that stops sending (sim/twin/twin.h camera_timeout): no frame is
  // rendered into, or listed in, any stream from now on. For good (a new stream stays silent).
  void Stop();
  uint64_t renders() const { return renders_.load(); }
  // The last render's failure ("" if none).
  std::string error() const;

 private:
  void RenderLoop();
  void TickLoop();

  TwinWorld& world_;
  TwinCameraOptions options_;
  mutable std::mutex mutex_;
  std::condition_variable cv_;
  std::string source_;  // "" while no stream runs
  std::shared_ptr<FakenectLiveWriter> fakenect_;
  std::shared_ptr<FrameStreamWriter> frames_;
  int stream_ = 0;
  bool render_now_ = false;
  bool stopped_ = false;        // Stop(): the stream delivers nothing more
  uint64_t generation_ = 0;     // +1 per StartStream
  uint64_t rendered_generation_ = 0;
  std::uint64_t seed_ = 0;
  std::string error_;
  std::atomic<uint64_t> renders_{0};
  std::atomic<bool> stop_{false};
  std::thread render_thread_, tick_thread_;
};

}  // namespace pb

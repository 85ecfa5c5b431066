#include "sim/twin/twin_camera.h"

#include <chrono>
#include <cmath>

#include "drivers/camera/fakenect_stream.h"
#include "drivers/camera/frame_stream.h"
#include "pipeline/core/check.h"
#include "pipeline/core/file_io.h"
#include "pipeline/core/random.h"
#include "sim/depth_noise.h"
#include "sim/renderer.h"

namespace pb {

namespace {

using Clock = std::chrono::steady_clock;

double WallNow() { return std::chrono::duration<double>(Clock::now().time_since_epoch()).count(); }

}  // namespace

TwinCamera::TwinCamera(TwinWorld& world, TwinCameraOptions options) : world_(world), options_(std::move(options)) {
  PB_CHECK(options_.render_hz > 0 && options_.render_hz <= 30 && options_.fakenect_hz > 0 && options_.fakenect_hz <= 60,
           "twin camera rates: render " << options_.render_hz << " Hz, fakenect " << options_.fakenect_hz << " Hz");
  PB_CHECK(!options_.dir.empty(), "twin camera: no folder for the streams");
  CreateDirectories(options_.dir);
  seed_ = world_.scene().scenario().seed;
  render_thread_ = std::thread([this] { RenderLoop(); });
  tick_thread_ = std::thread([this] { TickLoop(); });
}

TwinCamera::~TwinCamera() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_.store(true);
  }
  cv_.notify_all();
  if (render_thread_.joinable()) render_thread_.join();
  if (tick_thread_.joinable()) tick_thread_.join();
}

std::string TwinCamera::error() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return error_;
}

void TwinCamera::SetPick(std::uint64_t seed) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    seed_ = seed;
    render_now_ = true;
  }
  cv_.notify_all();
}

void TwinCamera::Stop() {
  std::lock_guard<std::mutex> lock(mutex_);
  stopped_ = true;
  if (fakenect_) fakenect_->Close();  // the reader plays what it has, then reads the end
}

std::filesystem::path TwinCamera::StartStream(const std::string& source) {
  if (source != "kinect" && source != "frames")
    throw InputError("twin camera: unknown source '" + source + "' (valid: kinect, frames)");
  std::unique_lock<std::mutex> lock(mutex_);
  if (!error_.empty()) throw CheckError("twin camera: " + error_);
  const std::filesystem::path old = options_.dir / ("stream_" + std::to_string(stream_));
  fakenect_.reset();
  frames_.reset();
  std::error_code ec;
  if (stream_ > 0) std::filesystem::remove_all(old, ec);
  ++stream_;
  const std::filesystem::path dir = options_.dir / ("stream_" + std::to_string(stream_));
  std::filesystem::remove_all(dir, ec);
  if (source == "kinect") fakenect_ = std::make_shared<FakenectLiveWriter>(dir);
  else frames_ = std::make_shared<FrameStreamWriter>(dir);
  source_ = source;
  const uint64_t gen = ++generation_;
  render_now_ = true;
  cv_.notify_all();
  if (stopped_) return dir;  // a stopped camera hands out a silent stream
  if (!cv_.wait_for(lock, std::chrono::seconds(30), [&] { return rendered_generation_ >= gen || !error_.empty(); }))
    throw CheckError("twin camera: no frame rendered within 30 s");
  if (!error_.empty()) throw CheckError("twin camera: " + error_);
  if (fakenect_) {
    // The reader's lag: it starts this far behind the newest frame and stays there.
    const std::size_t lead = static_cast<std::size_t>(std::ceil(options_.lead_s * options_.fakenect_hz));
    if (!cv_.wait_for(lock, std::chrono::seconds(30), [&] { return fakenect_->ticks() >= lead || !error_.empty(); }))
      throw CheckError("twin camera: fakenect stream did not start within 30 s");
  }
  return dir;
}

void TwinCamera::RenderLoop() {
  std::unique_ptr<Renderer> renderer;
  std::unique_ptr<SimState> snap;
  try {
    renderer = std::make_unique<Renderer>(world_.scene());
    snap = std::make_unique<SimState>(world_.scene_ptr());
  } catch (const std::exception& e) {
    std::lock_guard<std::mutex> lock(mutex_);
    error_ = std::string("cannot render: ") + e.what();
    cv_.notify_all();
    return;
  }
  const Scenario& sc = world_.scene().scenario();
  const DepthNoiseProfile noise = ParseDepthNoiseProfile(sc.cell.camera.noise);
  const int camera = world_.scene().wrist_camera_id();
  const mjModel* m = world_.scene().model();
  const auto period = std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(1.0 / options_.render_hz));
  auto next = Clock::now();
  while (!stop_.load()) {
    uint64_t gen = 0;
    std::uint64_t seed = 0;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      cv_.wait_until(lock, next, [&] { return stop_.load() || render_now_; });
      if (stop_.load()) break;
      render_now_ = false;
      next = Clock::now() + period;
      if (source_.empty() || stopped_) continue;
      gen = generation_;
      seed = seed_;
    }
    try {
      {
        std::lock_guard<std::mutex> lock(world_.mutex());
        const mjData* d = world_.state().data();
        mjData* s = snap->data();
        std::copy(d->qpos, d->qpos + m->nq, s->qpos);
        std::copy(d->qvel, d->qvel + m->nv, s->qvel);
        s->time = d->time;
      }
      mj_forward(m, snap->data());
      std::mt19937_64 light_rng = DeriveRng(seed, RngStream::kLights);
      std::mt19937_64 noise_rng = DeriveRng(seed, RngStream::kDepthNoise);
      RgbdFrame f = renderer->Render(*snap, camera, VaryLights(sc, light_rng));
      ApplyDepthNoise(noise, KinectV1NoiseConfig{}, f.intrinsics, f.rgb, f.depth, noise_rng);
      f.camera_name = "twin_wrist";
      f.instance_mask.release();  // a real camera has none
      // Written outside the lock (the ticks go on meanwhile); a stream replaced meanwhile
      // gets the next frame instead.
      std::shared_ptr<FakenectLiveWriter> fakenect;
      std::shared_ptr<FrameStreamWriter> frames;
      {
        std::lock_guard<std::mutex> lock(mutex_);
        if (gen != generation_ || stopped_) continue;
        fakenect = fakenect_;
        frames = frames_;
      }
      if (fakenect) fakenect->SetFrame(f);
      if (frames) frames->Add(f);
      std::lock_guard<std::mutex> lock(mutex_);
      if (gen != generation_) continue;
      rendered_generation_ = gen;
      ++renders_;
      cv_.notify_all();
    } catch (const std::exception& e) {
      std::lock_guard<std::mutex> lock(mutex_);
      error_ = std::string("render: ") + e.what();
      cv_.notify_all();
    }
  }
}

void TwinCamera::TickLoop() {
  const auto period = std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(1.0 / options_.fakenect_hz));
  auto next = Clock::now();
  while (!stop_.load()) {
    next += period;
    std::unique_lock<std::mutex> lock(mutex_);
    cv_.wait_until(lock, next, [&] { return stop_.load(); });
    if (stop_.load()) break;
    if (Clock::now() - next > 5 * period) next = Clock::now();  // fell far behind: do not burst
    if (!fakenect_ || stopped_) continue;
    try {
      if (fakenect_->Tick(WallNow())) cv_.notify_all();
    } catch (const std::exception& e) {
      error_ = std::string("fakenect stream: ") + e.what();
    }
  }
}

}  // namespace pb

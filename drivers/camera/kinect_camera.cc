#include "drivers/camera/kinect_camera.h"

#include <dlfcn.h>
#include <libfreenect.h>

#include <chrono>
#include <cstdlib>
#include <cstring>

#include "drivers/camera/fakenect_recording.h"
#include "pipeline/core/check.h"

#ifndef PICKBENCH_FAKENECT_DIR
#error "PICKBENCH_FAKENECT_DIR must be defined by the build (drivers/CMakeLists.txt)"
#endif

namespace pb {

namespace {

constexpr std::size_t kDepthPixels = static_cast<std::size_t>(kKinectWidth) * kKinectHeight;

}  // namespace

std::string FakenectLibraryDir() { return PICKBENCH_FAKENECT_DIR; }

bool FakenectLibraryLoaded() {
  Dl_info info{};
  if (::dladdr(reinterpret_cast<void*>(&freenect_init), &info) == 0 || info.dli_fname == nullptr) {
    return false;
  }
  return std::strstr(info.dli_fname, "/fakenect/") != nullptr;
}

KinectCamera::KinectCamera(KinectOptions options, CameraPoseFn pose)
    : options_(std::move(options)), pose_(std::move(pose)) {
  const std::string who = "Kinect '" + options_.camera_name + "'";
  const auto& c = options_.calibration;
  PB_CHECK(c.depth.width == kKinectWidth && c.depth.height == kKinectHeight,
           who << ": the depth stream is 640 x 480 (FREENECT_RESOLUTION_MEDIUM)");
  PB_CHECK(c.color.width == kKinectWidth && c.color.height == kKinectHeight,
           who << ": the colour stream is 640 x 480 (FREENECT_RESOLUTION_MEDIUM)");
  if (FakenectLibraryLoaded()) {
    const char* path = std::getenv("FAKENECT_PATH");
    if (path == nullptr || *path == '\0') {
      throw InputError(who + ": libfreenect's fakenect library is loaded but FAKENECT_PATH is "
                             "not set (it names the recording folder)");
    }
    ValidateFakenectRecording(path);
  }
  if (freenect_init(&ctx_, nullptr) < 0 || ctx_ == nullptr) {
    PB_CHECK(false, who << ": freenect_init failed (libusb unavailable?)");
  }
  freenect_set_log_level(ctx_, FREENECT_LOG_ERROR);
  freenect_select_subdevices(ctx_, FREENECT_DEVICE_CAMERA);
  const int n = freenect_num_devices(ctx_);
  if (n <= options_.device_index) {
    freenect_shutdown(ctx_);
    ctx_ = nullptr;
    PB_CHECK(false, who << ": no Kinect found (freenect_num_devices = " << n << ", index "
                        << options_.device_index << "); for a recording put " << FakenectLibraryDir()
                        << " on LD_LIBRARY_PATH and set FAKENECT_PATH");
  }
  if (freenect_open_device(ctx_, &dev_, options_.device_index) < 0) {
    freenect_shutdown(ctx_);
    ctx_ = nullptr;
    PB_CHECK(false, who << ": freenect_open_device(" << options_.device_index
                        << ") failed (permissions? the udev rule gives access to group plugdev)");
  }
  freenect_set_user(dev_, this);
  freenect_set_depth_callback(dev_, &KinectCamera::DepthCallback);
  freenect_set_video_callback(dev_, &KinectCamera::VideoCallback);
  const bool modes_ok =
      freenect_set_depth_mode(dev_, freenect_find_depth_mode(FREENECT_RESOLUTION_MEDIUM,
                                                              FREENECT_DEPTH_11BIT)) == 0 &&
      freenect_set_video_mode(dev_, freenect_find_video_mode(FREENECT_RESOLUTION_MEDIUM,
                                                              FREENECT_VIDEO_RGB)) == 0;
  if (!modes_ok || freenect_start_depth(dev_) < 0 || freenect_start_video(dev_) < 0) {
    freenect_close_device(dev_);
    freenect_shutdown(ctx_);
    dev_ = nullptr;
    ctx_ = nullptr;
    PB_CHECK(false, who << ": cannot start the 640x480 11-bit depth and RGB streams");
  }
  running_.store(true);
  thread_ = std::thread([this] { EventLoop(); });
}

KinectCamera::~KinectCamera() {
  running_.store(false);
  if (thread_.joinable()) thread_.join();
  if (dev_ != nullptr) {
    freenect_stop_depth(dev_);
    freenect_stop_video(dev_);
    freenect_close_device(dev_);
  }
  if (ctx_ != nullptr) freenect_shutdown(ctx_);
}

void KinectCamera::EventLoop() {
  while (running_.load()) {
    timeval tv{0, 100000};
    const int r = freenect_process_events_timeout(ctx_, &tv);
    if (r < 0) {
      {
        std::lock_guard<std::mutex> lock(mutex_);
        end_reason_ = "freenect_process_events returned " + std::to_string(r) +
                      (FakenectLibraryLoaded() ? " (the fakenect recording has played out)"
                                               : " (device error or unplugged)");
      }
      ended_.store(true);
      cv_.notify_all();
      return;
    }
  }
}

void KinectCamera::DepthCallback(::_freenect_device* dev, void* data, uint32_t timestamp) {
  auto* self = static_cast<KinectCamera*>(freenect_get_user(dev));
  if (self == nullptr || data == nullptr) return;
  {
    std::lock_guard<std::mutex> lock(self->mutex_);
    const auto* p = static_cast<const uint16_t*>(data);
    self->depth_.assign(p, p + kDepthPixels);
    self->depth_timestamp_ = timestamp;
  }
  self->depth_count_++;
  self->cv_.notify_all();
}

void KinectCamera::VideoCallback(::_freenect_device* dev, void* data, uint32_t timestamp) {
  auto* self = static_cast<KinectCamera*>(freenect_get_user(dev));
  if (self == nullptr || data == nullptr) return;
  {
    std::lock_guard<std::mutex> lock(self->mutex_);
    const auto* p = static_cast<const uint8_t*>(data);
    self->video_.assign(p, p + kDepthPixels * 3);
    self->video_timestamp_ = timestamp;
  }
  self->video_count_++;
  self->cv_.notify_all();
}

RgbdFrame KinectCamera::Capture(double timeout_s) {
  const uint64_t d0 = depth_count_.load();
  const uint64_t v0 = video_count_.load();
  std::vector<uint16_t> depth;
  std::vector<uint8_t> video;
  {
    std::unique_lock<std::mutex> lock(mutex_);
    cv_.wait_for(
        lock, std::chrono::duration<double>(std::max(0.0, timeout_s)),
        [&] { return (depth_count_.load() > d0 && video_count_.load() > v0) || ended_.load(); });
    if (!(depth_count_.load() > d0 && video_count_.load() > v0)) {
      PB_CHECK(false, "Kinect '" << options_.camera_name << "': no depth + colour frame within "
                                 << timeout_s << " s"
                                 << (ended_.load() ? ": stream ended: " + end_reason_ : std::string()));
    }
    depth = depth_;
    video = video_;
  }
  RgbdFrame f;
  f.camera_name = options_.camera_name;
  f.intrinsics = options_.calibration.color;
  const cv::Mat raw(kKinectHeight, kKinectWidth, CV_16UC1, depth.data());
  f.depth = RegisterKinectDepthToColor(options_.calibration, raw);
  f.rgb = cv::Mat(kKinectHeight, kKinectWidth, CV_8UC3, video.data()).clone();
  f.X_BC = pose_ ? pose_() : Eigen::Isometry3d::Identity();
  f.stamp = std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
  return f;
}

cv::Mat KinectCamera::LatestRawDisparity() const {
  std::lock_guard<std::mutex> lock(mutex_);
  if (depth_.empty()) return {};
  return cv::Mat(kKinectHeight, kKinectWidth, CV_16UC1, const_cast<uint16_t*>(depth_.data())).clone();
}

}  // namespace pb

#include "drivers/ur/rtde_client.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "drivers/net/tcp.h"

namespace pb {

namespace {

using Clock = std::chrono::steady_clock;

template <typename T>
T Get(const std::vector<rtde::FieldValue>& v, int index) {
  return std::get<T>(v[static_cast<std::size_t>(index)]);
}

Ur10Joints ToJoints(const rtde::Vector6d& a) {
  Ur10Joints q;
  for (int i = 0; i < 6; ++i) q[i] = a[static_cast<std::size_t>(i)];
  return q;
}

}  // namespace

double UrRobotState::SpeedFraction() const {
  const double s = speed_scaling * target_speed_fraction;
  if (!std::isfinite(s)) return 0.0;
  return std::clamp(s, 0.0, 1.0);
}

const std::vector<std::string>& RtdeStateFieldNames() {
  static const std::vector<std::string> names = {
      "timestamp",         "actual_q",           "actual_qd",          "target_q",
      "actual_TCP_pose",   "robot_mode",         "safety_mode",        "safety_status_bits",
      "robot_status_bits", "runtime_state",      "speed_scaling",      "target_speed_fraction"};
  return names;
}

RtdeClient::RtdeClient(RtdeClientOptions options)
    : options_(std::move(options)),
      endpoint_(options_.host + ":" + std::to_string(options_.port)),
      wake_(std::make_unique<WakeEvent>()) {
  auto fail = [this](const std::string& step, const std::string& why) -> RtdeError {
    return RtdeError(endpoint_ + ": RTDE " + step + ": " + why);
  };
  if (options_.host.empty()) throw RtdeError("RTDE: no controller host given");
  if (!(options_.frequency_hz > 0.0) || !std::isfinite(options_.frequency_hz)) {
    throw fail("setup", "frequency must be > 0 Hz, got " + std::to_string(options_.frequency_hz));
  }
  if (!(options_.stale_periods > 0.0) || !std::isfinite(options_.stale_periods)) {
    throw fail("setup", "stale_periods must be > 0, got " + std::to_string(options_.stale_periods));
  }
  const int base = options_.register_base;
  if (base < 0 || options_.input_int_count < 0 || options_.input_double_count < 0 ||
      options_.output_int_count < 0 || options_.output_double_count < 0 ||
      base + std::max({options_.input_int_count, options_.input_double_count,
                       options_.output_int_count, options_.output_double_count}) > 48) {
    throw fail("setup", "register block base " + std::to_string(base) +
                            " with the given counts does not fit registers 0-47");
  }
  try {
    stream_ = std::make_unique<TcpStream>(
        TcpStream::Connect(options_.host, options_.port, options_.connect_timeout_s));

    // Protocol version 2 only: the data package layout (recipe id) and the O request
    // (frequency) differ in version 1.
    Send(rtde::EncodeRequestProtocolVersion(rtde::kProtocolVersion));
    if (!rtde::DecodeAccepted(ReadReplySync(rtde::MessageType::kRequestProtocolVersion,
                                            "protocol negotiation"),
                              rtde::MessageType::kRequestProtocolVersion)) {
      throw fail("protocol negotiation", "controller refused protocol version 2");
    }

    Send(rtde::EncodeGetControllerVersion());
    version_ = rtde::DecodeControllerVersion(
        ReadReplySync(rtde::MessageType::kGetUrControlVersion, "controller version"));
    const double max_hz = version_.major < 5 ? 125.0 : 500.0;
    if (options_.frequency_hz > max_hz) {
      throw fail("setup outputs", "frequency " + std::to_string(options_.frequency_hz) +
                                      " Hz exceeds the " + std::to_string(max_hz) +
                                      " Hz maximum of controller " + rtde::ToString(version_));
    }

    std::vector<std::string> outputs = RtdeStateFieldNames();
    for (int i = 0; i < options_.output_int_count; ++i) {
      outputs.push_back("output_int_register_" + std::to_string(base + i));
    }
    for (int i = 0; i < options_.output_double_count; ++i) {
      outputs.push_back("output_double_register_" + std::to_string(base + i));
    }
    outputs.insert(outputs.end(), options_.extra_outputs.begin(), options_.extra_outputs.end());
    Send(rtde::EncodeSetupOutputs({options_.frequency_hz, outputs}));
    output_recipe_ = rtde::Recipe::FromSetupReply(
        outputs,
        rtde::DecodeSetupReply(ReadReplySync(rtde::MessageType::kSetupOutputs, "setup outputs"),
                               rtde::MessageType::kSetupOutputs),
        rtde::MessageType::kSetupOutputs);
    // The state conversion below relies on these types.
    const std::vector<rtde::FieldType> expected = {
        rtde::FieldType::kDouble,   rtde::FieldType::kVector6d, rtde::FieldType::kVector6d,
        rtde::FieldType::kVector6d, rtde::FieldType::kVector6d, rtde::FieldType::kInt32,
        rtde::FieldType::kInt32,    rtde::FieldType::kUint32,   rtde::FieldType::kUint32,
        rtde::FieldType::kUint32,   rtde::FieldType::kDouble,   rtde::FieldType::kDouble};
    for (std::size_t i = 0; i < expected.size(); ++i) {
      if (output_recipe_.types()[i] != expected[i]) {
        throw fail("setup outputs",
                   "field '" + outputs[i] + "' has type " +
                       std::string(rtde::ToString(output_recipe_.types()[i])) + ", expected " +
                       std::string(rtde::ToString(expected[i])));
      }
    }
    for (int i = 0; i < options_.output_int_count + options_.output_double_count; ++i) {
      const auto t = output_recipe_.types()[expected.size() + static_cast<std::size_t>(i)];
      const auto want = i < options_.output_int_count ? rtde::FieldType::kInt32
                                                      : rtde::FieldType::kDouble;
      if (t != want) {
        throw fail("setup outputs", "register field '" + outputs[expected.size() + i] +
                                        "' has type " + std::string(rtde::ToString(t)));
      }
    }

    // No register inputs (both counts 0): a read-only client that claims no input and can
    // write nothing but the slider (the real backend's dry run).
    std::vector<std::string> inputs;
    for (int i = 0; i < options_.input_int_count; ++i) {
      inputs.push_back("input_int_register_" + std::to_string(base + i));
    }
    for (int i = 0; i < options_.input_double_count; ++i) {
      inputs.push_back("input_double_register_" + std::to_string(base + i));
    }
    if (!inputs.empty()) {
      Send(rtde::EncodeSetupInputs(inputs));
      register_recipe_ = rtde::Recipe::FromSetupReply(
          inputs,
          rtde::DecodeSetupReply(ReadReplySync(rtde::MessageType::kSetupInputs, "setup inputs"),
                                 rtde::MessageType::kSetupInputs),
          rtde::MessageType::kSetupInputs);
    }
    for (std::size_t i = 0; i < inputs.size(); ++i) {
      const auto want = static_cast<int>(i) < options_.input_int_count ? rtde::FieldType::kInt32
                                                                      : rtde::FieldType::kDouble;
      if (register_recipe_.types()[i] != want) {
        throw fail("setup inputs", "field '" + inputs[i] + "' has type " +
                                       std::string(rtde::ToString(register_recipe_.types()[i])));
      }
    }

    const std::vector<std::string> slider = {"speed_slider_mask", "speed_slider_fraction"};
    if (options_.speed_slider) {
      Send(rtde::EncodeSetupInputs(slider));
      slider_recipe_ = rtde::Recipe::FromSetupReply(
          slider,
          rtde::DecodeSetupReply(
              ReadReplySync(rtde::MessageType::kSetupInputs, "setup speed slider inputs"),
              rtde::MessageType::kSetupInputs),
          rtde::MessageType::kSetupInputs);
      if (slider_recipe_.types() !=
          std::vector<rtde::FieldType>{rtde::FieldType::kUint32, rtde::FieldType::kDouble}) {
        throw fail("setup speed slider inputs", "unexpected field types");
      }
    }
  } catch (const RtdeError&) {
    throw;
  } catch (const rtde::ProtocolError& e) {
    throw RtdeError(endpoint_ + ": RTDE setup: " + e.what());
  } catch (const NetworkError& e) {
    throw RtdeError(std::string("RTDE setup: ") + e.what());
  }
  reader_ = std::thread([this] { ReaderLoop(); });
}

RtdeClient::~RtdeClient() {
  if (!failed_.load()) {
    try {
      Send(rtde::EncodePause());
    } catch (...) {
      // Best effort: the socket closes below anyway.
    }
  }
  stopping_.store(true);
  wake_->Signal();
  if (reader_.joinable()) reader_.join();
  stream_.reset();
}

void RtdeClient::Send(const rtde::Message& m) {
  const auto bytes = rtde::Encode(m);
  std::lock_guard<std::mutex> lock(write_mutex_);
  stream_->WriteAll(bytes.data(), bytes.size(), options_.write_timeout_s);
}

rtde::Message RtdeClient::ReadReplySync(rtde::MessageType type, const char* step) {
  const auto deadline = Clock::now() + Seconds(options_.reply_timeout_s);
  for (;;) {
    while (auto m = splitter_.Next()) {
      if (m->type == rtde::MessageType::kTextMessage) {
        texts_.push_back(rtde::DecodeTextMessage(*m));
        continue;
      }
      if (m->type != type) {
        throw RtdeError(endpoint_ + ": RTDE " + step + ": expected a reply " +
                        rtde::ToString(type) + ", got " + rtde::ToString(m->type));
      }
      return *m;
    }
    const double left = std::chrono::duration<double>(deadline - Clock::now()).count();
    if (left <= 0.0) {
      throw RtdeError(endpoint_ + ": RTDE " + step + ": no reply " + rtde::ToString(type) +
                      " within " + std::to_string(options_.reply_timeout_s) + " s");
    }
    uint8_t buf[4096];
    const std::size_t n = stream_->ReadSome(buf, sizeof(buf), left);
    splitter_.Feed(buf, n);
  }
}

bool RtdeClient::AwaitControlReply(rtde::MessageType type, const char* step) {
  std::unique_lock<std::mutex> lock(mutex_);
  const bool got = cv_.wait_for(lock, Seconds(options_.reply_timeout_s), [&] {
    return failed_.load() || !control_replies_.empty();
  });
  if (failed_.load()) throw RtdeError(failure_);
  if (!got) {
    throw RtdeError(endpoint_ + ": RTDE " + step + ": no reply within " +
                    std::to_string(options_.reply_timeout_s) + " s");
  }
  const auto [t, accepted] = control_replies_.front();
  control_replies_.pop_front();
  if (t != type) {
    throw RtdeError(endpoint_ + ": RTDE " + step + ": expected a reply " + rtde::ToString(type) +
                    ", got " + rtde::ToString(t));
  }
  return accepted;
}

void RtdeClient::Start() {
  if (failed_.load()) throw RtdeError(failure());
  try {
    Send(rtde::EncodeStart());
  } catch (const NetworkError& e) {
    throw RtdeError(std::string("RTDE start: ") + e.what());
  }
  if (!AwaitControlReply(rtde::MessageType::kStart, "start")) {
    throw RtdeError(endpoint_ + ": RTDE start: controller refused to start the stream");
  }
}

void RtdeClient::Pause() {
  if (failed_.load()) throw RtdeError(failure());
  try {
    Send(rtde::EncodePause());
  } catch (const NetworkError& e) {
    throw RtdeError(std::string("RTDE pause: ") + e.what());
  }
  if (!AwaitControlReply(rtde::MessageType::kPause, "pause")) {
    throw RtdeError(endpoint_ + ": RTDE pause: controller refused to pause the stream");
  }
}

void RtdeClient::ReaderLoop() {
  try {
    for (;;) {
      // Messages already buffered by the synchronous setup reads come first.
      while (auto m = splitter_.Next()) Handle(*m);
      if (stopping_.load()) return;
      uint8_t buf[8192];
      const std::size_t n = stream_->ReadSome(buf, sizeof(buf), 1.0, wake_.get());
      if (stopping_.load()) return;
      splitter_.Feed(buf, n);
    }
  } catch (const NetworkError& e) {
    if (!stopping_.load()) Fail(std::string("RTDE stream: ") + e.what());
  } catch (const std::exception& e) {
    Fail(endpoint_ + ": RTDE stream: " + e.what());
  }
}

void RtdeClient::Handle(const rtde::Message& m) {
  using rtde::MessageType;
  switch (m.type) {
    case MessageType::kDataPackage: {
      const auto values = output_recipe_.Unpack(rtde::DecodeDataPackage(m));
      UrRobotState s;
      s.received = Clock::now();
      s.timestamp = Get<double>(values, 0);
      s.actual_q = ToJoints(Get<rtde::Vector6d>(values, 1));
      s.actual_qd = ToJoints(Get<rtde::Vector6d>(values, 2));
      s.target_q = ToJoints(Get<rtde::Vector6d>(values, 3));
      s.actual_tcp_pose = Get<rtde::Vector6d>(values, 4);
      s.robot_mode = Get<int32_t>(values, 5);
      s.safety_mode = Get<int32_t>(values, 6);
      s.safety_status_bits = Get<uint32_t>(values, 7);
      s.robot_status_bits = Get<uint32_t>(values, 8);
      s.runtime_state = Get<uint32_t>(values, 9);
      s.speed_scaling = Get<double>(values, 10);
      s.target_speed_fraction = Get<double>(values, 11);
      int k = 12;
      for (int i = 0; i < options_.output_int_count; ++i) s.output_int.push_back(Get<int32_t>(values, k++));
      for (int i = 0; i < options_.output_double_count; ++i) {
        s.output_double.push_back(Get<double>(values, k++));
      }
      s.extra.assign(values.begin() + k, values.end());
      {
        std::lock_guard<std::mutex> lock(mutex_);
        s.sequence = ++sequence_;
        latest_ = std::move(s);
      }
      cv_.notify_all();
      return;
    }
    case MessageType::kTextMessage: {
      auto t = rtde::DecodeTextMessage(m);
      std::lock_guard<std::mutex> lock(mutex_);
      texts_.push_back(std::move(t));
      if (texts_.size() > 100) texts_.pop_front();
      return;
    }
    case MessageType::kStart:
    case MessageType::kPause: {
      const bool accepted = rtde::DecodeAccepted(m, m.type);
      {
        std::lock_guard<std::mutex> lock(mutex_);
        control_replies_.emplace_back(m.type, accepted);
      }
      cv_.notify_all();
      return;
    }
    default:
      throw rtde::ProtocolError("unexpected " + rtde::ToString(m.type) + " while streaming");
  }
}

void RtdeClient::Fail(const std::string& why) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (failure_.empty()) failure_ = why;
  }
  failed_.store(true);
  cv_.notify_all();
}

std::string RtdeClient::failure() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return failure_;
}

std::optional<UrRobotState> RtdeClient::Latest() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return latest_;
}

std::optional<UrRobotState> RtdeClient::WaitNext(uint64_t after, double timeout_s) const {
  std::unique_lock<std::mutex> lock(mutex_);
  cv_.wait_for(lock, Seconds(std::max(0.0, timeout_s)), [&] {
    return failed_.load() || (latest_ && latest_->sequence > after);
  });
  if (latest_ && latest_->sequence > after) return latest_;
  if (failed_.load()) throw RtdeError(failure_);
  return std::nullopt;
}

double RtdeClient::Age(Clock::time_point now) const {
  std::lock_guard<std::mutex> lock(mutex_);
  if (!latest_) return std::numeric_limits<double>::infinity();
  return std::chrono::duration<double>(now - latest_->received).count();
}

bool RtdeClient::IsStale(Clock::time_point now) const { return Age(now) > stale_after_s(); }

void RtdeClient::SendRegisters(std::span<const int32_t> ints, std::span<const double> doubles) {
  if (options_.input_int_count + options_.input_double_count == 0) {
    throw RtdeError(endpoint_ + ": RTDE inputs: this client set up no register inputs (read only)");
  }
  if (ints.size() != static_cast<std::size_t>(options_.input_int_count) ||
      doubles.size() != static_cast<std::size_t>(options_.input_double_count)) {
    throw RtdeError(endpoint_ + ": RTDE inputs: recipe needs " +
                    std::to_string(options_.input_int_count) + " ints and " +
                    std::to_string(options_.input_double_count) + " doubles, got " +
                    std::to_string(ints.size()) + " and " + std::to_string(doubles.size()));
  }
  std::vector<rtde::FieldValue> values;
  values.reserve(ints.size() + doubles.size());
  for (int32_t v : ints) values.emplace_back(v);
  for (std::size_t i = 0; i < doubles.size(); ++i) {
    if (!std::isfinite(doubles[i])) {
      throw RtdeError(endpoint_ + ": RTDE inputs: " +
                      register_recipe_.names()[ints.size() + i] + " is not finite");
    }
    values.emplace_back(doubles[i]);
  }
  if (failed_.load()) throw RtdeError(failure());
  try {
    Send(rtde::EncodeDataPackage(register_recipe_.Pack(values)));
  } catch (const NetworkError& e) {
    Fail(std::string("RTDE inputs: ") + e.what());
    throw RtdeError(std::string("RTDE inputs: ") + e.what());
  }
}

void RtdeClient::SetSpeedSlider(double fraction) {
  if (!(fraction >= 0.0 && fraction <= 1.0)) {
    throw RtdeError(endpoint_ + ": speed slider fraction must be in [0, 1], got " +
                    std::to_string(fraction));
  }
  if (slider_recipe_.size() == 0) {
    throw RtdeError(endpoint_ + ": speed slider: not set up (RtdeClientOptions::speed_slider)");
  }
  if (failed_.load()) throw RtdeError(failure());
  try {
    Send(rtde::EncodeDataPackage(slider_recipe_.Pack({uint32_t{1}, fraction})));
  } catch (const NetworkError& e) {
    Fail(std::string("RTDE speed slider: ") + e.what());
    throw RtdeError(std::string("RTDE speed slider: ") + e.what());
  }
}

std::vector<rtde::TextMessage> RtdeClient::TakeTextMessages() {
  std::lock_guard<std::mutex> lock(mutex_);
  std::vector<rtde::TextMessage> out(texts_.begin(), texts_.end());
  texts_.clear();
  return out;
}

}  // namespace pb

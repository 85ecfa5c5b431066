#include "drivers/ur/rtde_protocol.h"

#include <algorithm>
#include <bit>
#include <charconv>
#include <cstring>
#include <map>
#include <set>
#include <sstream>

namespace pb::rtde {

namespace {

// Big-endian writer.
class Writer {
 public:
  void U8(uint8_t v) { out_.push_back(v); }
  void U16(uint16_t v) {
    out_.push_back(static_cast<uint8_t>(v >> 8));
    out_.push_back(static_cast<uint8_t>(v));
  }
  void U32(uint32_t v) {
    for (int s = 24; s >= 0; s -= 8) out_.push_back(static_cast<uint8_t>(v >> s));
  }
  void U64(uint64_t v) {
    for (int s = 56; s >= 0; s -= 8) out_.push_back(static_cast<uint8_t>(v >> s));
  }
  void I32(int32_t v) { U32(static_cast<uint32_t>(v)); }
  void F64(double v) { U64(std::bit_cast<uint64_t>(v)); }
  void Bytes(std::string_view s) { out_.insert(out_.end(), s.begin(), s.end()); }
  std::vector<uint8_t>& out() { return out_; }

 private:
  std::vector<uint8_t> out_;
};

// Big-endian reader over a payload; every read is bounds-checked and names `what_`.
class Reader {
 public:
  Reader(const std::vector<uint8_t>& data, std::string what) : data_(data), what_(std::move(what)) {}
  uint8_t U8() {
    Need(1);
    return data_[pos_++];
  }
  uint16_t U16() {
    Need(2);
    const uint16_t v = static_cast<uint16_t>((data_[pos_] << 8) | data_[pos_ + 1]);
    pos_ += 2;
    return v;
  }
  uint32_t U32() {
    Need(4);
    uint32_t v = 0;
    for (int i = 0; i < 4; ++i) v = (v << 8) | data_[pos_ + i];
    pos_ += 4;
    return v;
  }
  uint64_t U64() {
    Need(8);
    uint64_t v = 0;
    for (int i = 0; i < 8; ++i) v = (v << 8) | data_[pos_ + i];
    pos_ += 8;
    return v;
  }
  int32_t I32() { return static_cast<int32_t>(U32()); }
  double F64() { return std::bit_cast<double>(U64()); }
  std::string Text(std::size_t n) {
    Need(n);
    std::string s(data_.begin() + static_cast<std::ptrdiff_t>(pos_),
                  data_.begin() + static_cast<std::ptrdiff_t>(pos_ + n));
    pos_ += n;
    return s;
  }
  std::string Rest() { return Text(data_.size() - pos_); }
  std::size_t left() const { return data_.size() - pos_; }
  void ExpectEnd() const {
    if (pos_ != data_.size()) {
      throw ProtocolError(what_ + ": " + std::to_string(data_.size() - pos_) +
                          " unexpected bytes after the payload (payload " +
                          std::to_string(data_.size()) + " bytes)");
    }
  }

 private:
  void Need(std::size_t n) const {
    if (data_.size() - pos_ < n) {
      throw ProtocolError(what_ + ": truncated: needs " + std::to_string(pos_ + n) +
                          " payload bytes, has " + std::to_string(data_.size()));
    }
  }
  const std::vector<uint8_t>& data_;
  std::string what_;
  std::size_t pos_ = 0;
};

void ExpectType(const Message& m, MessageType type, const char* what) {
  if (m.type != type) {
    throw ProtocolError(std::string("expected ") + what + " " + ToString(type) + ", got " +
                        ToString(m.type));
  }
}

void ExpectSize(const Message& m, std::size_t size, const std::string& what) {
  if (m.payload.size() != size) {
    throw ProtocolError(what + ": payload must be exactly " + std::to_string(size) +
                        " bytes, got " + std::to_string(m.payload.size()));
  }
}

std::string Printable(std::string_view s, std::size_t max = 40) {
  std::string out;
  for (char c : s.substr(0, max)) {
    const auto u = static_cast<unsigned char>(c);
    if (u >= 0x20 && u < 0x7f) {
      out += c;
    } else {
      char buf[8];
      std::snprintf(buf, sizeof(buf), "\\x%02x", u);
      out += buf;
    }
  }
  if (s.size() > max) out += "...";
  return out;
}

// Name -> type tables, built once.
struct FieldTables {
  std::map<std::string, FieldType, std::less<>> outputs, inputs;
  FieldTables() {
    using T = FieldType;
    for (const char* n : {"target_q", "target_qd", "target_qdd", "target_current",
                          "target_moment", "actual_q", "actual_qd", "actual_current",
                          "joint_control_output", "actual_TCP_pose", "actual_TCP_speed",
                          "actual_TCP_force", "target_TCP_pose", "target_TCP_speed",
                          "joint_temperatures", "actual_joint_voltage"}) {
      outputs[n] = T::kVector6d;
    }
    for (const char* n : {"timestamp", "actual_execution_time", "speed_scaling",
                          "target_speed_fraction", "actual_momentum", "actual_main_voltage",
                          "actual_robot_voltage", "actual_robot_current", "io_current",
                          "tool_output_current", "tool_temperature", "tcp_force_scalar",
                          "standard_analog_input0", "standard_analog_input1",
                          "standard_analog_output0", "standard_analog_output1"}) {
      outputs[n] = T::kDouble;
    }
    for (const char* n : {"robot_mode", "safety_mode", "safety_status", "tool_output_voltage"}) {
      outputs[n] = T::kInt32;
    }
    for (const char* n : {"runtime_state", "robot_status_bits", "safety_status_bits",
                          "analog_io_types", "tool_mode", "tool_analog_input_types",
                          "output_bit_registers0_to_31", "output_bit_registers32_to_63"}) {
      outputs[n] = T::kUint32;
    }
    outputs["joint_mode"] = T::kVector6Int32;
    outputs["actual_digital_input_bits"] = T::kUint64;
    outputs["actual_digital_output_bits"] = T::kUint64;
    outputs["actual_tool_accelerometer"] = T::kVector3d;
    outputs["elbow_position"] = T::kVector3d;
    outputs["elbow_velocity"] = T::kVector3d;
    for (int i = 0; i < 48; ++i) {
      outputs["output_int_register_" + std::to_string(i)] = T::kInt32;
      outputs["output_double_register_" + std::to_string(i)] = T::kDouble;
      inputs["input_int_register_" + std::to_string(i)] = T::kInt32;
      inputs["input_double_register_" + std::to_string(i)] = T::kDouble;
    }
    for (int i = 64; i < 128; ++i) {
      outputs["output_bit_register_" + std::to_string(i)] = T::kBool;
      inputs["input_bit_register_" + std::to_string(i)] = T::kBool;
    }
    inputs["input_bit_registers0_to_31"] = T::kUint32;
    inputs["input_bit_registers32_to_63"] = T::kUint32;
    // Input registers can be read back as outputs.
    for (const auto& [name, type] : inputs) outputs[name] = type;
    inputs["speed_slider_mask"] = T::kUint32;
    inputs["speed_slider_fraction"] = T::kDouble;
    for (const char* n : {"standard_digital_output_mask", "standard_digital_output",
                          "configurable_digital_output_mask", "configurable_digital_output",
                          "tool_digital_output_mask", "tool_digital_output",
                          "standard_analog_output_mask", "standard_analog_output_type"}) {
      inputs[n] = T::kUint8;
    }
    inputs["standard_analog_output_0"] = T::kDouble;
    inputs["standard_analog_output_1"] = T::kDouble;
    inputs["external_force_torque"] = T::kVector6d;
  }
};

const FieldTables& Tables() {
  static const FieldTables tables;
  return tables;
}

}  // namespace

// ---- messages ------------------------------------------------------------------------------
bool IsKnownMessageType(uint8_t b) {
  switch (b) {
    case 'V': case 'v': case 'M': case 'U': case 'O': case 'I': case 'S': case 'P':
      return true;
    default:
      return false;
  }
}

std::string ToString(MessageType type) {
  const auto b = static_cast<uint8_t>(type);
  const char* name = nullptr;
  switch (type) {
    case MessageType::kRequestProtocolVersion: name = "request protocol version"; break;
    case MessageType::kGetUrControlVersion: name = "controller version"; break;
    case MessageType::kTextMessage: name = "text message"; break;
    case MessageType::kDataPackage: name = "data package"; break;
    case MessageType::kSetupOutputs: name = "setup outputs"; break;
    case MessageType::kSetupInputs: name = "setup inputs"; break;
    case MessageType::kStart: name = "start"; break;
    case MessageType::kPause: name = "pause"; break;
  }
  if (name == nullptr) {
    char buf[8];
    std::snprintf(buf, sizeof(buf), "0x%02x", b);
    return std::string("unknown type ") + buf;
  }
  return std::string("'") + static_cast<char>(b) + "' (" + name + ")";
}

std::vector<uint8_t> Encode(const Message& message) {
  const std::size_t size = kHeaderSize + message.payload.size();
  if (size > kMaxEncodableMessageSize) {
    throw ProtocolError("cannot encode " + ToString(message.type) + ": " + std::to_string(size) +
                        " bytes exceed the 16-bit size field (65535)");
  }
  std::vector<uint8_t> out;
  out.reserve(size);
  out.push_back(static_cast<uint8_t>(size >> 8));
  out.push_back(static_cast<uint8_t>(size));
  out.push_back(static_cast<uint8_t>(message.type));
  out.insert(out.end(), message.payload.begin(), message.payload.end());
  return out;
}

MessageSplitter::MessageSplitter(std::size_t max_message_size)
    : max_message_size_(std::clamp<std::size_t>(max_message_size, kHeaderSize,
                                                kMaxEncodableMessageSize)) {}

void MessageSplitter::Feed(const uint8_t* data, std::size_t size) {
  if (size == 0) return;
  // Compact now and then so the buffer does not grow with the stream.
  if (read_pos_ > 0 && read_pos_ >= buffer_.size() / 2) {
    buffer_.erase(buffer_.begin(), buffer_.begin() + static_cast<std::ptrdiff_t>(read_pos_));
    read_pos_ = 0;
  }
  buffer_.insert(buffer_.end(), data, data + size);
}

std::optional<Message> MessageSplitter::Next() {
  if (!error_.empty()) throw ProtocolError(error_);
  if (buffered() < kHeaderSize) return std::nullopt;
  const uint8_t* h = buffer_.data() + read_pos_;
  const std::size_t size = (static_cast<std::size_t>(h[0]) << 8) | h[1];
  const uint8_t type = h[2];
  std::string problem;
  if (size < kHeaderSize) {
    problem = "size field " + std::to_string(size) + " is below the 3 header bytes";
  } else if (size > max_message_size_) {
    problem = "size field " + std::to_string(size) + " exceeds the limit of " +
              std::to_string(max_message_size_) + " bytes";
  } else if (!IsKnownMessageType(type)) {
    problem = ToString(static_cast<MessageType>(type));
  }
  if (!problem.empty()) {
    error_ = "RTDE stream corrupt at byte " + std::to_string(consumed_) + ": " + problem +
             " (type byte " + std::to_string(type) + ")";
    throw ProtocolError(error_);
  }
  if (buffered() < size) return std::nullopt;
  Message m;
  m.type = static_cast<MessageType>(type);
  m.payload.assign(h + kHeaderSize, h + size);
  read_pos_ += size;
  consumed_ += size;
  return m;
}

// ---- field types ---------------------------------------------------------------------------
std::string_view ToString(FieldType type) {
  switch (type) {
    case FieldType::kBool: return "BOOL";
    case FieldType::kUint8: return "UINT8";
    case FieldType::kUint32: return "UINT32";
    case FieldType::kUint64: return "UINT64";
    case FieldType::kInt32: return "INT32";
    case FieldType::kDouble: return "DOUBLE";
    case FieldType::kVector3d: return "VECTOR3D";
    case FieldType::kVector6d: return "VECTOR6D";
    case FieldType::kVector6Int32: return "VECTOR6INT32";
    case FieldType::kVector6Uint32: return "VECTOR6UINT32";
  }
  return "?";
}

std::optional<FieldType> ParseFieldType(std::string_view name) {
  for (int i = 0; i <= static_cast<int>(FieldType::kVector6Uint32); ++i) {
    const auto t = static_cast<FieldType>(i);
    if (ToString(t) == name) return t;
  }
  return std::nullopt;
}

std::size_t WireSize(FieldType type) {
  switch (type) {
    case FieldType::kBool: return 1;
    case FieldType::kUint8: return 1;
    case FieldType::kUint32: return 4;
    case FieldType::kUint64: return 8;
    case FieldType::kInt32: return 4;
    case FieldType::kDouble: return 8;
    case FieldType::kVector3d: return 24;
    case FieldType::kVector6d: return 48;
    case FieldType::kVector6Int32: return 24;
    case FieldType::kVector6Uint32: return 24;
  }
  return 0;
}

FieldType TypeOf(const FieldValue& value) { return static_cast<FieldType>(value.index()); }

std::optional<FieldType> OutputFieldType(std::string_view name) {
  const auto& t = Tables().outputs;
  const auto it = t.find(name);
  if (it == t.end()) return std::nullopt;
  return it->second;
}

std::optional<FieldType> InputFieldType(std::string_view name) {
  const auto& t = Tables().inputs;
  const auto it = t.find(name);
  if (it == t.end()) return std::nullopt;
  return it->second;
}

std::string ToString(const ControllerVersion& v) {
  return std::to_string(v.major) + "." + std::to_string(v.minor) + "." + std::to_string(v.bugfix) +
         "." + std::to_string(v.build);
}

std::vector<std::string> SplitNames(std::string_view text, std::string_view what) {
  std::vector<std::string> out;
  if (text.empty()) return out;
  std::size_t start = 0;
  for (;;) {
    const std::size_t comma = text.find(',', start);
    const std::string_view item =
        text.substr(start, comma == std::string_view::npos ? std::string_view::npos : comma - start);
    if (item.empty()) {
      throw ProtocolError(std::string(what) + ": empty item in list '" + Printable(text) + "'");
    }
    out.emplace_back(item);
    if (comma == std::string_view::npos) break;
    start = comma + 1;
  }
  return out;
}

std::string JoinNames(const std::vector<std::string>& names) {
  std::string out;
  for (std::size_t i = 0; i < names.size(); ++i) out += (i ? "," : "") + names[i];
  return out;
}

// ---- encoders ------------------------------------------------------------------------------
Message EncodeRequestProtocolVersion(uint16_t version) {
  Writer w;
  w.U16(version);
  return {MessageType::kRequestProtocolVersion, std::move(w.out())};
}

Message EncodeGetControllerVersion() { return {MessageType::kGetUrControlVersion, {}}; }

Message EncodeSetupOutputs(const SetupOutputsRequest& request) {
  Writer w;
  w.F64(request.frequency);
  w.Bytes(JoinNames(request.names));
  return {MessageType::kSetupOutputs, std::move(w.out())};
}

Message EncodeSetupInputs(const std::vector<std::string>& names) {
  Writer w;
  w.Bytes(JoinNames(names));
  return {MessageType::kSetupInputs, std::move(w.out())};
}

Message EncodeStart() { return {MessageType::kStart, {}}; }
Message EncodePause() { return {MessageType::kPause, {}}; }

Message EncodeDataPackage(const DataPackage& package) {
  Message m{MessageType::kDataPackage, {}};
  m.payload.reserve(1 + package.fields.size());
  m.payload.push_back(package.recipe_id);
  m.payload.insert(m.payload.end(), package.fields.begin(), package.fields.end());
  return m;
}

Message EncodeTextMessage(const TextMessage& text) {
  if (text.message.size() > 255 || text.source.size() > 255) {
    throw ProtocolError("text message: message and source must be at most 255 bytes each");
  }
  Writer w;
  w.U8(static_cast<uint8_t>(text.message.size()));
  w.Bytes(text.message);
  w.U8(static_cast<uint8_t>(text.source.size()));
  w.Bytes(text.source);
  w.U8(text.level);
  return {MessageType::kTextMessage, std::move(w.out())};
}

Message EncodeAccepted(MessageType type, bool accepted) {
  if (type != MessageType::kRequestProtocolVersion && type != MessageType::kStart &&
      type != MessageType::kPause) {
    throw ProtocolError("an accepted/refused reply exists only for V, S and P, not " + ToString(type));
  }
  return {type, {static_cast<uint8_t>(accepted ? 1 : 0)}};
}

Message EncodeControllerVersion(const ControllerVersion& v) {
  Writer w;
  w.U32(v.major);
  w.U32(v.minor);
  w.U32(v.bugfix);
  w.U32(v.build);
  return {MessageType::kGetUrControlVersion, std::move(w.out())};
}

Message EncodeSetupReply(MessageType type, const SetupReply& reply) {
  if (type != MessageType::kSetupOutputs && type != MessageType::kSetupInputs) {
    throw ProtocolError("a setup reply is O or I, not " + ToString(type));
  }
  Writer w;
  w.U8(reply.recipe_id);
  w.Bytes(JoinNames(reply.types));
  return {type, std::move(w.out())};
}

// ---- decoders ------------------------------------------------------------------------------
uint16_t DecodeRequestProtocolVersion(const Message& m) {
  ExpectType(m, MessageType::kRequestProtocolVersion, "request");
  ExpectSize(m, 2, "protocol version request 'V'");
  Reader r(m.payload, "'V'");
  return r.U16();
}

void DecodeEmptyRequest(const Message& m, MessageType type) {
  ExpectType(m, type, "request");
  ExpectSize(m, 0, ToString(type) + " request");
}

SetupOutputsRequest DecodeSetupOutputs(const Message& m) {
  ExpectType(m, MessageType::kSetupOutputs, "request");
  Reader r(m.payload, "setup outputs request 'O'");
  SetupOutputsRequest req;
  req.frequency = r.F64();
  req.names = SplitNames(r.Rest(), "setup outputs request 'O'");
  if (req.names.empty()) throw ProtocolError("setup outputs request 'O': no field names");
  return req;
}

std::vector<std::string> DecodeSetupInputs(const Message& m) {
  ExpectType(m, MessageType::kSetupInputs, "request");
  Reader r(m.payload, "setup inputs request 'I'");
  auto names = SplitNames(r.Rest(), "setup inputs request 'I'");
  if (names.empty()) throw ProtocolError("setup inputs request 'I': no field names");
  return names;
}

bool DecodeAccepted(const Message& m, MessageType type) {
  ExpectType(m, type, "reply");
  ExpectSize(m, 1, ToString(type) + " reply");
  if (m.payload[0] > 1) {
    throw ProtocolError(ToString(type) + " reply: accepted byte must be 0 or 1, got " +
                        std::to_string(m.payload[0]));
  }
  return m.payload[0] == 1;
}

ControllerVersion DecodeControllerVersion(const Message& m) {
  ExpectType(m, MessageType::kGetUrControlVersion, "reply");
  ExpectSize(m, 16, "controller version reply 'v'");
  Reader r(m.payload, "'v'");
  ControllerVersion v;
  v.major = r.U32();
  v.minor = r.U32();
  v.bugfix = r.U32();
  v.build = r.U32();
  return v;
}

SetupReply DecodeSetupReply(const Message& m, MessageType type) {
  if (type != MessageType::kSetupOutputs && type != MessageType::kSetupInputs) {
    throw ProtocolError("a setup reply is O or I, not " + ToString(type));
  }
  ExpectType(m, type, "reply");
  const std::string what = ToString(type) + " reply";
  Reader r(m.payload, what);
  SetupReply reply;
  reply.recipe_id = r.U8();
  reply.types = SplitNames(r.Rest(), what);
  if (reply.types.empty()) throw ProtocolError(what + ": no field types");
  return reply;
}

DataPackage DecodeDataPackage(const Message& m) {
  ExpectType(m, MessageType::kDataPackage, "message");
  if (m.payload.empty()) throw ProtocolError("data package 'U': empty payload (no recipe id)");
  DataPackage p;
  p.recipe_id = m.payload[0];
  p.fields.assign(m.payload.begin() + 1, m.payload.end());
  return p;
}

TextMessage DecodeTextMessage(const Message& m) {
  ExpectType(m, MessageType::kTextMessage, "message");
  Reader r(m.payload, "text message 'M'");
  TextMessage t;
  const uint8_t msg_len = r.U8();
  t.message = r.Text(msg_len);
  const uint8_t src_len = r.U8();
  t.source = r.Text(src_len);
  t.level = r.U8();
  r.ExpectEnd();
  return t;
}

// ---- recipes -------------------------------------------------------------------------------
Recipe::Recipe(uint8_t id, std::vector<std::string> names, std::vector<FieldType> types)
    : id_(id), names_(std::move(names)), types_(std::move(types)) {
  if (names_.size() != types_.size()) {
    throw ProtocolError("recipe " + std::to_string(id_) + ": " + std::to_string(names_.size()) +
                        " names but " + std::to_string(types_.size()) + " types");
  }
  std::set<std::string_view> seen;
  for (const auto& n : names_) {
    if (!seen.insert(n).second) {
      throw ProtocolError("recipe " + std::to_string(id_) + ": field '" + n + "' appears twice");
    }
  }
  for (FieldType t : types_) payload_size_ += WireSize(t);
}

Recipe Recipe::FromSetupReply(const std::vector<std::string>& names, const SetupReply& reply,
                              MessageType kind) {
  const std::string what = ToString(kind) + " reply";
  if (reply.types.size() != names.size()) {
    throw ProtocolError(what + ": " + std::to_string(reply.types.size()) + " types for " +
                        std::to_string(names.size()) + " requested fields");
  }
  std::vector<std::string> not_found, in_use;
  std::vector<FieldType> types;
  for (std::size_t i = 0; i < names.size(); ++i) {
    const std::string& t = reply.types[i];
    if (t == "NOT_FOUND") {
      not_found.push_back(names[i]);
    } else if (t == "IN_USE") {
      in_use.push_back(names[i]);
    } else if (auto ft = ParseFieldType(t)) {
      types.push_back(*ft);
    } else {
      throw ProtocolError(what + ": field '" + names[i] + "' has unknown type '" + Printable(t) +
                          "'");
    }
  }
  if (!not_found.empty() || !in_use.empty()) {
    std::string msg = what + ": controller refused the recipe:";
    if (!not_found.empty()) msg += " NOT_FOUND (unknown field): " + JoinNames(not_found) + ";";
    if (!in_use.empty()) msg += " IN_USE (held by another client): " + JoinNames(in_use) + ";";
    msg.pop_back();
    throw RecipeError(msg, std::move(not_found), std::move(in_use));
  }
  if (reply.recipe_id == 0) {
    throw ProtocolError(what + ": recipe id 0 with valid types (0 marks a refused recipe)");
  }
  return Recipe(reply.recipe_id, names, std::move(types));
}

int Recipe::IndexOf(std::string_view name) const {
  for (std::size_t i = 0; i < names_.size(); ++i) {
    if (names_[i] == name) return static_cast<int>(i);
  }
  return -1;
}

DataPackage Recipe::Pack(const std::vector<FieldValue>& values) const {
  if (values.size() != names_.size()) {
    throw ProtocolError("recipe " + std::to_string(id_) + ": " + std::to_string(values.size()) +
                        " values for " + std::to_string(names_.size()) + " fields");
  }
  Writer w;
  for (std::size_t i = 0; i < values.size(); ++i) {
    if (TypeOf(values[i]) != types_[i]) {
      throw ProtocolError("recipe " + std::to_string(id_) + ": field '" + names_[i] + "' is " +
                          std::string(ToString(types_[i])) + ", value given is " +
                          std::string(ToString(TypeOf(values[i]))));
    }
    std::visit(
        [&w](const auto& v) {
          using V = std::decay_t<decltype(v)>;
          if constexpr (std::is_same_v<V, bool>) w.U8(v ? 1 : 0);
          else if constexpr (std::is_same_v<V, uint8_t>) w.U8(v);
          else if constexpr (std::is_same_v<V, uint32_t>) w.U32(v);
          else if constexpr (std::is_same_v<V, uint64_t>) w.U64(v);
          else if constexpr (std::is_same_v<V, int32_t>) w.I32(v);
          else if constexpr (std::is_same_v<V, double>) w.F64(v);
          else if constexpr (std::is_same_v<V, Vector3d> || std::is_same_v<V, Vector6d>) {
            for (double x : v) w.F64(x);
          } else if constexpr (std::is_same_v<V, Vector6Int32>) {
            for (int32_t x : v) w.I32(x);
          } else {
            for (uint32_t x : v) w.U32(x);
          }
        },
        values[i]);
  }
  return {id_, std::move(w.out())};
}

std::vector<FieldValue> Recipe::Unpack(const DataPackage& package) const {
  if (package.recipe_id != id_) {
    throw ProtocolError("data package 'U' for recipe " + std::to_string(package.recipe_id) +
                        ", expected recipe " + std::to_string(id_));
  }
  if (package.fields.size() != payload_size_) {
    throw ProtocolError("data package 'U' for recipe " + std::to_string(id_) + " has " +
                        std::to_string(package.fields.size()) + " field bytes, the recipe (" +
                        std::to_string(names_.size()) + " fields) needs " +
                        std::to_string(payload_size_));
  }
  Reader r(package.fields, "data package 'U' recipe " + std::to_string(id_));
  std::vector<FieldValue> out;
  out.reserve(types_.size());
  for (std::size_t i = 0; i < types_.size(); ++i) {
    switch (types_[i]) {
      case FieldType::kBool: {
        const uint8_t b = r.U8();
        if (b > 1) {
          throw ProtocolError("data package 'U' recipe " + std::to_string(id_) + ": BOOL field '" +
                              names_[i] + "' has byte " + std::to_string(b));
        }
        out.emplace_back(b == 1);
        break;
      }
      case FieldType::kUint8: out.emplace_back(r.U8()); break;
      case FieldType::kUint32: out.emplace_back(r.U32()); break;
      case FieldType::kUint64: out.emplace_back(r.U64()); break;
      case FieldType::kInt32: out.emplace_back(r.I32()); break;
      case FieldType::kDouble: out.emplace_back(r.F64()); break;
      case FieldType::kVector3d: {
        Vector3d v;
        for (double& x : v) x = r.F64();
        out.emplace_back(v);
        break;
      }
      case FieldType::kVector6d: {
        Vector6d v;
        for (double& x : v) x = r.F64();
        out.emplace_back(v);
        break;
      }
      case FieldType::kVector6Int32: {
        Vector6Int32 v;
        for (int32_t& x : v) x = r.I32();
        out.emplace_back(v);
        break;
      }
      case FieldType::kVector6Uint32: {
        Vector6Uint32 v;
        for (uint32_t& x : v) x = r.U32();
        out.emplace_back(v);
        break;
      }
    }
  }
  r.ExpectEnd();
  return out;
}

}  // namespace pb::rtde

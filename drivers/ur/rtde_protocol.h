// The RTDE protocol (Universal Robots Real-Time Data Exchange, TCP 30004), version 2, as a
// pure codec: no sockets. Used by the RTDE client (drivers/ur/rtde_client.h) and by the
// emulated controller (drivers/emulators/ur_emulator.h), so both sides share one definition.
//
// Wire format: every message is uint16 size (the whole message, including the 3 header
// bytes), uint8 type, payload; all numbers big-endian. Types: V request protocol version,
// v controller version, M text message, U data package, O setup outputs, I setup inputs,
// S start, P pause. A data package is uint8 recipe id + the recipe's fields packed in
// recipe order. Sources: DRIVER_FACTS.md section 1 (UR's RTDE guide, the official Python
// client, URCL).
//
// Every malformed input throws pb::rtde::ProtocolError with a message that says which message
// and what was wrong with it (size, type, recipe id, field); nothing here reads out of bounds.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

namespace pb::rtde {

class ProtocolError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

inline constexpr uint16_t kProtocolVersion = 2;
inline constexpr std::size_t kHeaderSize = 3;
// The largest message a splitter accepts by default. Real v2 messages are far smaller (the
// longest is a setup request naming every register, ~2.5 kB); a bigger size field means the
// stream is corrupt or not RTDE.
inline constexpr std::size_t kDefaultMaxMessageSize = 4096;
// The largest message the 16-bit size field can describe.
inline constexpr std::size_t kMaxEncodableMessageSize = 65535;

enum class MessageType : uint8_t {
  kRequestProtocolVersion = 'V',
  kGetUrControlVersion = 'v',
  kTextMessage = 'M',
  kDataPackage = 'U',
  kSetupOutputs = 'O',
  kSetupInputs = 'I',
  kStart = 'S',
  kPause = 'P',
};
bool IsKnownMessageType(uint8_t byte);
// e.g. "'U' (data package)"; unknown bytes as "0x58".
std::string ToString(MessageType type);

struct Message {
  MessageType type = MessageType::kTextMessage;
  std::vector<uint8_t> payload;
};

// Header + payload. Throws ProtocolError if the payload does not fit the 16-bit size.
std::vector<uint8_t> Encode(const Message& message);

// Cuts a byte stream into messages. Feed() takes chunks of any size (a message may arrive in
// pieces or several at once); Next() returns the next complete message. A header with a size
// below 3, a size above max_message_size or an unknown type throws ProtocolError (with the
// offset in the stream); the stream cannot be resynchronised after that, so the splitter
// stays failed and throws the same error again.
class MessageSplitter {
 public:
  explicit MessageSplitter(std::size_t max_message_size = kDefaultMaxMessageSize);
  void Feed(const uint8_t* data, std::size_t size);
  std::optional<Message> Next();
  std::size_t buffered() const { return buffer_.size() - read_pos_; }
  uint64_t consumed() const { return consumed_; }  // bytes of complete messages so far

 private:
  std::size_t max_message_size_;
  std::vector<uint8_t> buffer_;
  std::size_t read_pos_ = 0;
  uint64_t consumed_ = 0;
  std::string error_;
};

// ---- recipe field types ---------------------------------------------------------------------
enum class FieldType : uint8_t {
  kBool,
  kUint8,
  kUint32,
  kUint64,
  kInt32,
  kDouble,
  kVector3d,
  kVector6d,
  kVector6Int32,
  kVector6Uint32,
};
// The wire names: BOOL, UINT8, UINT32, UINT64, INT32, DOUBLE, VECTOR3D, VECTOR6D,
// VECTOR6INT32, VECTOR6UINT32.
std::string_view ToString(FieldType type);
std::optional<FieldType> ParseFieldType(std::string_view name);
std::size_t WireSize(FieldType type);  // bytes

using Vector3d = std::array<double, 3>;
using Vector6d = std::array<double, 6>;
using Vector6Int32 = std::array<int32_t, 6>;
using Vector6Uint32 = std::array<uint32_t, 6>;
// One field value; the variant index equals the FieldType value.
using FieldValue = std::variant<bool, uint8_t, uint32_t, uint64_t, int32_t, double, Vector3d,
                                Vector6d, Vector6Int32, Vector6Uint32>;
FieldType TypeOf(const FieldValue& value);

// The controller's field tables (names and types of DRIVER_FACTS.md section 1). Outputs may
// also name input registers and the speed slider (the controller reports their values).
// nullopt for a name the controller does not know (it answers NOT_FOUND).
std::optional<FieldType> OutputFieldType(std::string_view name);
std::optional<FieldType> InputFieldType(std::string_view name);

// ---- payloads -------------------------------------------------------------------------------
struct ControllerVersion {
  uint32_t major = 0, minor = 0, bugfix = 0, build = 0;
};
std::string ToString(const ControllerVersion& v);  // "3.15.7.106"

struct SetupOutputsRequest {
  double frequency = 125.0;  // Hz
  std::vector<std::string> names;
};
// Reply to O or I: the recipe id and one type name per requested field, in order, where
// NOT_FOUND marks an unknown name and IN_USE an input another client holds.
struct SetupReply {
  uint8_t recipe_id = 0;
  std::vector<std::string> types;
};
enum class TextLevel : uint8_t { kException = 0, kError = 1, kWarning = 2, kInfo = 3 };
struct TextMessage {
  std::string message;
  std::string source;
  uint8_t level = static_cast<uint8_t>(TextLevel::kInfo);  // TextLevel; other values kept
};
struct DataPackage {
  uint8_t recipe_id = 0;
  std::vector<uint8_t> fields;  // packed, big-endian
};

// Client -> controller.
Message EncodeRequestProtocolVersion(uint16_t version = kProtocolVersion);
Message EncodeGetControllerVersion();
Message EncodeSetupOutputs(const SetupOutputsRequest& request);
Message EncodeSetupInputs(const std::vector<std::string>& names);
Message EncodeStart();
Message EncodePause();
// Both directions.
Message EncodeDataPackage(const DataPackage& package);
Message EncodeTextMessage(const TextMessage& text);
// Controller -> client. `type` is V, S or P for EncodeAccepted, O or I for EncodeSetupReply.
Message EncodeAccepted(MessageType type, bool accepted);
Message EncodeControllerVersion(const ControllerVersion& version);
Message EncodeSetupReply(MessageType type, const SetupReply& reply);

// Decoders: each checks the message type and the exact payload size and throws ProtocolError
// naming the message otherwise.
uint16_t DecodeRequestProtocolVersion(const Message& m);       // V request: uint16
void DecodeEmptyRequest(const Message& m, MessageType type);   // v, S, P requests: no payload
SetupOutputsRequest DecodeSetupOutputs(const Message& m);      // O request
std::vector<std::string> DecodeSetupInputs(const Message& m);  // I request
bool DecodeAccepted(const Message& m, MessageType type);       // V, S, P replies: one byte 0/1
ControllerVersion DecodeControllerVersion(const Message& m);   // v reply: 4 x uint32
SetupReply DecodeSetupReply(const Message& m, MessageType type);  // O, I replies
DataPackage DecodeDataPackage(const Message& m);               // U: recipe id + >= 0 bytes
TextMessage DecodeTextMessage(const Message& m);               // M, protocol v2 layout

// Comma-separated list as RTDE writes it ("a,b,c"); empty items are an error.
std::vector<std::string> SplitNames(std::string_view text, std::string_view what);
std::string JoinNames(const std::vector<std::string>& names);

// ---- recipes --------------------------------------------------------------------------------
// A setup reply that refused fields: which names were NOT_FOUND and which IN_USE.
class RecipeError : public ProtocolError {
 public:
  RecipeError(const std::string& what, std::vector<std::string> not_found,
              std::vector<std::string> in_use)
      : ProtocolError(what), not_found_(std::move(not_found)), in_use_(std::move(in_use)) {}
  const std::vector<std::string>& not_found() const { return not_found_; }
  const std::vector<std::string>& in_use() const { return in_use_; }

 private:
  std::vector<std::string> not_found_, in_use_;
};

// A recipe: an id and its named, typed fields. Packs and unpacks data packages.
class Recipe {
 public:
  Recipe() = default;
  // Throws ProtocolError if names and types differ in length or a name repeats.
  Recipe(uint8_t id, std::vector<std::string> names, std::vector<FieldType> types);

  // The recipe a controller granted for `names`. Throws RecipeError listing every NOT_FOUND
  // and IN_USE name, ProtocolError for a type count that differs from the names or an
  // unknown type name. `kind` is O or I (for the messages).
  static Recipe FromSetupReply(const std::vector<std::string>& names, const SetupReply& reply,
                               MessageType kind);

  uint8_t id() const { return id_; }
  const std::vector<std::string>& names() const { return names_; }
  const std::vector<FieldType>& types() const { return types_; }
  std::size_t size() const { return names_.size(); }
  std::size_t payload_size() const { return payload_size_; }  // bytes after the recipe id
  int IndexOf(std::string_view name) const;  // -1 when absent

  // Packs one value per field; throws ProtocolError naming the field on a count or type
  // mismatch.
  DataPackage Pack(const std::vector<FieldValue>& values) const;
  // Unpacks a package of this recipe; throws ProtocolError on another recipe id or a size
  // that is not payload_size().
  std::vector<FieldValue> Unpack(const DataPackage& package) const;

 private:
  uint8_t id_ = 0;
  std::vector<std::string> names_;
  std::vector<FieldType> types_;
  std::size_t payload_size_ = 0;
};

}  // namespace pb::rtde

#include "drivers/ur/rtde_protocol.h"

#include <gtest/gtest.h>

#include <random>

namespace pb::rtde {
namespace {

// Substring check with the message in the failure output.
#define EXPECT_THROW_WITH(stmt, type, text)                                            \
  do {                                                                                 \
    try {                                                                              \
      stmt;                                                                            \
      ADD_FAILURE() << "no exception from " #stmt;                                     \
    } catch (const type& e) {                                                          \
      EXPECT_NE(std::string(e.what()).find(text), std::string::npos) << e.what();      \
    }                                                                                  \
  } while (false)

std::vector<uint8_t> Bytes(std::initializer_list<int> b) {
  std::vector<uint8_t> v;
  for (int x : b) v.push_back(static_cast<uint8_t>(x));
  return v;
}

Message Roundtrip(const Message& m) {
  MessageSplitter s;
  const auto bytes = Encode(m);
  s.Feed(bytes.data(), bytes.size());
  auto out = s.Next();
  EXPECT_TRUE(out.has_value());
  EXPECT_FALSE(s.Next().has_value());
  return *out;
}

TEST(RtdeFraming, HeaderIsBigEndianSizeIncludingHeaderThenType) {
  const auto bytes = Encode(EncodeRequestProtocolVersion(2));
  EXPECT_EQ(bytes, Bytes({0x00, 0x05, 'V', 0x00, 0x02}));
  const auto start = Encode(EncodeStart());
  EXPECT_EQ(start, Bytes({0x00, 0x03, 'S'}));
}

TEST(RtdeFraming, SplitterTakesArbitraryChunks) {
  std::vector<uint8_t> stream;
  std::vector<Message> sent = {EncodeRequestProtocolVersion(2), EncodeGetControllerVersion(),
                               EncodeSetupOutputs({125.0, {"timestamp", "actual_q"}}),
                               EncodeSetupInputs({"input_int_register_24"}), EncodeStart(),
                               EncodeDataPackage({3, Bytes({1, 2, 3, 4})}), EncodePause()};
  for (const auto& m : sent) {
    const auto b = Encode(m);
    stream.insert(stream.end(), b.begin(), b.end());
  }
  // Feed one byte, then growing chunks; collect everything.
  for (std::size_t chunk : {1u, 2u, 3u, 7u, 1000u}) {
    MessageSplitter s;
    std::vector<Message> got;
    for (std::size_t i = 0; i < stream.size(); i += chunk) {
      s.Feed(stream.data() + i, std::min(chunk, stream.size() - i));
      while (auto m = s.Next()) got.push_back(*m);
    }
    ASSERT_EQ(got.size(), sent.size()) << "chunk " << chunk;
    for (std::size_t k = 0; k < sent.size(); ++k) {
      EXPECT_EQ(got[k].type, sent[k].type);
      EXPECT_EQ(got[k].payload, sent[k].payload);
    }
    EXPECT_EQ(s.buffered(), 0u);
    EXPECT_EQ(s.consumed(), stream.size());
  }
}

TEST(RtdeFraming, PartialMessageWaitsForTheRest) {
  MessageSplitter s;
  const auto b = Encode(EncodeControllerVersion({3, 15, 7, 106}));
  s.Feed(b.data(), b.size() - 1);
  EXPECT_FALSE(s.Next().has_value());
  s.Feed(b.data() + b.size() - 1, 1);
  EXPECT_TRUE(s.Next().has_value());
}

TEST(RtdeFraming, SizeBelowHeaderIsAnError) {
  MessageSplitter s;
  const auto b = Bytes({0x00, 0x02, 'U'});
  s.Feed(b.data(), b.size());
  EXPECT_THROW_WITH(s.Next(), ProtocolError, "below the 3 header bytes");
  // The splitter stays failed.
  EXPECT_THROW_WITH(s.Next(), ProtocolError, "below the 3 header bytes");
}

TEST(RtdeFraming, OversizedMessageIsAnError) {
  MessageSplitter s(256);
  const auto b = Bytes({0x01, 0x01, 'U', 1});  // 257 bytes announced
  s.Feed(b.data(), b.size());
  EXPECT_THROW_WITH(s.Next(), ProtocolError, "exceeds the limit of 256");
  MessageSplitter big;
  const auto c = Bytes({0xff, 0xff, 'U'});
  big.Feed(c.data(), c.size());
  EXPECT_THROW_WITH(big.Next(), ProtocolError, "65535 exceeds the limit of 4096");
}

TEST(RtdeFraming, UnknownTypeIsAnError) {
  MessageSplitter s;
  const auto ok = Encode(EncodeStart());
  s.Feed(ok.data(), ok.size());
  const auto b = Bytes({0x00, 0x03, 'X'});
  s.Feed(b.data(), b.size());
  EXPECT_TRUE(s.Next().has_value());
  EXPECT_THROW_WITH(s.Next(), ProtocolError, "at byte 3");
}

TEST(RtdeFraming, EncodeRefusesPayloadsBeyondTheSizeField) {
  Message m{MessageType::kDataPackage, std::vector<uint8_t>(65533, 0)};
  EXPECT_THROW_WITH(Encode(m), ProtocolError, "16-bit size field");
}

TEST(RtdeMessages, RequestProtocolVersion) {
  const auto m = Roundtrip(EncodeRequestProtocolVersion(2));
  EXPECT_EQ(DecodeRequestProtocolVersion(m), 2);
  EXPECT_THROW_WITH(DecodeRequestProtocolVersion({MessageType::kRequestProtocolVersion, Bytes({2})}),
                    ProtocolError, "exactly 2 bytes");
  EXPECT_TRUE(DecodeAccepted(Roundtrip(EncodeAccepted(MessageType::kRequestProtocolVersion, true)),
                             MessageType::kRequestProtocolVersion));
  EXPECT_FALSE(DecodeAccepted(EncodeAccepted(MessageType::kRequestProtocolVersion, false),
                              MessageType::kRequestProtocolVersion));
  EXPECT_THROW_WITH(DecodeAccepted({MessageType::kRequestProtocolVersion, Bytes({1, 0})},
                                   MessageType::kRequestProtocolVersion),
                    ProtocolError, "exactly 1 bytes");
  EXPECT_THROW_WITH(DecodeAccepted({MessageType::kRequestProtocolVersion, Bytes({7})},
                                   MessageType::kRequestProtocolVersion),
                    ProtocolError, "must be 0 or 1");
}

TEST(RtdeMessages, ControllerVersion) {
  DecodeEmptyRequest(Roundtrip(EncodeGetControllerVersion()), MessageType::kGetUrControlVersion);
  const auto v = DecodeControllerVersion(Roundtrip(EncodeControllerVersion({3, 15, 7, 106})));
  EXPECT_EQ(v.major, 3u);
  EXPECT_EQ(v.minor, 15u);
  EXPECT_EQ(v.bugfix, 7u);
  EXPECT_EQ(v.build, 106u);
  EXPECT_EQ(ToString(v), "3.15.7.106");
  EXPECT_THROW_WITH(DecodeControllerVersion({MessageType::kGetUrControlVersion, Bytes({0, 0, 0, 3})}),
                    ProtocolError, "exactly 16 bytes");
  EXPECT_THROW_WITH(DecodeEmptyRequest({MessageType::kGetUrControlVersion, Bytes({1})},
                                       MessageType::kGetUrControlVersion),
                    ProtocolError, "exactly 0 bytes");
}

TEST(RtdeMessages, SetupOutputsRequestAndReply) {
  const auto req = DecodeSetupOutputs(Roundtrip(EncodeSetupOutputs({125.0, {"timestamp", "actual_q"}})));
  EXPECT_EQ(req.frequency, 125.0);
  EXPECT_EQ(req.names, (std::vector<std::string>{"timestamp", "actual_q"}));
  const auto reply = DecodeSetupReply(
      Roundtrip(EncodeSetupReply(MessageType::kSetupOutputs, {1, {"DOUBLE", "VECTOR6D"}})),
      MessageType::kSetupOutputs);
  EXPECT_EQ(reply.recipe_id, 1);
  EXPECT_EQ(reply.types, (std::vector<std::string>{"DOUBLE", "VECTOR6D"}));
  // The frequency alone, no names.
  EXPECT_THROW_WITH(DecodeSetupOutputs(EncodeSetupOutputs({125.0, {}})), ProtocolError, "no field names");
  EXPECT_THROW_WITH(DecodeSetupOutputs({MessageType::kSetupOutputs, Bytes({0x40, 0x5f})}), ProtocolError,
                    "truncated");
  Message empty_item = EncodeSetupOutputs({125.0, {"a"}});
  empty_item.payload.push_back(',');
  EXPECT_THROW_WITH(DecodeSetupOutputs(empty_item), ProtocolError, "empty item");
  // Wrong type for the decoder.
  EXPECT_THROW_WITH(DecodeSetupReply(EncodeSetupReply(MessageType::kSetupInputs, {1, {"INT32"}}),
                                     MessageType::kSetupOutputs),
                    ProtocolError, "expected reply 'O'");
}

TEST(RtdeMessages, SetupInputsRequestAndReply) {
  const auto names = DecodeSetupInputs(Roundtrip(EncodeSetupInputs({"input_int_register_24", "speed_slider_mask"})));
  EXPECT_EQ(names.size(), 2u);
  const auto reply = DecodeSetupReply(Roundtrip(EncodeSetupReply(MessageType::kSetupInputs, {2, {"INT32", "IN_USE"}})),
                                      MessageType::kSetupInputs);
  EXPECT_EQ(reply.recipe_id, 2);
  EXPECT_EQ(reply.types[1], "IN_USE");
  EXPECT_THROW_WITH(DecodeSetupReply({MessageType::kSetupInputs, {}}, MessageType::kSetupInputs), ProtocolError,
                    "truncated");
  EXPECT_THROW_WITH(DecodeSetupReply({MessageType::kSetupInputs, Bytes({1})}, MessageType::kSetupInputs),
                    ProtocolError, "no field types");
}

TEST(RtdeMessages, StartAndPause) {
  DecodeEmptyRequest(Roundtrip(EncodeStart()), MessageType::kStart);
  DecodeEmptyRequest(Roundtrip(EncodePause()), MessageType::kPause);
  EXPECT_TRUE(DecodeAccepted(Roundtrip(EncodeAccepted(MessageType::kStart, true)), MessageType::kStart));
  EXPECT_TRUE(DecodeAccepted(Roundtrip(EncodeAccepted(MessageType::kPause, true)), MessageType::kPause));
  EXPECT_THROW_WITH(DecodeAccepted(EncodeAccepted(MessageType::kStart, true), MessageType::kPause),
                    ProtocolError, "expected reply 'P'");
  EXPECT_THROW_WITH(EncodeAccepted(MessageType::kDataPackage, true), ProtocolError, "only for V, S and P");
}

TEST(RtdeMessages, TextMessageV2) {
  const TextMessage t{"Protective stop", "safety", 1};
  const auto back = DecodeTextMessage(Roundtrip(EncodeTextMessage(t)));
  EXPECT_EQ(back.message, t.message);
  EXPECT_EQ(back.source, t.source);
  EXPECT_EQ(back.level, 1);
  auto m = EncodeTextMessage(t);
  m.payload.pop_back();
  EXPECT_THROW_WITH(DecodeTextMessage(m), ProtocolError, "truncated");
  m = EncodeTextMessage(t);
  m.payload.push_back(0);
  EXPECT_THROW_WITH(DecodeTextMessage(m), ProtocolError, "unexpected bytes");
  EXPECT_THROW_WITH(EncodeTextMessage({std::string(300, 'x'), "", 0}), ProtocolError, "255 bytes");
}

TEST(RtdeMessages, DataPackage) {
  const auto p = DecodeDataPackage(Roundtrip(EncodeDataPackage({7, Bytes({9, 8})})));
  EXPECT_EQ(p.recipe_id, 7);
  EXPECT_EQ(p.fields, Bytes({9, 8}));
  EXPECT_THROW_WITH(DecodeDataPackage({MessageType::kDataPackage, {}}), ProtocolError, "no recipe id");
}

TEST(RtdeFieldTypes, NamesSizesAndTables) {
  const std::vector<std::pair<std::string, std::size_t>> expected = {
      {"BOOL", 1},  {"UINT8", 1},    {"UINT32", 4},   {"UINT64", 8},        {"INT32", 4},
      {"DOUBLE", 8}, {"VECTOR3D", 24}, {"VECTOR6D", 48}, {"VECTOR6INT32", 24}, {"VECTOR6UINT32", 24}};
  for (const auto& [name, size] : expected) {
    const auto t = ParseFieldType(name);
    ASSERT_TRUE(t.has_value()) << name;
    EXPECT_EQ(ToString(*t), name);
    EXPECT_EQ(WireSize(*t), size) << name;
  }
  EXPECT_FALSE(ParseFieldType("FLOAT").has_value());
  EXPECT_EQ(OutputFieldType("actual_q"), FieldType::kVector6d);
  EXPECT_EQ(OutputFieldType("runtime_state"), FieldType::kUint32);
  EXPECT_EQ(OutputFieldType("robot_mode"), FieldType::kInt32);
  EXPECT_EQ(OutputFieldType("output_int_register_47"), FieldType::kInt32);
  EXPECT_EQ(OutputFieldType("input_double_register_24"), FieldType::kDouble);
  EXPECT_FALSE(OutputFieldType("output_int_register_48").has_value());
  EXPECT_FALSE(OutputFieldType("actual_q ").has_value());
  EXPECT_EQ(InputFieldType("speed_slider_mask"), FieldType::kUint32);
  EXPECT_FALSE(InputFieldType("actual_q").has_value());
}

TEST(RtdeRecipe, PacksAndUnpacksEveryType) {
  const Recipe r(5,
                 {"b", "u8", "u32", "u64", "i32", "d", "v3", "v6", "v6i", "v6u"},
                 {FieldType::kBool, FieldType::kUint8, FieldType::kUint32, FieldType::kUint64,
                  FieldType::kInt32, FieldType::kDouble, FieldType::kVector3d, FieldType::kVector6d,
                  FieldType::kVector6Int32, FieldType::kVector6Uint32});
  EXPECT_EQ(r.payload_size(), 1u + 1 + 4 + 8 + 4 + 8 + 24 + 48 + 24 + 24);
  const std::vector<FieldValue> values = {
      true, uint8_t{200}, uint32_t{0xdeadbeef}, uint64_t{0x0123456789abcdefULL}, int32_t{-5}, -1.25,
      Vector3d{1, 2, 3}, Vector6d{0.1, -0.2, 0.3, -0.4, 0.5, -0.6}, Vector6Int32{-1, 2, -3, 4, -5, 6},
      Vector6Uint32{1, 2, 3, 4, 5, 0xffffffffu}};
  const DataPackage p = r.Pack(values);
  EXPECT_EQ(p.recipe_id, 5);
  // Big-endian: the UINT32 field's bytes.
  EXPECT_EQ(p.fields[2], 0xde);
  EXPECT_EQ(p.fields[5], 0xef);
  const auto back = r.Unpack(p);
  ASSERT_EQ(back.size(), values.size());
  for (std::size_t i = 0; i < values.size(); ++i) EXPECT_EQ(back[i], values[i]) << r.names()[i];
  EXPECT_EQ(r.IndexOf("v6"), 7);
  EXPECT_EQ(r.IndexOf("nope"), -1);
}

TEST(RtdeRecipe, WrongValueTypesAndCountsAreErrors) {
  const Recipe r(1, {"timestamp", "robot_mode"}, {FieldType::kDouble, FieldType::kInt32});
  EXPECT_THROW_WITH(r.Pack({1.0, 7.0}), ProtocolError, "'robot_mode' is INT32, value given is DOUBLE");
  EXPECT_THROW_WITH(r.Pack({1.0}), ProtocolError, "1 values for 2 fields");
  EXPECT_THROW_WITH(Recipe(1, {"a", "a"}, {FieldType::kBool, FieldType::kBool}), ProtocolError, "appears twice");
  EXPECT_THROW_WITH(Recipe(1, {"a"}, {}), ProtocolError, "1 names but 0 types");
}

TEST(RtdeRecipe, RecipeIdAndSizeMismatchesAreErrors) {
  const Recipe r(2, {"timestamp"}, {FieldType::kDouble});
  auto p = r.Pack({3.0});
  p.recipe_id = 3;
  EXPECT_THROW_WITH(r.Unpack(p), ProtocolError, "for recipe 3, expected recipe 2");
  p.recipe_id = 2;
  p.fields.pop_back();
  EXPECT_THROW_WITH(r.Unpack(p), ProtocolError, "has 7 field bytes");
  p.fields.push_back(0);
  p.fields.push_back(0);
  EXPECT_THROW_WITH(r.Unpack(p), ProtocolError, "has 9 field bytes");
  const Recipe b(4, {"flag"}, {FieldType::kBool});
  EXPECT_THROW_WITH(b.Unpack({4, Bytes({2})}), ProtocolError, "BOOL field 'flag' has byte 2");
}

TEST(RtdeRecipe, SetupReplyWithNotFoundAndInUseNamesThem) {
  const std::vector<std::string> names = {"input_int_register_24", "bogus", "input_double_register_24"};
  try {
    Recipe::FromSetupReply(names, {0, {"IN_USE", "NOT_FOUND", "DOUBLE"}}, MessageType::kSetupInputs);
    ADD_FAILURE() << "no exception";
  } catch (const RecipeError& e) {
    EXPECT_EQ(e.not_found(), std::vector<std::string>{"bogus"});
    EXPECT_EQ(e.in_use(), std::vector<std::string>{"input_int_register_24"});
    EXPECT_NE(std::string(e.what()).find("NOT_FOUND (unknown field): bogus"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("IN_USE (held by another client): input_int_register_24"),
              std::string::npos);
  }
  EXPECT_THROW_WITH(Recipe::FromSetupReply({"a", "b"}, {1, {"DOUBLE"}}, MessageType::kSetupOutputs),
                    ProtocolError, "1 types for 2 requested fields");
  EXPECT_THROW_WITH(Recipe::FromSetupReply({"a"}, {1, {"FLOAT64"}}, MessageType::kSetupOutputs),
                    ProtocolError, "unknown type 'FLOAT64'");
  EXPECT_THROW_WITH(Recipe::FromSetupReply({"a"}, {0, {"DOUBLE"}}, MessageType::kSetupOutputs),
                    ProtocolError, "recipe id 0");
  const Recipe ok = Recipe::FromSetupReply({"a", "b"}, {9, {"DOUBLE", "UINT32"}}, MessageType::kSetupOutputs);
  EXPECT_EQ(ok.id(), 9);
  EXPECT_EQ(ok.types()[1], FieldType::kUint32);
}

// Random bytes through the splitter and every decoder: only ProtocolError may come out.
TEST(RtdeFuzz, RandomBytesGiveClearErrorsOnly) {
  std::mt19937_64 rng(20240611);
  std::uniform_int_distribution<int> byte(0, 255);
  const std::vector<MessageType> types = {
      MessageType::kRequestProtocolVersion, MessageType::kGetUrControlVersion, MessageType::kTextMessage,
      MessageType::kDataPackage, MessageType::kSetupOutputs, MessageType::kSetupInputs,
      MessageType::kStart, MessageType::kPause};
  const Recipe recipe(1, {"t", "q", "mode", "bits", "flag"},
                      {FieldType::kDouble, FieldType::kVector6d, FieldType::kInt32, FieldType::kUint32,
                       FieldType::kBool});
  int errors = 0, messages = 0;
  for (int iter = 0; iter < 3000; ++iter) {
    // Mostly valid headers with random payloads, sometimes pure noise.
    std::vector<uint8_t> stream;
    const int n = 1 + static_cast<int>(rng() % 6);
    for (int k = 0; k < n; ++k) {
      std::vector<uint8_t> payload(rng() % 80);
      for (auto& b : payload) b = static_cast<uint8_t>(byte(rng));
      if (rng() % 10 == 0) {
        stream.insert(stream.end(), payload.begin(), payload.end());
        continue;
      }
      const auto bytes = Encode({types[rng() % types.size()], payload});
      stream.insert(stream.end(), bytes.begin(), bytes.end());
    }
    MessageSplitter s(256);
    try {
      std::size_t pos = 0;
      while (pos < stream.size()) {
        const std::size_t chunk = 1 + rng() % 17;
        s.Feed(stream.data() + pos, std::min(chunk, stream.size() - pos));
        pos += chunk;
        while (auto m = s.Next()) {
          ++messages;
          // Every decoder on every message: the right one may succeed, the rest must throw
          // ProtocolError.
          auto attempt = [&](auto&& f) {
            try {
              f();
            } catch (const ProtocolError& e) {
              ++errors;
              EXPECT_GT(std::string(e.what()).size(), 10u);
            }
          };
          attempt([&] { DecodeRequestProtocolVersion(*m); });
          attempt([&] { DecodeEmptyRequest(*m, m->type); });
          attempt([&] { DecodeSetupOutputs(*m); });
          attempt([&] { DecodeSetupInputs(*m); });
          attempt([&] { DecodeAccepted(*m, m->type); });
          attempt([&] { DecodeControllerVersion(*m); });
          attempt([&] { DecodeSetupReply(*m, MessageType::kSetupOutputs); });
          attempt([&] { DecodeSetupReply(*m, MessageType::kSetupInputs); });
          attempt([&] { DecodeTextMessage(*m); });
          attempt([&] { recipe.Unpack(DecodeDataPackage(*m)); });
          attempt([&] {
            const auto reply = DecodeSetupReply(*m, m->type);
            Recipe::FromSetupReply({"x"}, reply, m->type);
          });
        }
      }
    } catch (const ProtocolError& e) {
      ++errors;
      EXPECT_NE(std::string(e.what()).find("RTDE stream corrupt"), std::string::npos) << e.what();
    }
  }
  EXPECT_GT(messages, 1000);
  EXPECT_GT(errors, 1000);
}

}  // namespace
}  // namespace pb::rtde

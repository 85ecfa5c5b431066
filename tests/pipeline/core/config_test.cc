// The one config reader: fields listed once, read with their type and limits, unknown keys,
// duplicates, second documents and unknown tags rejected with file, line and key; absent keys
// keep their values (overrides), scalar shorthands, cross-field checks, and the JSON writer.
#include <gtest/gtest.h>

#include "pipeline/core/check.h"
#include "pipeline/core/config.h"
#include "pipeline/core/file_io.h"

namespace pb {
namespace {

enum class Colour { kRed, kGreen };
constexpr std::array<std::pair<const char*, Colour>, 2> ConfigEnumNames(Colour) {
  return {{{"red", Colour::kRed}, {"green", Colour::kGreen}}};
}

struct Inner {
  double x = 1.5;
  std::optional<int> n;
  PB_CONFIG_STRUCT;
  template <class V>
  void Fields(V& v) {
    v("x", x, Between(0.0, 2.0));
    v("n", n, AtLeast(1));
  }
};

struct Entry {
  std::string file;
  int trials = 3;
  static constexpr const char* kScalarKey = "file";
  PB_CONFIG_STRUCT;
  template <class V>
  void Fields(V& v) {
    v("file", file);
    v("trials", trials, Between(1, 100));
  }
};

struct Outer {
  int count = 2;
  bool flag = false;
  std::string mode = "a";
  std::uint64_t seed = 7;
  Colour colour = Colour::kRed;
  Eigen::Vector3d v{0, 0, 0};
  Inner inner;
  std::vector<Entry> entries;
  double lo = 0.1, hi = 0.2;
  PB_CONFIG_STRUCT;
  template <class V>
  void Fields(V& v_) {
    v_("count", count, Between(0, 10));
    v_("flag", flag);
    v_("mode", mode, OneOf{{"a", "b"}});
    v_("seed", seed);
    v_("colour", colour);
    v_("v", v, Between(-1.0, 1.0));
    v_("inner", inner);
    v_("entries", entries, Count{1, 3});
    v_("lo", lo);
    v_("hi", hi);
  }
  void Validate(const ConfigCheck& c) const { c.Require(lo <= hi, "lo", "must not exceed hi"); }
};

Outer Read(const std::string& text, Outer o = {}) {
  const YAML::Node root = ParseYamlText(text, "t.yaml");
  ConfigReader("t.yaml").Read(root, "", o);
  return o;
}

std::string Error(const std::string& text) {
  try {
    Read(text);
  } catch (const InputError& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(Config, ReadsEveryFieldTypeAndKeepsAbsentOnes) {
  const Outer o = Read(
      "count: 4\nflag: true\nmode: b\nseed: 18446744073709551615\ncolour: green\nv: [0.5, -0.5, 1]\n"
      "inner: {n: 3}\nentries: [one.yaml, {file: two.yaml, trials: 9}]\n");
  EXPECT_EQ(o.count, 4);
  EXPECT_TRUE(o.flag);
  EXPECT_EQ(o.mode, "b");
  EXPECT_EQ(o.seed, 18446744073709551615ull);
  EXPECT_EQ(o.colour, Colour::kGreen);
  EXPECT_EQ(o.v, Eigen::Vector3d(0.5, -0.5, 1));
  EXPECT_DOUBLE_EQ(o.inner.x, 1.5);  // absent: the default
  EXPECT_EQ(*o.inner.n, 3);
  ASSERT_EQ(o.entries.size(), 2u);
  EXPECT_EQ(o.entries[0].file, "one.yaml");  // the scalar shorthand
  EXPECT_EQ(o.entries[0].trials, 3);
  EXPECT_EQ(o.entries[1].trials, 9);
}

TEST(Config, AReadOverridesOnlyTheKeysGiven) {
  Outer base = Read("count: 9\nentries: [a]\ninner: {x: 0.5}\n");
  const Outer o = Read("inner: {n: 2}\n", base);
  EXPECT_EQ(o.count, 9);
  EXPECT_DOUBLE_EQ(o.inner.x, 0.5);
  EXPECT_EQ(*o.inner.n, 2);
}

TEST(Config, ErrorsNameFileLineKeyAndProblem) {
  EXPECT_EQ(Error("count: 4\ncuont: 5\n"),
            "t.yaml:2: cuont: unknown key (allowed: colour, count, entries, flag, hi, inner, lo, mode, seed, v)");
  EXPECT_EQ(Error("count: 11\n"), "t.yaml:1: count: must be in [0, 10], got 11");
  EXPECT_EQ(Error("count: 1.5\n"), "t.yaml:1: count: expected an integer, got '1.5'");
  EXPECT_EQ(Error("flag: maybe\n"), "t.yaml:1: flag: expected true or false, got 'maybe'");
  EXPECT_EQ(Error("mode: c\n"), "t.yaml:1: mode: unknown value 'c' (valid: a, b)");
  EXPECT_EQ(Error("seed: -1\n"), "t.yaml:1: seed: expected a non-negative integer below 2^64, got '-1'");
  EXPECT_EQ(Error("seed: 18446744073709551616\n"),
            "t.yaml:1: seed: expected a non-negative integer below 2^64, got '18446744073709551616'");
  EXPECT_EQ(Error("colour: blue\n"), "t.yaml:1: colour: unknown value 'blue' (valid: red, green)");
  EXPECT_EQ(Error("v: [0, 0]\n"), "t.yaml:1: v: expected a list of 3 numbers");
  EXPECT_EQ(Error("v: [0, 0, 2]\n"), "t.yaml:1: v: every component must be in [-1, 1], got 2");
  EXPECT_EQ(Error("inner: {x: nan}\n"), "t.yaml:1: inner.x: must be finite, got 'nan'");
  EXPECT_EQ(Error("inner: {x: .inf}\n"), "t.yaml:1: inner.x: expected a number, got '.inf'");
  EXPECT_EQ(Error("inner: {n: 0}\n"), "t.yaml:1: inner.n: must be >= 1, got 0");
  EXPECT_EQ(Error("inner: 3\n"), "t.yaml:1: inner: expected a mapping");
  EXPECT_EQ(Error("entries: []\n"), "t.yaml:1: entries: expected 1 to 3 entries, got 0");
  EXPECT_EQ(Error("entries: [{trials: 0}]\n"), "t.yaml:1: entries[0].trials: must be in [1, 100], got 0");
  EXPECT_EQ(Error("lo: 0.5\n"), "t.yaml:1: lo: must not exceed hi");
}

TEST(Config, StrictYaml) {
  EXPECT_EQ(Error("count: 1\ncount: 2\n"), "t.yaml:2: duplicate key 'count'");
  EXPECT_EQ(Error("count: 1\n---\ncount: 2\n"), "t.yaml:2: a second YAML document ('---'): a config file holds one");
  EXPECT_EQ(Error("count: !weird 1\n"), "t.yaml:1: unknown YAML tag '!weird'");
  EXPECT_EQ(Error("? [a, b]\n: 1\n"), "t.yaml:1: a mapping key must be a plain name, not a list or mapping");
  EXPECT_NE(Error("count: [1\n").find("t.yaml:"), std::string::npos);
  EXPECT_NE(Error("count: [1\n").find("YAML syntax error"), std::string::npos);
}

// Issue 13: yaml-cpp ended a quoted string that is still open at the end of the file when a
// line break follows ('colour: "green' and a newline read as "green "), and an alias bomb made
// the reader visit 10^9 nodes.
TEST(Config, AnUnterminatedQuoteAtTheEndOfTheFileIsAnError) {
  EXPECT_EQ(Error("count: 2\ncolour: \"green\n"),
            "t.yaml:2: YAML syntax error: a quoted string is not closed before the end of the file");
  EXPECT_EQ(Error("count: 2\ncolour: 'green\n\n"),
            "t.yaml:2: YAML syntax error: a quoted string is not closed before the end of the file");
  EXPECT_EQ(Error("colour: \"green\"\ncount: 2\n"), "(no error)");
  EXPECT_EQ(Error("colour: \"green\"  # it's\n"), "(no error)");
}

// Issue 13, found by the libFuzzer campaign (fuzz.scenario, cell, suite, perception_suite and
// camera_info; kept as tests/data/fuzz/<target>/refuse_stray_flow_token.yaml): yaml-cpp 0.7's
// LoadAll never returned on a ',' at the start of a line after a block collection and grew past
// 2 GB; now a syntax error at that place.
TEST(Config, AStrayFlowTokenAfterABlockIsASyntaxErrorNotAHang) {
  EXPECT_EQ(Error(" count: 1\n,"), "t.yaml:2: YAML syntax error: unexpected ',' where a value or key was expected");
  EXPECT_EQ(Error(" [1]\n,\n"), "t.yaml:2: YAML syntax error: unexpected ',' where a value or key was expected");
  EXPECT_EQ(Error(","), "t.yaml:1: YAML syntax error: unexpected ',' where a value or key was expected");
  EXPECT_EQ(Error("count: 1\n---\n,\n"), "t.yaml:2: a second YAML document ('---'): a config file holds one");
  EXPECT_EQ(Error("count: 2\ncolour: \"green\"\n,"), "t.yaml:3: YAML syntax error: end of map not found");
  EXPECT_EQ(Error("count: 1\n...\n"), "(no error)");
}

TEST(Config, AnAliasBombIsRefusedInsteadOfExpanded) {
  std::string bomb = "a0: &a0 [x, x, x, x, x, x, x, x, x, x]\n";
  for (int i = 1; i <= 9; ++i) {
    bomb += "a" + std::to_string(i) + ": &a" + std::to_string(i) + " [";
    for (int k = 0; k < 10; ++k) bomb += std::string(k ? ", " : "") + "*a" + std::to_string(i - 1);
    bomb += "]\n";
  }
  EXPECT_NE(Error(bomb).find("YAML nodes (with aliases expanded): not a config file"), std::string::npos) << Error(bomb);
}

TEST(Config, WritesTheEffectiveValuesAsJson) {
  const Outer o = Read("colour: green\nentries: [x]\ninner: {n: 2}\n");
  const nlohmann::json j = ConfigToJson(o);
  EXPECT_EQ(j.at("colour"), "green");
  EXPECT_EQ(j.at("inner").at("n"), 2);
  EXPECT_EQ(j.at("entries").at(0).at("file"), "x");
  EXPECT_EQ(j.at("v").size(), 3u);
  KeyLister keys;
  Outer copy;
  copy.Fields(keys);
  EXPECT_NE(std::find(keys.keys.begin(), keys.keys.end(), "inner.n"), keys.keys.end());
  EXPECT_NE(std::find(keys.keys.begin(), keys.keys.end(), "entries[].trials"), keys.keys.end());
}

TEST(FileIo, InputsAreRegularFilesWithinALimit) {
  EXPECT_THROW(ReadInputFile("/dev/zero", "scenario file"), InputError);
  EXPECT_THROW(ReadInputFile("/tmp", "scenario file"), InputError);
  EXPECT_THROW(ReadInputFile("/no/such/file.yaml", "scenario file"), InputError);
  try {
    ReadInputFile("/dev/zero", "scenario file");
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()), "/dev/zero: scenario file: is a character device, expected a regular file");
  }
  EXPECT_EQ(FirstInvalidUtf8Line("a\nb\xff\n"), 2);
  EXPECT_EQ(FirstInvalidUtf8Line("a\nb\xc3\xa9\n"), 0);
  EXPECT_EQ(FirstInvalidUtf8Line(std::string("a\0b", 3)), 1);
}

}  // namespace
}  // namespace pb

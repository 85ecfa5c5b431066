// Config structs and the one strict reader for every YAML file of pickbench (cells, scenarios,
// suites, perception suites). Drake's habit: a config is a plain struct with `{}` defaults and
// units in the comments, and it lists each field ONCE, with its limits:
//
//   struct RackConfig {
//     double bin_width = 0.40;  // m, interior along y
//     int rows = 3;             // shelves stacked vertically
//     PoseConfig pose;          // nested config structs are read recursively
//     template <class V> void Fields(V& v) {
//       v("bin_width", bin_width, Between(0.05, 2.0));
//       v("rows", rows, Between(1, 10));
//       v("pose", pose);
//     }
//     // Optional: checks across fields, reported at the key's own line.
//     void Validate(const ConfigCheck& c) const { c.Require(rows > 0, "rows", "..."); }
//     // Optional, called before Validate: derive values from the keys given (e.g. a preset).
//     void Finish(const ConfigCheck& c) { ... c.Has("model") ... }
//   };
//
// ConfigReader::Read visits the fields: a key that is present is read, type-checked and
// range-checked; an absent key keeps the value it has (its default, or what an earlier file
// set, which is how a scenario overrides its cell file); any other key is an error. Every
// problem is one pb::InputError "FILE:LINE: dotted.key: problem".
//
// Field types: double, int, bool, std::string, std::uint64_t, std::filesystem::path (resolved
// against the file's folder), Eigen vectors (a list of N numbers), std::array<double, N>,
// enums (by name, through an ADL function `ConfigEnumNames(T)` returning pairs of name and
// value), nested config structs, std::optional<T> and std::vector<T> of any of these. A struct
// with `static constexpr const char* kScalarKey` may also be written as a plain scalar, which
// is then the value of that key (a suite entry `- single_box.yaml` is `{file: single_box.yaml}`).
#pragma once

#include <yaml-cpp/yaml.h>

#include <Eigen/Core>
#include <array>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <sstream>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "pipeline/core/check.h"

namespace pb {

// Limits of a number (of each component of a vector); closed unless *_open.
struct Limits {
  double lo = -std::numeric_limits<double>::infinity();
  double hi = std::numeric_limits<double>::infinity();
  bool lo_open = false;
  bool hi_open = false;
  bool Contains(double x) const {
    return (lo_open ? x > lo : x >= lo) && (hi_open ? x < hi : x <= hi);
  }
  std::string Describe() const;
};
inline Limits Between(double lo, double hi) { return {lo, hi, false, false}; }
inline Limits Above(double lo) { return {lo, std::numeric_limits<double>::infinity(), true, false}; }
inline Limits AboveUpTo(double lo, double hi) { return {lo, hi, true, false}; }  // (lo, hi]
inline Limits AtLeast(double lo) { return {lo, std::numeric_limits<double>::infinity(), false, false}; }

// A string field restricted to a set of values.
struct OneOf {
  std::vector<std::string> values;
};

// The number of elements a list field may have.
struct Count {
  std::size_t min = 0;
  std::size_t max = std::numeric_limits<std::size_t>::max();
};

class ConfigReader;

// Checks across fields inside a struct's Validate(): Fail names the key and its line.
class ConfigCheck {
 public:
  ConfigCheck(const ConfigReader& reader, const YAML::Node& map, std::string path)
      : reader_(reader), map_(map), path_(std::move(path)) {}
  bool Has(const char* key) const { return map_.IsMap() && map_[key].IsDefined(); }
  [[noreturn]] void Fail(const std::string& key, const std::string& problem) const;
  void Require(bool ok, const std::string& key, const std::string& problem) const {
    if (!ok) Fail(key, problem);
  }
  const std::filesystem::path& file() const;
  const std::string& path() const { return path_; }

 private:
  const ConfigReader& reader_;
  YAML::Node map_;
  std::string path_;
};

namespace config_internal {

template <class T>
concept IsConfigStruct = requires { typename T::ConfigStructTag; };
template <class T>
concept HasValidate = requires(const T& t, const ConfigCheck& c) { t.Validate(c); };
template <class T>
concept HasFinish = requires(T& t, const ConfigCheck& c) { t.Finish(c); };
template <class T>
concept HasScalarKey = requires { T::kScalarKey; };
// A type with its own reading (and writing) code: `static void FromYaml(const ConfigReader&,
// const YAML::Node&, const std::string& key, T&)` and `nlohmann::json ToJson() const`.
template <class T>
concept HasCustomYaml = requires(const ConfigReader& r, const YAML::Node& n, const std::string& k, T& t) {
  T::FromYaml(r, n, k, t);
};
template <class T>
concept IsEnumWithNames = std::is_enum_v<T> && requires(T t) { ConfigEnumNames(t); };

template <class T>
struct IsOptional : std::false_type {};
template <class T>
struct IsOptional<std::optional<T>> : std::true_type {};
template <class T>
struct IsVector : std::false_type {};
template <class T, class A>
struct IsVector<std::vector<T, A>> : std::true_type {};
template <class T>
struct IsEigenVector : std::false_type {};
template <int N>
struct IsEigenVector<Eigen::Matrix<double, N, 1>> : std::true_type {};
template <class T>
struct IsStdArray : std::false_type {};
template <std::size_t N>
struct IsStdArray<std::array<double, N>> : std::true_type {};

std::string Num(double v);

}  // namespace config_internal

// Marks a struct as a config struct (so the reader recurses into it): put
// `using ConfigStructTag = void;` in the struct next to its Fields().
#define PB_CONFIG_STRUCT using ConfigStructTag = void

// Parses YAML text strictly: a syntax error, a second document, a duplicate key, a non-scalar
// mapping key or an unknown tag is an InputError "FILE:LINE: ...".
YAML::Node ParseYamlText(const std::string& yaml_text, const std::filesystem::path& file);

class ConfigReader {
 public:
  // `lines` (optional) collects the line of every key read, by dotted path, for errors found
  // after reading (e.g. a scene that does not settle names the placement key's line).
  explicit ConfigReader(std::filesystem::path file, std::map<std::string, int>* lines = nullptr)
      : file_(std::move(file)), lines_(lines) {}

  // Reads the config struct `obj` from the mapping `map` (see the top of this file).
  template <class T>
  void Read(const YAML::Node& map, const std::string& path, T& obj) const;

  // Reads one value of any supported type.
  template <class T>
  void ReadValue(const YAML::Node& node, const std::string& key, T& out) const;

  [[noreturn]] void Fail(const YAML::Node& node, const std::string& key,
                         const std::string& problem) const;
  static std::string Join(const std::string& path, const std::string& key) {
    return path.empty() ? key : path + "." + key;
  }
  const std::filesystem::path& file() const { return file_; }

 private:
  template <class T>
  friend class FieldVisitor;
  void NoteLine(const std::string& key, const YAML::Node& node) const {
    if (lines_ && node.Mark().line >= 0) (*lines_)[key] = node.Mark().line + 1;
  }
  template <class T>
  void CheckLimits(const YAML::Node& node, const std::string& key, const T& value,
                   const Limits& limits) const;
  std::filesystem::path file_;
  std::map<std::string, int>* lines_;
};

// The visitor a struct's Fields() is called with while reading.
template <class Owner>
class FieldVisitor {
 public:
  FieldVisitor(const ConfigReader& r, const YAML::Node& map, const std::string& path)
      : r_(r), map_(map), path_(path) {}

  template <class T>
  void operator()(const char* key, T& value) {
    if (const YAML::Node n = Node(key)) r_.ReadValue(n, ConfigReader::Join(path_, key), value);
  }
  template <class T>
  void operator()(const char* key, T& value, const Limits& limits) {
    if (const YAML::Node n = Node(key)) {
      const std::string k = ConfigReader::Join(path_, key);
      r_.ReadValue(n, k, value);
      r_.CheckLimits(n, k, value, limits);
    }
  }
  void operator()(const char* key, std::string& value, const OneOf& allowed) {
    if (const YAML::Node n = Node(key)) {
      const std::string k = ConfigReader::Join(path_, key);
      r_.ReadValue(n, k, value);
      for (const auto& a : allowed.values)
        if (a == value) return;
      std::string list;
      for (const auto& a : allowed.values) list += (list.empty() ? "" : ", ") + a;
      r_.Fail(n, k, "unknown value '" + value + "' (valid: " + list + ")");
    }
  }
  template <class T>
  void operator()(const char* key, std::vector<T>& value, const Count& count) {
    if (const YAML::Node n = Node(key)) {
      const std::string k = ConfigReader::Join(path_, key);
      r_.ReadValue(n, k, value);
      if (value.size() < count.min || value.size() > count.max)
        r_.Fail(n, k,
                "expected " +
                    (count.max == std::numeric_limits<std::size_t>::max()
                         ? "at least " + std::to_string(count.min)
                         : std::to_string(count.min) + " to " + std::to_string(count.max)) +
                    " entries, got " + std::to_string(value.size()));
    }
  }

  const std::set<std::string>& keys() const { return keys_; }

 private:
  YAML::Node Node(const char* key) {
    keys_.insert(key);
    return map_[key];
  }
  const ConfigReader& r_;
  YAML::Node map_;
  std::string path_;
  std::set<std::string> keys_;
};

template <class T>
void ConfigReader::Read(const YAML::Node& map, const std::string& path, T& obj) const {
  static_assert(config_internal::IsConfigStruct<T>, "T needs PB_CONFIG_STRUCT and Fields()");
  const std::string where = path.empty() ? "(top level)" : path;
  if (!map.IsMap()) {
    if constexpr (config_internal::HasScalarKey<T>) {
      if (map.IsScalar()) {
        YAML::Node wrapped(YAML::NodeType::Map);
        wrapped[T::kScalarKey] = map;
        FieldVisitor<T> v(*this, wrapped, path);
        obj.Fields(v);
        if constexpr (config_internal::HasValidate<T>) obj.Validate(ConfigCheck(*this, map, path));
        return;
      }
    }
    Fail(map, where, map.IsNull() ? "expected a mapping, got nothing" : "expected a mapping");
  }
  FieldVisitor<T> v(*this, map, path);
  obj.Fields(v);
  for (auto it = map.begin(); it != map.end(); ++it) {
    const std::string key = it->first.Scalar();
    NoteLine(Join(path, key), it->first);
    if (!v.keys().count(key)) {
      std::string list;
      for (const auto& a : v.keys()) list += (list.empty() ? "" : ", ") + a;
      Fail(it->first, Join(path, key), "unknown key (allowed: " + list + ")");
    }
  }
  if constexpr (config_internal::HasFinish<T>) obj.Finish(ConfigCheck(*this, map, path));
  if constexpr (config_internal::HasValidate<T>) obj.Validate(ConfigCheck(*this, map, path));
}

template <class T>
void ConfigReader::ReadValue(const YAML::Node& node, const std::string& key, T& out) const {
  using namespace config_internal;
  auto scalar = [&](const char* what) -> const std::string& {
    if (!node.IsScalar()) Fail(node, key, std::string("expected ") + what);
    return node.Scalar();
  };
  if constexpr (HasCustomYaml<T>) {
    T::FromYaml(*this, node, key, out);
  } else if constexpr (std::is_same_v<T, bool>) {
    const std::string& s = scalar("true or false");
    if (s == "true" || s == "True" || s == "yes") out = true;
    else if (s == "false" || s == "False" || s == "no") out = false;
    else Fail(node, key, "expected true or false, got '" + s + "'");
  } else if constexpr (std::is_same_v<T, double>) {
    const std::string& s = scalar("a number");
    try {
      std::size_t used = 0;
      out = std::stod(s, &used);
      if (used != s.size()) throw std::invalid_argument(s);
    } catch (const std::exception&) {
      Fail(node, key, "expected a number, got '" + s + "'");
    }
    if (!std::isfinite(out)) Fail(node, key, "must be finite, got '" + s + "'");
  } else if constexpr (std::is_same_v<T, int>) {
    const std::string& s = scalar("an integer");
    try {
      std::size_t used = 0;
      const long long v = std::stoll(s, &used);
      if (used != s.size() || v < std::numeric_limits<int>::min() ||
          v > std::numeric_limits<int>::max())
        throw std::invalid_argument(s);
      out = static_cast<int>(v);
    } catch (const std::exception&) {
      Fail(node, key, "expected an integer, got '" + s + "'");
    }
  } else if constexpr (std::is_same_v<T, std::uint64_t> || std::is_same_v<T, unsigned long long>) {
    const std::string& s = scalar("a non-negative integer");
    bool ok = !s.empty() && s.size() <= 20;
    for (char c : s) ok = ok && c >= '0' && c <= '9';
    try {
      if (!ok) throw std::invalid_argument(s);
      out = std::stoull(s);
    } catch (const std::exception&) {
      Fail(node, key, "expected a non-negative integer below 2^64, got '" + s + "'");
    }
  } else if constexpr (std::is_same_v<T, std::string>) {
    if (node.IsNull()) Fail(node, key, "expected a string, got nothing");
    out = scalar("a string");
  } else if constexpr (std::is_same_v<T, std::filesystem::path>) {
    if (node.IsNull()) Fail(node, key, "expected a file name, got nothing");
    std::filesystem::path p(scalar("a file name"));
    if (p.empty()) Fail(node, key, "must not be empty");
    out = p.is_relative() ? file_.parent_path() / p : p;
  } else if constexpr (IsEigenVector<T>::value || IsStdArray<T>::value) {
    constexpr int n = [] {
      if constexpr (IsEigenVector<T>::value) return static_cast<int>(T::RowsAtCompileTime);
      else return static_cast<int>(std::tuple_size_v<T>);
    }();
    if (!node.IsSequence() || static_cast<int>(node.size()) != n)
      Fail(node, key, "expected a list of " + std::to_string(n) + " numbers");
    for (int i = 0; i < n; ++i) {
      double v = 0;
      ReadValue(node[i], key + "[" + std::to_string(i) + "]", v);
      out[i] = v;
    }
  } else if constexpr (IsOptional<T>::value) {
    if (!out) out.emplace();
    ReadValue(node, key, *out);
  } else if constexpr (IsVector<T>::value) {
    if (!node.IsSequence()) Fail(node, key, "expected a list");
    out.clear();
    for (std::size_t i = 0; i < node.size(); ++i) {
      const std::string k = key + "[" + std::to_string(i) + "]";
      NoteLine(k, node[i]);
      typename T::value_type element{};
      ReadValue(node[i], k, element);
      out.push_back(std::move(element));
    }
  } else if constexpr (IsEnumWithNames<T>) {
    const std::string& s = scalar("a name");
    std::string list;
    for (const auto& [name, value] : ConfigEnumNames(T{})) {
      if (s == name) {
        out = value;
        return;
      }
      list += (list.empty() ? "" : ", ") + std::string(name);
    }
    Fail(node, key, "unknown value '" + s + "' (valid: " + list + ")");
  } else if constexpr (IsConfigStruct<T>) {
    Read(node, key, out);
  } else {
    static_assert(sizeof(T) == 0, "unsupported config field type");
  }
}

template <class T>
void ConfigReader::CheckLimits(const YAML::Node& node, const std::string& key, const T& value,
                               const Limits& limits) const {
  using namespace config_internal;
  if constexpr (std::is_arithmetic_v<T>) {
    if (!limits.Contains(static_cast<double>(value)))
      Fail(node, key, "must be " + limits.Describe() + ", got " + Num(static_cast<double>(value)));
  } else if constexpr (IsEigenVector<T>::value || IsStdArray<T>::value) {
    for (int i = 0; i < static_cast<int>(value.size()); ++i)
      if (!limits.Contains(value[i]))
        Fail(node, key, "every component must be " + limits.Describe() + ", got " + Num(value[i]));
  } else if constexpr (IsOptional<T>::value) {
    if (value) CheckLimits(node, key, *value, limits);
  } else {
    static_assert(sizeof(T) == 0, "limits apply to numbers and vectors of numbers");
  }
}

// --- writing: the effective values of a config struct as JSON (run.json, reports) ---

class JsonFieldWriter;
template <class T>
nlohmann::json ConfigToJson(const T& obj);

class JsonFieldWriter {
 public:
  template <class T, class... Opts>
  void operator()(const char* key, const T& value, const Opts&...) {
    out[key] = ValueToJson(value);
  }
  template <class T>
  static nlohmann::json ValueToJson(const T& v) {
    using namespace config_internal;
    if constexpr (HasCustomYaml<T>) return v.ToJson();
    else if constexpr (std::is_same_v<T, std::filesystem::path>) return v.string();
    else if constexpr (IsEigenVector<T>::value || IsStdArray<T>::value) {
      nlohmann::json a = nlohmann::json::array();
      for (int i = 0; i < static_cast<int>(v.size()); ++i) a.push_back(v[i]);
      return a;
    } else if constexpr (IsOptional<T>::value) {
      return v ? ValueToJson(*v) : nlohmann::json(nullptr);
    } else if constexpr (IsVector<T>::value) {
      nlohmann::json a = nlohmann::json::array();
      for (const auto& e : v) a.push_back(ValueToJson(e));
      return a;
    } else if constexpr (IsEnumWithNames<T>) {
      for (const auto& [name, value] : ConfigEnumNames(T{}))
        if (value == v) return std::string(name);
      return nullptr;
    } else if constexpr (IsConfigStruct<T>) {
      return ConfigToJson(v);
    } else {
      return v;
    }
  }
  nlohmann::json out = nlohmann::json::object();
};

template <class T>
nlohmann::json ConfigToJson(const T& obj) {
  JsonFieldWriter w;
  T copy = obj;  // Fields() is written once, for reading; the copy lends it to the writer
  copy.Fields(w);
  return w.out;
}

// The dotted keys a config struct accepts (for documentation checks).
class KeyLister {
 public:
  explicit KeyLister(std::string prefix = "") : prefix_(std::move(prefix)) {}
  template <class T, class... Opts>
  void operator()(const char* key, T& value, const Opts&...) {
    const std::string k = prefix_.empty() ? key : prefix_ + "." + key;
    keys.push_back(k);
    Nested(k, value);
  }
  std::vector<std::string> keys;

 private:
  template <class T>
  void Nested(const std::string& k, T& value) {
    using namespace config_internal;
    if constexpr (IsOptional<T>::value) {
      typename T::value_type inner{};
      Nested(k, inner);
    } else if constexpr (IsVector<T>::value) {
      typename T::value_type inner{};
      Nested(k + "[]", inner);
    } else if constexpr (IsConfigStruct<T>) {
      KeyLister sub(k);
      value.Fields(sub);
      keys.insert(keys.end(), sub.keys.begin(), sub.keys.end());
    }
  }
  std::string prefix_;
};

}  // namespace pb

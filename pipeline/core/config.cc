#include "pipeline/core/config.h"

#include <functional>

namespace pb {

namespace config_internal {

std::string Num(double v) {
  std::ostringstream os;
  os << v;
  return os.str();
}

}  // namespace config_internal

std::string Limits::Describe() const {
  using config_internal::Num;
  const bool has_lo = std::isfinite(lo), has_hi = std::isfinite(hi);
  if (has_lo && has_hi)
    return std::string("in ") + (lo_open ? "(" : "[") + Num(lo) + ", " + Num(hi) + (hi_open ? ")" : "]");
  if (has_lo) return (lo_open ? "> " : ">= ") + Num(lo);
  if (has_hi) return (hi_open ? "< " : "<= ") + Num(hi);
  return "finite";
}

void ConfigCheck::Fail(const std::string& key, const std::string& problem) const {
  // A struct written as a plain scalar (kScalarKey): the scalar is the key.
  if (!map_.IsMap()) reader_.Fail(map_, path_, problem);
  const YAML::Node at = Has(key.c_str()) ? map_[key] : map_;
  reader_.Fail(at, ConfigReader::Join(path_, key), problem);
}

const std::filesystem::path& ConfigCheck::file() const { return reader_.file(); }

void ConfigReader::Fail(const YAML::Node& node, const std::string& key,
                        const std::string& problem) const {
  std::ostringstream os;
  os << file_.string();
  if (node.IsDefined() && node.Mark().line >= 0) os << ":" << node.Mark().line + 1;
  os << ": " << key << ": " << problem;
  throw InputError(os.str());
}

namespace {

[[noreturn]] void FailAt(const std::filesystem::path& file, const YAML::Mark& mark,
                         const std::string& problem) {
  throw InputError(file.string() + (mark.line >= 0 ? ":" + std::to_string(mark.line + 1) : "") +
                   ": " + problem);
}

// Tags a config file may carry: none, or YAML's core schema.
bool KnownTag(const std::string& tag) {
  static const std::set<std::string> known = {
      "", "?", "!", "tag:yaml.org,2002:str", "tag:yaml.org,2002:int", "tag:yaml.org,2002:float",
      "tag:yaml.org,2002:bool", "tag:yaml.org,2002:null", "tag:yaml.org,2002:map",
      "tag:yaml.org,2002:seq"};
  return known.count(tag) > 0;
}

// Nodes visited, aliases counted each time they are used: bounds the work an alias bomb ("a
// billion laughs": lists of aliases of lists of aliases) makes a reader do.
constexpr long kMaxYamlNodes = 2'000'000;

void CheckNode(const YAML::Node& node, const std::filesystem::path& file, int depth, long& visited) {
  if (depth > 64) FailAt(file, node.Mark(), "YAML nested more than 64 levels deep");
  if (++visited > kMaxYamlNodes)
    FailAt(file, node.Mark(), "more than " + std::to_string(kMaxYamlNodes) +
                                  " YAML nodes (with aliases expanded): not a config file");
  if (!KnownTag(node.Tag())) FailAt(file, node.Mark(), "unknown YAML tag '" + node.Tag() + "'");
  if (node.IsMap()) {
    std::set<std::string> seen;
    for (auto it = node.begin(); it != node.end(); ++it) {
      if (!it->first.IsScalar())
        FailAt(file, it->first.Mark(), "a mapping key must be a plain name, not a list or mapping");
      if (!seen.insert(it->first.Scalar()).second)
        FailAt(file, it->first.Mark(), "duplicate key '" + it->first.Scalar() + "'");
      CheckNode(it->second, file, depth + 1, visited);
    }
  } else if (node.IsSequence()) {
    for (const auto& e : node) CheckNode(e, file, depth + 1, visited);
  }
}

}  // namespace

YAML::Node ParseYamlText(const std::string& yaml_text, const std::filesystem::path& file) {
  std::vector<YAML::Node> docs;
  try {
    docs = YAML::LoadAll(yaml_text);
  } catch (const YAML::Exception& e) {
    FailAt(file, e.mark, "YAML syntax error: " + e.msg);
  }
  if (docs.size() > 1)
    FailAt(file, docs[1].Mark(), "a second YAML document ('---'): a config file holds one");
  // yaml-cpp ends a quoted scalar that is still open at the end of the file when a line break
  // comes before the end ('name: "abc' and a newline reads as "abc "); without the trailing
  // line breaks it reports the unterminated quote, so parse that once more when it matters.
  if (const std::size_t end = yaml_text.find_last_not_of(" \t\r\n");
      end != std::string::npos && end + 1 < yaml_text.size() &&
      yaml_text.find_first_of("\"'") != std::string::npos) {
    try {
      YAML::LoadAll(yaml_text.substr(0, end + 1));
    } catch (const YAML::Exception& e) {
      FailAt(file, e.mark,
             e.msg.find("EOF in scalar") != std::string::npos
                 ? "YAML syntax error: a quoted string is not closed before the end of the file"
                 : "YAML syntax error: " + e.msg);
    }
  }
  if (docs.empty()) return YAML::Node();
  long visited = 0;
  CheckNode(docs[0], file, 0, visited);
  return docs[0];
}

}  // namespace pb

#include "pipeline/core/config.h"

#include <functional>
#include <sstream>

#include <yaml-cpp/eventhandler.h>
#include <yaml-cpp/parser.h>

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

// Where each document of a YAML text starts, read by yaml-cpp's event parser. yaml-cpp 0.7's
// LoadAll never ends on a token no rule takes (a ',' or ']' at the start of a line after a
// block collection: " a: 0\n,"): each further call hands back an empty document at the same
// place and LoadAll grows its list until memory runs out (fixed upstream after 0.7, not in
// Debian 12). Here a document that starts where the one before it started is that stuck
// token, reported as a syntax error at its place; the reading stops after `max_docs`.
class DocumentStarts : public YAML::EventHandler {
 public:
  std::vector<YAML::Mark> starts;
  void OnDocumentStart(const YAML::Mark& mark) override { starts.push_back(mark); }
  void OnDocumentEnd() override {}
  void OnNull(const YAML::Mark&, YAML::anchor_t) override {}
  void OnAlias(const YAML::Mark&, YAML::anchor_t) override {}
  void OnScalar(const YAML::Mark&, const std::string&, YAML::anchor_t, const std::string&) override {}
  void OnSequenceStart(const YAML::Mark&, const std::string&, YAML::anchor_t, YAML::EmitterStyle::value) override {}
  void OnSequenceEnd() override {}
  void OnMapStart(const YAML::Mark&, const std::string&, YAML::anchor_t, YAML::EmitterStyle::value) override {}
  void OnMapEnd() override {}
};

// The start of each document (at most max_docs); throws YAML::ParserException on a syntax
// error, the stuck token included.
std::vector<YAML::Mark> ReadDocumentStarts(const std::string& yaml_text, std::size_t max_docs) {
  std::istringstream in(yaml_text);
  YAML::Parser parser(in);
  DocumentStarts docs;
  while (docs.starts.size() < max_docs && parser.HandleNextDocument(docs)) {
    const std::size_t n = docs.starts.size();
    if (n >= 2 && docs.starts[n - 1].pos == docs.starts[n - 2].pos) {
      const YAML::Mark at = docs.starts[n - 1];
      const char c = at.pos >= 0 && static_cast<std::size_t>(at.pos) < yaml_text.size() ? yaml_text[at.pos] : '?';
      throw YAML::ParserException(at, std::string("unexpected '") + c + "' where a value or key was expected");
    }
  }
  return docs.starts;
}

}  // namespace

YAML::Node ParseYamlText(const std::string& yaml_text, const std::filesystem::path& file) {
  std::vector<YAML::Mark> starts;
  YAML::Node root;
  try {
    // Three documents at most: enough to tell a second document from a stuck token.
    starts = ReadDocumentStarts(yaml_text, 3);
    if (starts.size() == 1) root = YAML::Load(yaml_text);
  } catch (const YAML::Exception& e) {
    FailAt(file, e.mark, "YAML syntax error: " + e.msg);
  }
  if (starts.size() > 1) FailAt(file, starts[1], "a second YAML document ('---'): a config file holds one");
  // yaml-cpp ends a quoted scalar that is still open at the end of the file when a line break
  // comes before the end ('name: "abc' and a newline reads as "abc "); without the trailing
  // line breaks it reports the unterminated quote, so parse that once more when it matters.
  if (const std::size_t end = yaml_text.find_last_not_of(" \t\r\n");
      end != std::string::npos && end + 1 < yaml_text.size() &&
      yaml_text.find_first_of("\"'") != std::string::npos) {
    try {
      ReadDocumentStarts(yaml_text.substr(0, end + 1), 3);
    } catch (const YAML::Exception& e) {
      FailAt(file, e.mark,
             e.msg.find("EOF in scalar") != std::string::npos
                 ? "YAML syntax error: a quoted string is not closed before the end of the file"
                 : "YAML syntax error: " + e.msg);
    }
  }
  if (starts.empty()) return YAML::Node();
  long visited = 0;
  CheckNode(root, file, 0, visited);
  return root;
}

}  // namespace pb

#include "pipeline/core/json_input.h"

#include <algorithm>
#include <set>
#include <vector>

#include "pipeline/core/check.h"

namespace pb {

namespace {

// Builds the value through nlohmann's SAX interface: the same values as json::parse, with the
// checks above on the way.
class StrictSax : public nlohmann::json_sax<nlohmann::json> {
 public:
  explicit StrictSax(nlohmann::json& root) : root_(root) {}
  bool null() override { return Put(nullptr); }
  bool boolean(bool v) override { return Put(v); }
  bool number_integer(number_integer_t v) override { return Put(v); }
  bool number_unsigned(number_unsigned_t v) override { return Put(v); }
  bool number_float(number_float_t v, const string_t&) override { return Put(v); }
  bool string(string_t& v) override { return Put(v); }
  bool binary(binary_t&) override { return Fail("binary values are not JSON text"); }
  bool start_object(std::size_t) override { return Open(nlohmann::json::object()); }
  bool key(string_t& k) override {
    if (!keys_.back().insert(k).second) return Fail("duplicate key '" + k + "'");
    key_ = k;
    return true;
  }
  bool end_object() override { return Close(); }
  bool start_array(std::size_t) override { return Open(nlohmann::json::array()); }
  bool end_array() override { return Close(); }
  bool parse_error(std::size_t position, const std::string&, const nlohmann::detail::exception& e) override {
    position_ = position;
    syntax_error_ = true;
    problem_ = e.what();
    return false;
  }
  const std::string& problem() const { return problem_; }
  std::size_t position() const { return position_; }
  bool syntax_error() const { return syntax_error_; }

 private:
  bool Fail(const std::string& problem) {
    problem_ = problem;
    return false;
  }
  bool Put(nlohmann::json v) {
    if (stack_.empty()) {
      root_ = std::move(v);
      return true;
    }
    nlohmann::json& top = *stack_.back();
    if (top.is_object()) top[key_] = std::move(v);
    else top.push_back(std::move(v));
    return true;
  }
  bool Open(nlohmann::json v) {
    if (static_cast<int>(stack_.size()) >= kMaxJsonDepth)
      return Fail("nested more than " + std::to_string(kMaxJsonDepth) + " levels deep");
    nlohmann::json* slot = nullptr;
    if (stack_.empty()) {
      root_ = std::move(v);
      slot = &root_;
    } else if (stack_.back()->is_object()) {
      slot = &((*stack_.back())[key_] = std::move(v));
    } else {
      stack_.back()->push_back(std::move(v));
      slot = &stack_.back()->back();
    }
    stack_.push_back(slot);
    keys_.emplace_back();
    return true;
  }
  bool Close() {
    stack_.pop_back();
    keys_.pop_back();
    return true;
  }
  nlohmann::json& root_;
  std::vector<nlohmann::json*> stack_;
  std::vector<std::set<std::string>> keys_;
  std::string key_;
  std::string problem_;
  std::size_t position_ = 0;
  bool syntax_error_ = false;
};

}  // namespace

nlohmann::json ParseJsonInput(std::string_view text, const std::string& where, bool add_line) {
  nlohmann::json root;
  StrictSax sax(root);
  if (nlohmann::json::sax_parse(text.begin(), text.end(), &sax, nlohmann::json::input_format_t::json, true))
    return root;
  std::string at = where;
  if (sax.syntax_error() && add_line) {
    // nlohmann counts the bytes read when it met the error.
    const std::size_t pos = std::min(sax.position(), text.size());
    at += ":" + std::to_string(1 + std::count(text.begin(), text.begin() + static_cast<std::ptrdiff_t>(pos), '\n'));
  }
  throw InputError(at + ": not valid JSON: " + sax.problem());
}

}  // namespace pb

// JSON read from files (trial records, run.json, model and box files) parsed strictly: a syntax
// error, invalid UTF-8, a duplicate key (nlohmann keeps the last one silently) or nesting
// deeper than kMaxJsonDepth is an InputError "WHERE: line L: problem". Deep nesting is refused
// because writing such a value back (dump, error messages) recurses once per level.
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <string_view>

namespace pb {

inline constexpr int kMaxJsonDepth = 64;

// `where` names the source ("FILE"); with `add_line` the line of a syntax error is added to it
// (pass false when `where` is already "FILE:LINE", as for one line of trials.jsonl). Checks
// found in the callbacks (a duplicate key, too deep) name the key instead of a line.
nlohmann::json ParseJsonInput(std::string_view text, const std::string& where, bool add_line = true);

}  // namespace pb

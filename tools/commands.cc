#include "tools/commands.h"

#include <sstream>

#include "drivers/real_backend.h"
#include "pipeline/core/check.h"
#include "pipeline/pick/cell_file.h"
#include "sim/sim_backend.h"

namespace pb {

std::vector<std::string> BackendNames() { return {"sim", "real"}; }

std::shared_ptr<const Backend> MakeBackendByName(const std::string& name, const BackendChoice& choice) {
  if (name == "sim") return MakeSimBackend();
  if (name == "real") {
    RealBackendOptions o;
    o.execute = choice.execute;
    o.out = choice.out;
    return MakeRealBackend(o);
  }
  std::string list;
  for (const auto& n : BackendNames()) list += (list.empty() ? "" : ", ") + n;
  throw InputError("--backend " + name + ": unknown backend (available: " + list + ")");
}

std::filesystem::path CellOption(const std::filesystem::path& cell) {
  return cell.empty() ? cell : ResolveCellPath(cell.string());
}

std::vector<std::string> SplitComma(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  for (std::string item; std::getline(ss, item, ',');)
    if (!item.empty()) out.push_back(item);
  return out;
}

std::uint64_t ParseSeedOption(const std::string& option, const std::string& text) {
  YAML::Node node(text);
  std::uint64_t seed = 0;
  ConfigReader(option).ReadValue(node, "seed", seed);
  return seed;
}

}  // namespace pb

// What `--resume` and `merge` read back from a results folder is checked before it is used, so
// that a hand-edited, foreign or corrupted file is bad input naming the file, the line and the
// key (exit 2), never an exception from deep inside (std::map::at, a JSON type error) or a
// record that merges silently into a wrong result:
//   - run.json: the keys the run's identity has, with their types and ranges, and a task count
//     that agrees with the scenarios and planners;
//   - each record: well formed (ParseTrialRecord), and a task of that run: a scenario and a
//     planner of the run, a trial index below the scenario's trials, the seed the run gives
//     that trial (TrialSeed), the scenario's declutter flag, and (for a shard's folder) a task
//     of that shard; its image, if any, exactly the path the run writes for it;
//   - every path written under a folder stays inside it.
#pragma once

#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace pb {

// Throws InputError "FILE: key 'k': problem" when run.json lacks a key of the run's identity
// or has one of the wrong type or range.
void CheckRunJson(const nlohmann::json& run, const std::filesystem::path& file);

// Throws InputError "WHERE: problem" when `record` is not a record of a task of `run` (a
// checked run.json) as described above. `where` is "FILE:LINE".
void CheckRecordAgainstRun(const nlohmann::json& record, const nlohmann::json& run, const std::string& where);

// CheckRecordAgainstRun for every record read from `file` (named by its line).
void CheckRecordsAgainstRun(const std::vector<nlohmann::json>& records, const std::vector<int>& lines,
                            const std::filesystem::path& file, const nlohmann::json& run);

// `root / relative` for a relative path that stays inside `root` lexically (no absolute path,
// no "..", no empty name); else InputError "WHERE: PATH: leaves the folder ROOT".
std::filesystem::path ConfinedPath(const std::filesystem::path& root, const std::string& relative,
                                   const std::string& where);

}  // namespace pb

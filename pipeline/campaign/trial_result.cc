#include "pipeline/campaign/trial_result.h"

namespace pb {
namespace {

nlohmann::json PoseJson(const Eigen::Isometry3d& X) {
  const Eigen::Quaterniond q(X.linear());
  return {{"position", {X.translation().x(), X.translation().y(), X.translation().z()}},
          {"quaternion", {q.w(), q.x(), q.y(), q.z()}}};
}

}  // namespace

nlohmann::json TrialResult::ToJson() const {
  nlohmann::json j;
  j["scenario"] = scenario;
  j["trial"] = trial;
  j["pick"] = pick;
  j["seed"] = seed;
  j["planner"] = planner;
  j["target"] = target;
  j["target_shape"] = target_shape;
  j["detected_shape"] = detected_shape;
  j["objects_presented"] = objects_presented;
  j["objects_in_bin"] = objects_in_bin;
  j["round_end"] = round_end.empty() ? nlohmann::json(nullptr) : nlohmann::json(round_end);
  j["outcome"] = outcome;
  j["stage"] = stage;
  j["message"] = message;
  j["stop_cause"] = stop_cause;
  j["backend"] = backend;
  j["scored_by"] = scored_by;
  nlohmann::json v = nlohmann::json::object();
  for (const auto& [scorer, verdict] : verdicts) v[scorer] = verdict;
  j["verdicts"] = v;
  j["lift_height_m"] = lift_height;
  j["final_rise_m"] = final_rise;
  j["max_rise_m"] = max_rise;
  j["target_out_of_bin"] = target_out_of_bin;
  j["held_at_end"] = held_at_end;
  nlohmann::json d = nlohmann::json::object();
  for (const auto& [name, m] : displacement) d[name] = m;
  j["nontarget_displacement_m"] = d;
  if (handle) {
    nlohmann::json h = PoseJson(handle->X_BT);
    h["frame"] = "tool T in the robot base: z approach, y closing";
    h["approach"] = {handle->approach().x(), handle->approach().y(), handle->approach().z()};
    h["closing"] = {handle->closing().x(), handle->closing().y(), handle->closing().z()};
    h["width_m"] = handle->width;
    h["score"] = handle->score;
    h["shape"] = ToString(handle->shape);
    h["planner"] = handle->planner;
    j["handle"] = h;
  } else {
    j["handle"] = nullptr;
  }
  j["handles_planned"] = handles;
  j["handle_index"] = handle_index;
  j["rejections"] = rejections;
  j["timings"] = {{"settle_wall_s", settle_wall_s},       {"capture_wall_s", capture_wall_s},
                  {"perception_wall_s", perception_wall_s}, {"planning_wall_s", planning_wall_s},
                  {"execution_sim_s", execution_sim_s},   {"execution_wall_s", execution_wall_s},
                  {"total_wall_s", total_wall_s},         {"sim_time_s", sim_time_s}};
  nlohmann::json stages = nlohmann::json::object();
  for (const auto& [name, sec] : stage_seconds) stages[name] = sec;
  j["timings"]["stages"] = stages;
  return j;
}

}  // namespace pb

#include "sim/sim_backend.h"

#include <algorithm>
#include <optional>

#include "pipeline/campaign/object_library.h"
#include "pipeline/core/check.h"
#include "pipeline/core/clock.h"
#include "sim/renderer.h"
#include "sim/scene.h"
#include "sim/target_choice.h"
#include "sim/trial_recorder.h"
#include "pipeline/core/random.h"

namespace pb {

std::vector<TrueObject> SimTruth::Objects() const {
  const SimScene& scene = state_.scene();
  const Eigen::Isometry3d X_BW = scene.X_WB().inverse();
  std::vector<TrueObject> out;
  for (std::size_t i = 0; i < scene.objects().size(); ++i) {
    const SceneObject& o = scene.objects()[i];
    TrueObject t;
    t.name = o.name;
    t.shape = o.shape;
    t.size = o.size;
    t.radius = o.radius;
    t.height = o.height;
    t.mass = o.mass;
    t.X_BO = X_BW * state_.ObjectPose(static_cast<int>(i));
    t.instance_id = static_cast<int>(i) + 1;
    t.in_bin = scene.bin().Contains(state_.ObjectPose(static_cast<int>(i)).translation(), 0.01);
    t.surface_points = o.hull_points_shared;
    out.push_back(std::move(t));
  }
  return out;
}

std::string ScoreOutcome(const PickCycleResult& cycle, const SimWorld& world, const ScoreConfig& cfg,
                         TrialResult& out) {
  const SimState& s = world.state();
  const SimScene& scene = s.scene();
  const int target = world.target_index();
  const int n = static_cast<int>(scene.objects().size());
  const double z0 = world.settled[target].translation().z();
  out.final_rise = s.ObjectPose(target).translation().z() - z0;
  out.lift_height = world.target_max_rise;
  out.max_rise = world.target_max_rise_any;
  out.held_at_end = world.HeldBetweenPads(target);
  out.target_out_of_bin = !scene.bin().Contains(s.ObjectPose(target).translation(), 0.0);
  out.displacement.clear();
  out.scored_by = {"physics: target rise", "physics: target out of the bin", "physics: held between both pads"};
  // How far the scene was pushed before the fingers closed (or by the end, when they never did).
  double pushed = 0;
  std::string pushed_name;
  for (int i = 0; i < n; ++i) {
    if (i == target) continue;
    const Eigen::Vector3d now = s.ObjectPose(i).translation();
    const double d = (now - world.settled[i].translation()).norm();
    out.displacement.emplace_back(scene.objects()[i].name, d);
    const double before =
        world.at_close ? ((*world.at_close)[i].translation() - world.settled[i].translation()).norm() : d;
    if (before > pushed) pushed = before, pushed_name = scene.objects()[i].name;
  }
  // Failures decided before anything touched the objects, or by the backend itself.
  for (const char* early : {"no_detection", "no_grasp", "planner_error", "too_small", "too_large", "unreachable", "stopped", "fault"})
    if (cycle.failure == early) return early;
  if (cycle.failure == "collision" || world.collision) return "collision";
  if (pushed > cfg.push_limit) {
    out.message += (out.message.empty() ? "" : "; ") + pushed_name + " was pushed " + std::to_string(pushed) +
                   " m before the fingers closed";
    return "collision";
  }
  if (cycle.failure == "timeout") return "timeout";
  auto note = [&](const std::string& m) { out.message += (out.message.empty() ? "" : "; ") + m; };
  const bool rose_enough = out.final_rise >= cfg.min_lift;
  if (out.held_at_end && rose_enough && out.target_out_of_bin && cycle.failure.empty()) return "success";
  // The fingers took the target at some point after the close began.
  if (world.gripped[target]) {
    if (!out.held_at_end) return "slipped";
    if (!out.target_out_of_bin) {
      note("held " + std::to_string(out.final_rise) + " m up but still inside the bin");
      return "held_in_bin";
    }
    if (!rose_enough) {
      note("held out of the bin but only " + std::to_string(out.final_rise) + " m above where it rested (scoring.min_lift " +
           std::to_string(cfg.min_lift) + " m)");
      return "lift_short";
    }
    return cycle.failure.empty() ? "success" : cycle.failure;
  }
  // They never took the target: another object, or nothing.
  for (int i = 0; i < n; ++i) {
    if (i == target || !world.gripped[i]) continue;
    note("the fingers closed on " + scene.objects()[i].name + ", not on the target");
    return "wrong_object";
  }
  return "missed";
}

namespace {

class SimPickSession : public PickSession {
 public:
  SimPickSession(SimState& state, int target, Renderer& renderer, std::uint64_t seed)
      : renderer_(renderer), seed_(seed), world_(state, target),
        arm_(world_),
        gripper_(world_),
        camera_(world_, renderer, state.scene().wrist_camera_id(),
                ParseDepthNoiseProfile(state.scene().scenario().cell.camera.noise),
                DepthNoiseConfigFor(state.scene().scenario().cell.camera), seed),
        truth_(state) {}
  Arm& arm() override { return arm_; }
  Gripper& gripper() override { return gripper_; }
  Camera& camera() override { return camera_; }
  const Truth* truth() const override { return &truth_; }
  void Score(const PickCycleResult& cycle, const ScoreConfig& config, TrialResult& out) override {
    out.outcome = ScoreOutcome(cycle, world_, config, out);
    if (recorder_) recorder_->Finish(cycle, out);
  }
  void EnableRecording() override {
    std::mt19937_64 light_rng = DeriveRng(seed_, RngStream::kLights);
    recorder_ = std::make_unique<TrialRecorder>(world_, renderer_, VaryLights(world_.state().scene().scenario(), light_rng));
    world_.observer = [this](const char* event) { recorder_->Observe(event); };
  }

 private:
  Renderer& renderer_;
  std::uint64_t seed_;
  SimWorld world_;
  SimArm arm_;
  SimGripper gripper_;
  SimCamera camera_;
  SimTruth truth_;
  std::unique_ptr<TrialRecorder> recorder_;
};

// The last scene an instance settled, for the next trial of the same seed (the other planners'
// trials of that scene: the campaign hands them to the worker that settled it). A restored
// state is the settled one bit for bit (SimSnapshot), so a trial's record does not depend on
// whether its scene was settled or restored; a seed whose scene did not settle fails again
// with the same error. One scene is kept: its mjData is the memory it costs.
class SettledScenes {
 public:
  // Brings `state` to the settled scene of `seed` (the target is chosen afterwards from what
  // the camera sees, sim/target_choice.h).
  void Prepare(SimState& state, std::uint64_t seed) {
    if (!last_ || last_->seed != seed) {
      last_.reset();
      Entry e;
      e.seed = seed;
      try {
        PlaceAndSettle(state, seed);
        e.snapshot = std::make_unique<SimSnapshot>(state);
      } catch (const SceneNotSettledError& err) {
        e.error = err.what();
      } catch (const SimUnstableError& err) {
        e.error = err.what();
        e.unstable = true;
      }
      last_ = std::move(e);
    } else if (last_->snapshot) {
      state.Restore(*last_->snapshot);
    }
    if (!last_->snapshot) {
      if (last_->unstable) throw SimUnstableError(last_->error);
      throw SceneNotSettledError(last_->error);
    }
  }
  void Clear() { last_.reset(); }

 private:
  struct Entry {
    std::uint64_t seed = 0;
    std::unique_ptr<SimSnapshot> snapshot;  // null when the scene did not settle
    std::string error;
    bool unstable = false;
  };
  std::optional<Entry> last_;
};

class SimSceneSession : public SceneSession {
 public:
  SimSceneSession(std::shared_ptr<const SimScene> scene, Renderer& renderer, std::uint64_t seed,
                  SettledScenes& settled)
      : scene_(scene), state_(scene), renderer_(renderer) {
    const double wall0 = WallSeconds();
    settled.Prepare(state_, seed);
    in_bin_.assign(scene_->objects().size(), true);
    std::vector<int> all(in_bin_.size());
    for (std::size_t i = 0; i < all.size(); ++i) all[i] = static_cast<int>(i);
    first_target_ = ChooseTarget(state_, renderer_, seed, all);
    prepare_wall_s_ = WallSeconds() - wall0;
  }
  std::string FirstTarget() const override { return first_target_; }
  std::vector<std::string> ObjectsInBin() const override {
    std::vector<std::string> names;
    for (std::size_t i = 0; i < in_bin_.size(); ++i)
      if (in_bin_[i]) names.push_back(scene_->objects()[i].name);
    return names;
  }
  std::vector<std::string> VisibleObjects() const override {
    const double need = scene_->scenario().target.min_visible;
    const std::vector<ObjectVisibility> vis = MeasureVisibility(state_, renderer_);
    std::vector<std::string> names;
    for (std::size_t i = 0; i < in_bin_.size(); ++i)
      if (in_bin_[i] && vis[i].fraction + 1e-12 >= need) names.push_back(scene_->objects()[i].name);
    return names;
  }
  double prepare_wall_s() const override { return prepare_wall_s_; }
  std::unique_ptr<PickSession> BeginPick(const std::string& target, std::uint64_t seed) override {
    const int index = scene_->ObjectIndex(target);
    if (index < 0) throw InputError("no object named '" + target + "' in scenario " + scene_->scenario().name);
    return std::make_unique<SimPickSession>(state_, index, renderer_, seed);
  }
  std::string EndPick(const TrialResult& pick) override {
    const int target = scene_->ObjectIndex(pick.target);
    if (pick.outcome == "success") {
      ParkObject(target);
      in_bin_[target] = false;
    }
    try {
      SettleBetweenPicks();
      // Objects pushed or dropped out of the bin are gone from the round (not cleared).
      for (std::size_t i = 0; i < in_bin_.size(); ++i)
        if (in_bin_[i] && !scene_->bin().Contains(state_.ObjectPose(static_cast<int>(i)).translation(), 0.01)) {
          in_bin_[i] = false;
          ParkObject(static_cast<int>(i));
        }
    } catch (const SimUnstableError& e) {
      return std::string("settling after the pick: ") + e.what();
    }
    return "";
  }

 private:
  // Removes object i from the scene: at rest on the floor far behind the robot, where neither
  // the arm nor the wrist camera reaches, each at its own place.
  void ParkObject(int i) {
    const SceneObject& o = scene_->objects()[i];
    double lowest = 0;
    for (const auto& p : o.hull_points) lowest = std::min(lowest, p.z());
    // Behind the robot in the base frame, resting on the target bin's floor plane: that plane
    // is infinite for MuJoCo (objects only touch it), so an object parked below its height
    // starts deep inside it and is shot up, and then counts as pushed during the next pick.
    Eigen::Isometry3d X_WO = scene_->X_WB() * Eigen::Translation3d(-3.0, -3.0 + 0.4 * i, 0.0);
    X_WO.linear().setIdentity();
    X_WO.translation().z() = scene_->bin().X_WN.translation().z() - lowest + 0.001;
    state_.SetObjectPose(i, X_WO);
    mj_forward(state_.model(), state_.data());
  }
  // Between two picks of a round: the robot back at its observe pose with the gripper open,
  // then the objects left in the bin settle (until at rest, at most placement.settle_time; a
  // scene that does not rest in time is picked from as it is).
  void SettleBetweenPicks() {
    const PlacementConfig& pl = scene_->scenario().placement;
    state_.TeleportArm(scene_->observe_q());
    state_.gripper().Command(kRg2MaxOpening, kRg2MinForce);
    const double t0 = state_.time();
    double rest_since = -1;
    while (state_.time() - t0 < pl.settle_time) {
      state_.Step(1);
      if (state_.time() - t0 >= pl.sleep_after - 1e-9) DampSlowObjects(state_, pl, in_bin_);
      bool rest = true;
      for (std::size_t i = 0; i < in_bin_.size() && rest; ++i)
        rest = !in_bin_[i] || ObjectAtRest(state_, static_cast<int>(i), pl);
      if (!rest) rest_since = -1;
      else if (rest_since < 0) rest_since = state_.time();
      if (rest_since >= 0 && state_.time() - rest_since >= pl.rest_duration - 1e-9) break;
    }
  }

  std::shared_ptr<const SimScene> scene_;
  SimState state_;
  Renderer& renderer_;
  std::string first_target_;
  std::vector<bool> in_bin_;
  double prepare_wall_s_ = 0;
};

class SimBackendInstance : public BackendInstance {
 public:
  explicit SimBackendInstance(const Scenario& scenario)
      : scenario_(scenario), scene_(SimScene::Build(scenario)), renderer_(std::make_unique<Renderer>(*scene_)),
        objects_key_(ObjectsKey(scenario)) {}
  const PickCell& cell() const override { return scene_->cell(); }
  // A scenario that draws from a library has other objects in each scene: its scene is built
  // again when the seed's objects differ from the last scene's (one scene session at a time).
  std::unique_ptr<SceneSession> StartScene(std::uint64_t seed) override {
    if (scenario_.object_list.HasDraws()) {
      const Scenario s = ScenarioForSeed(scenario_, seed);
      if (const std::string key = ObjectsKey(s); key != objects_key_) {
        renderer_.reset();
        settled_.Clear();
        scene_ = SimScene::Build(s);
        renderer_ = std::make_unique<Renderer>(*scene_);
        objects_key_ = key;
      }
    }
    return std::make_unique<SimSceneSession>(scene_, *renderer_, seed, settled_);
  }

 private:
  static std::string ObjectsKey(const Scenario& s) {
    nlohmann::json j = nlohmann::json::array();
    for (const auto& o : s.objects) j.push_back(ConfigToJson(o));
    return j.dump();
  }
  Scenario scenario_;
  std::shared_ptr<const SimScene> scene_;
  std::unique_ptr<Renderer> renderer_;
  std::string objects_key_;
  SettledScenes settled_;
};

class SimBackend : public Backend {
 public:
  std::string name() const override { return "sim"; }
  bool has_truth() const override { return true; }
  int max_parallel() const override { return 1 << 20; }
  nlohmann::json Versions() const override { return {{"mujoco_version", MujocoVersion()}}; }
  std::unique_ptr<BackendInstance> Open(const Scenario& scenario) const override {
    return std::make_unique<SimBackendInstance>(scenario);
  }
};

}  // namespace

std::string MujocoVersion() {
  const int v = mj_version();  // e.g. 222
  return std::to_string(v / 100) + "." + std::to_string(v / 10 % 10) + "." + std::to_string(v % 10);
}

std::shared_ptr<const Backend> MakeSimBackend() { return std::make_shared<SimBackend>(); }

}  // namespace pb

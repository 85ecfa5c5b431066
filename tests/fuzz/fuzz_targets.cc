#include "tests/fuzz/fuzz_targets.h"

#include <assimp/postprocess.h>
#include <assimp/scene.h>

#include <cstring>
#include <fstream>
#include <typeinfo>

#include "drivers/emulators/urscript_interpreter.h"
#include "drivers/ur/dashboard_client.h"
#include "drivers/ur/rtde_protocol.h"
#include "pipeline/campaign/run_checks.h"
#include "pipeline/campaign/scenario.h"
#include "pipeline/campaign/suite.h"
#include "pipeline/campaign/trial.h"
#include "pipeline/campaign/worker_guard.h"
#include "pipeline/core/camera_info.h"
#include "pipeline/core/check.h"
#include "pipeline/core/config.h"
#include "pipeline/core/json_input.h"
#include "pipeline/perception/box_file_detector.h"
#include "pipeline/perception/gmm.h"
#include "pipeline/perception/histogram_detector.h"
#include "pipeline/pick/cell_file.h"
#include "pipeline/results/results.h"
#include "sim/mesh_file.h"
#include "sim/perception_eval.h"
#include "tests/test_data.h"

namespace pb::fuzz {

namespace {

std::string Text(const std::uint8_t* data, std::size_t size) { return std::string(reinterpret_cast<const char*>(data), size); }

// Parsers that read a path get the input as a file in this process's scratch folder.
const std::filesystem::path& InputDir() {
  static const std::filesystem::path dir = testing::ScratchDir("fuzz_inputs");
  return dir;
}

// A folder in the scratch folder that holds the repository's scenarios/ as links, so that a
// suite or a perception suite written there finds the scenario, library and mesh files it
// names, as it would in scenarios/ (the inputs never go into the source tree).
const std::filesystem::path& ScenariosDir() {
  static const std::filesystem::path dir = [] {
    const std::filesystem::path d = InputDir() / "scenarios";
    std::filesystem::create_directories(d);
    for (const auto& e : std::filesystem::directory_iterator(std::filesystem::path(PICKBENCH_SOURCE_DIR) / "scenarios"))
      std::filesystem::create_symlink(e.path(), d / e.path().filename());
    return d;
  }();
  return dir;
}

std::filesystem::path AsFile(const std::uint8_t* data, std::size_t size, const std::string& name,
                             const std::filesystem::path& dir = InputDir()) {
  const std::filesystem::path file = dir / name;
  std::ofstream(file, std::ios::binary | std::ios::trunc).write(reinterpret_cast<const char*>(data),
                                                                static_cast<std::streamsize>(size));
  return file;
}

// The run of the kept records (tests/data/fuzz/records/seed_run.jsonl), for the record checks.
const nlohmann::json& KnownRun() {
  static const nlohmann::json run = nlohmann::json::parse(R"({
    "seed": 1, "planners": ["oracle"], "tasks_all_shards": 3, "backend": "sim",
    "scenarios": [{"name": "fast_box", "file": "fast_box.yaml", "trials": 2, "declutter": false, "min_success": null},
                  {"name": "clutter_declutter", "file": "scenarios/clutter_declutter.yaml", "trials": 1,
                   "declutter": true, "min_success": null}],
    "shard": {"index": 1, "count": 1}})");
  return run;
}

Outcome ScenarioTarget(const std::uint8_t* data, std::size_t size) {
  try {
    const Scenario sc = ParseScenario(Text(data, size), InputDir() / "scenario.yaml");
    const TrialConfig cfg = TrialConfigFor(sc);
    TaskTimeLimitFor(sc, cfg.pick);
    MakePickCell(sc.cell, sc.Where("camera.observe"));
    return Outcome::kAccepted;
  } catch (...) {
    return Classify();
  }
}

Outcome CellTarget(const std::uint8_t* data, std::size_t size) {
  try {
    const CellConfig cell = LoadCell(AsFile(data, size, "cell.yaml"));
    MakePickCell(cell);
    return Outcome::kAccepted;
  } catch (...) {
    return Classify();
  }
}

Outcome SuiteTarget(const std::uint8_t* data, std::size_t size) {
  try {
    ParseSuite(Text(data, size), ScenariosDir() / "fuzz_suite.yaml");
    return Outcome::kAccepted;
  } catch (...) {
    return Classify();
  }
}

Outcome PerceptionSuiteTarget(const std::uint8_t* data, std::size_t size) {
  try {
    LoadPerceptionSuite(AsFile(data, size, "fuzz_perception_suite.yaml", ScenariosDir()));
    return Outcome::kAccepted;
  } catch (...) {
    return Classify();
  }
}

Outcome CameraInfoTarget(const std::uint8_t* data, std::size_t size) {
  try {
    std::string name;
    ReadCameraInfoYaml(AsFile(data, size, "camera_info.yaml"), &name);
    return Outcome::kAccepted;
  } catch (...) {
    return Classify();
  }
}

// trials.jsonl: the lines, each record, each against a known run, and the summary of them all.
Outcome RecordsTarget(const std::uint8_t* data, std::size_t size) {
  try {
    const JsonlRead read = ParseTrialsJsonl(Text(data, size), "trials.jsonl", true);
    bool of_run = true;
    for (std::size_t i = 0; i < read.records.size(); ++i) {
      ParseTrialRecord(read.records[i], "record");
      try {
        CheckRecordAgainstRun(read.records[i], KnownRun(), "record");
      } catch (const InputError&) {
        of_run = false;
      }
    }
    const Summary s = Summarize(read.records, SuccessThresholds{});
    SummaryToJson(s).dump();
    SummaryMarkdown(s);
    JUnitXml(s);
    return of_run ? Outcome::kAccepted : Outcome::kBadInput;
  } catch (...) {
    return Classify();
  }
}

Outcome RunJsonTarget(const std::uint8_t* data, std::size_t size) {
  try {
    const nlohmann::json run = ParseJsonInput(Text(data, size), "run.json");
    CheckRunJson(run, "run.json");
    // The record of the run's first task.
    const nlohmann::json& first = run["scenarios"][0];
    const std::string name = first["name"].get<std::string>();
    const nlohmann::json record = {{"scenario", name}, {"planner", run["planners"][0]}, {"trial", 0},
                                   {"seed", TrialSeed(run["seed"].get<std::uint64_t>(), name, 0)},
                                   {"target_shape", "box"}, {"outcome", "success"}, {"clutter", false},
                                   {"declutter", first["declutter"]}, {"image", nullptr}};
    CheckRecordAgainstRun(record, run, "record");
    return Outcome::kAccepted;
  } catch (...) {
    return Classify();
  }
}

// GMM, histogram and box files by the first byte.
Outcome ModelFilesTarget(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return Outcome::kBadInput;
  try {
    const std::filesystem::path file = AsFile(data + 1, size - 1, "model.json");
    switch (data[0] % 3) {
      case 0: GmmModelSet::Load(file); break;
      case 1: HistogramDetectorModel::Load(file); break;
      default: {
        BoxFileDetector detector(file);
        RgbdFrame frame;
        frame.depth = cv::Mat(48, 64, CV_32FC1, cv::Scalar(1.0f));
        frame.rgb = cv::Mat(48, 64, CV_8UC3, cv::Scalar(0, 0, 0));
        std::mt19937_64 rng(1);
        detector.Detect(frame, "box", rng);
      }
    }
    return Outcome::kAccepted;
  } catch (...) {
    return Classify();
  }
}

volatile double g_sink = 0;

// A mesh file as assimp and sim/mesh_file.h read it (format by the first byte), then every
// face as the scene reads it.
Outcome MeshTarget(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return Outcome::kBadInput;
  static const char* kNames[] = {"m.obj", "m.stl", "m.ply"};
  try {
    const MeshFile mesh = ParseMeshBytes(std::string_view(reinterpret_cast<const char*>(data + 1), size - 1),
                                         kNames[data[0] % 3], "fuzz",
                                         aiProcess_Triangulate | aiProcess_JoinIdenticalVertices |
                                             aiProcess_PreTransformVertices);
    double sum = 0;
    const aiScene* s = mesh.scene();
    for (unsigned m = 0; m < s->mNumMeshes; ++m)
      for (unsigned f = 0; f < s->mMeshes[m]->mNumFaces; ++f)
        for (unsigned k = 0; k < s->mMeshes[m]->mFaces[f].mNumIndices; ++k)
          sum += s->mMeshes[m]->mVertices[s->mMeshes[m]->mFaces[f].mIndices[k]].x;
    g_sink = sum;  // every vertex a face names was read
    return Outcome::kAccepted;
  } catch (...) {
    return Classify();
  }
}

// The RTDE byte stream: split in chunks sized by the first byte, every decoder on every message.
Outcome RtdeTarget(const std::uint8_t* data, std::size_t size) {
  using namespace pb::rtde;
  if (size == 0) return Outcome::kBadInput;
  const std::size_t chunk = 1 + data[0] % 64;
  const Recipe recipe(1, {"t", "q", "mode", "bits", "flag"},
                      {FieldType::kDouble, FieldType::kVector6d, FieldType::kInt32, FieldType::kUint32,
                       FieldType::kBool});
  bool refused = false;
  try {
    MessageSplitter splitter(1024);
    for (std::size_t pos = 1; pos < size; pos += chunk) {
      splitter.Feed(data + pos, std::min(chunk, size - pos));
      while (auto m = splitter.Next()) {
        auto attempt = [&](auto&& f) {
          try {
            f();
          } catch (const ProtocolError&) {
            refused = true;
          }
        };
        attempt([&] { DecodeRequestProtocolVersion(*m); });
        attempt([&] { DecodeEmptyRequest(*m, m->type); });
        attempt([&] { DecodeSetupOutputs(*m); });
        attempt([&] { DecodeSetupInputs(*m); });
        attempt([&] { DecodeAccepted(*m, m->type); });
        attempt([&] { DecodeControllerVersion(*m); });
        attempt([&] { DecodeSetupReply(*m, MessageType::kSetupOutputs); });
        attempt([&] { DecodeSetupReply(*m, MessageType::kSetupInputs); });
        attempt([&] { DecodeTextMessage(*m); });
        attempt([&] { recipe.Unpack(DecodeDataPackage(*m)); });
        attempt([&] { Encode(*m); });
      }
    }
    return refused ? Outcome::kBadInput : Outcome::kAccepted;
  } catch (...) {
    return Classify();
  }
}

Outcome DashboardTarget(const std::uint8_t* data, std::size_t size) {
  const std::string reply = Text(data, size);
  int accepted = 0;
  for (auto parse : {+[](const std::string& r) { ParseRobotModeReply(r); },
                     +[](const std::string& r) { ParseSafetyModeReply(r); },
                     +[](const std::string& r) { ParseProgramStateReply(r); },
                     +[](const std::string& r) { ParseRunningReply(r); }}) {
    try {
      parse(reply);
      ++accepted;
    } catch (...) {
      Classify();
    }
  }
  return accepted ? Outcome::kAccepted : Outcome::kBadInput;
}

// A URScript host that answers every call with 0 and ends the program after a bounded number
// of statements (the emulator's watchdog does the same for a program without motions).
class BoundedHost : public urscript::ScriptHost {
 public:
  urscript::Value Call(const std::string& name, const std::vector<urscript::Value>& args,
                       const urscript::KeywordArgs&, int line) override {
    if (name == "fail") throw urscript::ScriptError(line, "fail called");
    return args.empty() ? urscript::Value::Int(0) : args.front();
  }
  void BeforeStatement(int) override {
    if (++statements_ > 5000) throw urscript::ProgramKilled();
  }

 private:
  long statements_ = 0;
};

Outcome UrScriptTarget(const std::uint8_t* data, std::size_t size) {
  try {
    const std::string text = Text(data, size);
    for (std::size_t pos = 0; pos < text.size();) {
      const std::size_t nl = text.find('\n', pos);
      urscript::BlockDepthChange(text.substr(pos, nl == std::string::npos ? std::string::npos : nl - pos));
      pos = nl == std::string::npos ? text.size() : nl + 1;
    }
    const urscript::Program p = urscript::Program::Parse(text);
    BoundedHost host;
    try {
      p.Run(host);
    } catch (const urscript::ProgramKilled&) {
    }
    return Outcome::kAccepted;
  } catch (...) {
    return Classify();
  }
}

}  // namespace

Outcome Classify() {
  try {
    throw;
  } catch (const InputError&) {
    return Outcome::kBadInput;
  } catch (const IoError&) {
    return Outcome::kRunTimeError;
  } catch (const rtde::ProtocolError&) {
    return Outcome::kBadInput;
  } catch (const DashboardError&) {
    return Outcome::kBadInput;
  } catch (const urscript::ScriptError&) {
    return Outcome::kBadInput;
  } catch (const Finding&) {
    throw;
  } catch (const std::exception& e) {
    throw Finding{std::string("unexpected ") + typeid(e).name() + ": " + e.what()};
  } catch (...) {
    throw Finding{"an exception that is not a std::exception"};
  }
}

const std::vector<TargetInfo>& Targets() {
  static const std::vector<TargetInfo> targets = {
      {"scenario", ScenarioTarget},     {"cell", CellTarget},
      {"suite", SuiteTarget},           {"perception_suite", PerceptionSuiteTarget},
      {"camera_info", CameraInfoTarget}, {"records", RecordsTarget},
      {"run_json", RunJsonTarget},      {"model_files", ModelFilesTarget},
      {"mesh", MeshTarget},             {"rtde", RtdeTarget},
      {"dashboard", DashboardTarget},   {"urscript", UrScriptTarget},
  };
  return targets;
}

Target FindTarget(const std::string& name) {
  for (const auto& t : Targets())
    if (name == t.name) return t.run;
  return nullptr;
}

}  // namespace pb::fuzz

#include "sim/scene.h"

#include <assimp/cimport.h>
#include <assimp/postprocess.h>
#include <assimp/scene.h>
#include <spdlog/spdlog.h>
#include <tinyxml2.h>

#include <array>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <mutex>
#include <optional>
#include <set>
#include <opencv2/imgcodecs.hpp>
#include <sstream>

#include "pipeline/robot/cell_collision.h"
#include "pipeline/core/check.h"
#include "pipeline/core/pose.h"
#include "pipeline/robot/ur10_kinematics.h"
#include "pipeline/pick/cell_file.h"
#include "sim/contact_material.h"
#include "sim/mesh_file.h"
#include "sim/object_mesh.h"

namespace pb {

namespace {

// Collision bits (see the comment at the top of models/ur10.xml): the arm and gripper
// (contype 1) touch the environment and the objects; the environment (rack, floor,
// pedestal, contype 2) touches the robot and the objects; objects (contype 4) touch all.
constexpr int kEnvContype = 2, kEnvConaffinity = 1 | 4;
constexpr int kObjContype = 4, kObjConaffinity = 1 | 2 | 4 | 8;
// The target bin's floor is also an (infinite, hidden) plane that only objects touch:
// MuJoCo 2.2.2 makes one contact for a cylinder lying on a box, which lets it rock for
// ever, but several for a cylinder on a plane.
constexpr int kBinFloorContype = 8, kBinFloorConaffinity = 0;
// The target bin's floor board then touches the robot only, so that objects on the floor
// do not make every contact twice (board and plane).
constexpr int kTargetBoardContype = 16, kTargetBoardConaffinity = 1;
constexpr int kRobotContype = 1, kRobotConaffinity = 2 | 4;

// MuJoCo's contact (nconmax) and constraint-row (njmax) buffers: a base for the robot and
// the cell plus a share per object (see the <size> element below).
constexpr int kNconmaxBase = 60, kNconmaxPerObject = 12;
constexpr int kNjmaxBase = 250, kNjmaxPerObject = 50;

std::atomic<int> g_warning_count{0};

void MujocoWarning(const char* msg) {
  ++g_warning_count;
  spdlog::warn("MuJoCo: {}", msg);
}

// MuJoCo calls this on fatal errors and expects it not to return.
void MujocoError(const char* msg) { throw CheckError(std::string("MuJoCo error: ") + msg); }

std::string Num(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.9g", std::abs(v) < 1e-15 ? 0.0 : v);
  return buf;
}
std::string Vec(const Eigen::Vector3d& v) { return Num(v.x()) + " " + Num(v.y()) + " " + Num(v.z()); }
std::string Rgba(const Eigen::Vector3d& c, double a = 1.0) { return Vec(c) + " " + Num(a); }
std::string Quat(const Eigen::Matrix3d& R) {
  const Eigen::Quaterniond q(R);
  return Num(q.w()) + " " + Num(q.x()) + " " + Num(q.y()) + " " + Num(q.z());
}

using tinyxml2::XMLDocument;
using tinyxml2::XMLElement;
using tinyxml2::XMLNode;

XMLElement* Add(XMLNode* parent, const char* name,
                std::initializer_list<std::pair<const char*, std::string>> attrs = {}) {
  XMLElement* e = parent->GetDocument()->NewElement(name);
  for (const auto& [k, v] : attrs) e->SetAttribute(k, v.c_str());
  parent->InsertEndChild(e);
  return e;
}

XMLElement* Section(XMLElement* root, const char* name) {
  XMLElement* e = root->FirstChildElement(name);
  return e ? e : Add(root, name);
}

XMLElement* FindBody(XMLElement* parent, const char* name) {
  for (XMLElement* b = parent->FirstChildElement("body"); b; b = b->NextSiblingElement("body")) {
    const char* n = b->Attribute("name");
    if (n && std::strcmp(n, name) == 0) return b;
    if (XMLElement* f = FindBody(b, name)) return f;
  }
  return nullptr;
}

// Loads one of the shipped model files (standalone MJCF) for merging.
std::unique_ptr<XMLDocument> LoadModelFile(const std::filesystem::path& path) {
  auto doc = std::make_unique<XMLDocument>();
  if (doc->LoadFile(path.string().c_str()) != tinyxml2::XML_SUCCESS)
    throw InputError(path.string() + ": cannot read model file: " + doc->ErrorStr());
  XMLElement* root = doc->RootElement();
  if (!root || std::strcmp(root->Name(), "mujoco") != 0)
    throw InputError(path.string() + ": not an MJCF file (root element must be <mujoco>)");
  if (XMLElement* c = root->FirstChildElement("compiler")) {
    const char* angle = c->Attribute("angle");
    if (!angle || std::strcmp(angle, "radian") != 0)
      throw InputError(path.string() + ": <compiler angle> must be \"radian\" to be merged");
  }
  return doc;
}

// Copies the children of the sections that merge by concatenation into the scene.
void MergeSections(XMLElement* from_root, XMLElement* to_root) {
  for (const char* section : {"default", "asset", "tendon", "equality", "actuator", "sensor",
                              "contact"}) {
    XMLElement* from = from_root->FirstChildElement(section);
    if (!from) continue;
    XMLElement* to = Section(to_root, section);
    for (XMLElement* c = from->FirstChildElement(); c; c = c->NextSiblingElement())
      to->InsertEndChild(c->DeepClone(to_root->GetDocument()));
  }
}

XMLElement* TopBody(XMLElement* root, const char* name, const std::filesystem::path& file) {
  XMLElement* wb = root->FirstChildElement("worldbody");
  XMLElement* b = wb ? FindBody(wb, name) : nullptr;
  if (!b) throw InputError(file.string() + ": no body named '" + name + "'");
  return b;
}

// A striped texture as PNG bytes (MuJoCo's builtin textures have no stripes).
std::vector<unsigned char> StripesPng(const Eigen::Vector3d& c1, const Eigen::Vector3d& c2) {
  cv::Mat img(64, 64, CV_8UC3);
  for (int r = 0; r < 64; ++r)
    for (int c = 0; c < 64; ++c) {
      const Eigen::Vector3d& col = (c / 8) % 2 ? c2 : c1;
      img.at<cv::Vec3b>(r, c) = cv::Vec3b(cv::saturate_cast<uchar>(col.z() * 255),
                                          cv::saturate_cast<uchar>(col.y() * 255),
                                          cv::saturate_cast<uchar>(col.x() * 255));
    }
  std::vector<unsigned char> png;
  cv::imencode(".png", img, png);
  return png;
}

// Optical frame (z forward, y down) to MuJoCo camera frame (looks along -z, y up).
const Eigen::Matrix3d kOpticalToMujocoCam = Eigen::Vector3d(1, -1, -1).asDiagonal();

// Box geom helper for the rack: centre and half sizes in the rack frame.
XMLElement* RackBox(XMLElement* body, const std::string& name, const Eigen::Vector3d& centre,
                    const Eigen::Vector3d& half, const RackConfig& rk) {
  return Add(body, "geom",
             {{"name", name}, {"type", "box"}, {"pos", Vec(centre)}, {"size", Vec(half)},
              {"material", "rack_wood"}, {"friction", Num(rk.friction) + " 0.005 0.0001"},
              {"contype", std::to_string(kEnvContype)},
              {"conaffinity", std::to_string(kEnvConaffinity)}, {"group", "0"}});
}

// Where object i waits before it is placed (its qpos0): its own spot high above the floor
// behind the robot, apart from every other object and above the bin floor's infinite plane.
// All objects at one point made every pair a contact in the first mj_forward (n^2 / 2 of
// them: from about 30 objects more than the contact buffer holds).
Eigen::Vector3d ObjectParkingSpot(const SimScene& scene, std::size_t i) {
  Eigen::Vector3d p = scene.X_WB() * Eigen::Vector3d(-3.0, -3.0 + 0.5 * static_cast<double>(i), 0.0);
  p.z() = scene.bin().X_WN.translation().z() + 1.0;
  return p;
}

// The geoms of `m` that are only seen: no contact type or affinity, in no contact pair, named
// (an unnamed one cannot be found again in the text and stays).
std::set<std::string> DisplayOnlyGeoms(const mjModel* m) {
  std::vector<bool> paired(m->ngeom, false);
  for (int p = 0; p < m->npair; ++p) paired[m->pair_geom1[p]] = paired[m->pair_geom2[p]] = true;
  std::set<std::string> names;
  for (int g = 0; g < m->ngeom; ++g) {
    const char* name = m->names + m->name_geomadr[g];
    if (m->geom_contype[g] == 0 && m->geom_conaffinity[g] == 0 && !paired[g] && *name) names.insert(name);
  }
  return names;
}

// Removes the geoms named in `names` from `parent` and every body below it.
void RemoveGeoms(XMLElement* parent, const std::set<std::string>& names) {
  if (!parent) return;
  for (XMLElement* e = parent->FirstChildElement(); e;) {
    XMLElement* next = e->NextSiblingElement();
    const char* name = e->Attribute("name");
    if (std::strcmp(e->Name(), "geom") == 0 && name && names.count(name))
      parent->DeleteChild(e);
    else if (std::strcmp(e->Name(), "body") == 0)
      RemoveGeoms(e, names);
    e = next;
  }
}

// True when models a and b have the same bodies, joints, actuators, contact pairs and
// equality constraints with the same numbers: what mj_step reads but the geoms.
bool SameDynamics(const mjModel* a, const mjModel* b) {
  auto same = [](const auto* x, const auto* y, int n) { return n == 0 || std::memcmp(x, y, sizeof(*x) * n) == 0; };
  if (a->nq != b->nq || a->nv != b->nv || a->nu != b->nu || a->na != b->na || a->nbody != b->nbody ||
      a->njnt != b->njnt || a->npair != b->npair || a->nexclude != b->nexclude || a->neq != b->neq ||
      a->ntendon != b->ntendon || a->nsite != b->nsite || a->ncam != b->ncam || a->nlight != b->nlight ||
      a->nmocap != b->nmocap || a->nsensor != b->nsensor)
    return false;
  const int nb = a->nbody;
  return same(a->body_mass, b->body_mass, nb) && same(a->body_inertia, b->body_inertia, 3 * nb) &&
         same(a->body_ipos, b->body_ipos, 3 * nb) && same(a->body_iquat, b->body_iquat, 4 * nb) &&
         same(a->body_pos, b->body_pos, 3 * nb) && same(a->body_quat, b->body_quat, 4 * nb) &&
         same(a->body_parentid, b->body_parentid, nb) && same(a->body_weldid, b->body_weldid, nb) &&
         same(a->body_subtreemass, b->body_subtreemass, nb) && same(a->qpos0, b->qpos0, a->nq) &&
         same(a->dof_armature, b->dof_armature, a->nv) && same(a->dof_damping, b->dof_damping, a->nv) &&
         same(a->dof_invweight0, b->dof_invweight0, a->nv) && same(a->jnt_type, b->jnt_type, a->njnt) &&
         same(a->actuator_gainprm, b->actuator_gainprm, mjNGAIN * a->nu) &&
         same(a->actuator_biasprm, b->actuator_biasprm, mjNBIAS * a->nu) &&
         std::memcmp(&a->opt, &b->opt, sizeof a->opt) == 0 && a->stat.meaninertia == b->stat.meaninertia &&
         a->stat.meanmass == b->stat.meanmass && a->stat.extent == b->stat.extent;
}

}  // namespace

bool BinGeometry::Contains(const Eigen::Vector3d& p_W, double tol) const {
  const Eigen::Vector3d p = X_WN.inverse() * p_W;
  return std::abs(p.x()) <= interior.x() / 2 + tol && std::abs(p.y()) <= interior.y() / 2 + tol &&
         p.z() >= -tol && p.z() <= interior.z() + tol;
}

void InstallMujocoHandlers() {
  static std::once_flag once;
  std::call_once(once, [] {
    mju_user_warning = MujocoWarning;
    mju_user_error = MujocoError;
  });
}

int MujocoWarningCount() { return g_warning_count.load(); }

void ResetMujocoWarningCountForTest(int count) { g_warning_count = count; }

SimScene::~SimScene() {
  if (model_ && model_ != visual_model_) mj_deleteModel(model_);
  if (visual_model_) mj_deleteModel(visual_model_);
}

int SimScene::ObjectIndex(const std::string& name) const {
  for (std::size_t i = 0; i < objects_.size(); ++i)
    if (objects_[i].name == name) return static_cast<int>(i);
  return -1;
}

std::shared_ptr<const SimScene> SimScene::Build(const Scenario& sc, SceneGeoms geoms) {
  InstallMujocoHandlers();
  std::shared_ptr<SimScene> scene(new SimScene());
  scene->scenario_ = sc;
  // The cell as the pick cycle sees it; the scene is built from the same numbers.
  scene->cell_ = MakePickCell(sc.cell, sc.Where("camera.observe"));
  const CellConfig& cc = sc.cell;
  const std::filesystem::path models_dir(PICKBENCH_MODELS_DIR);

  XMLDocument doc;
  XMLElement* root = doc.NewElement("mujoco");
  root->SetAttribute("model", ("pickbench_" + sc.name).c_str());
  doc.InsertEndChild(root);
  Add(root, "compiler", {{"angle", "radian"}, {"autolimits", "true"}});
  const PhysicsConfig& ph = sc.physics;
  // Sparse constraint Jacobian: MuJoCo's "auto" picks dense below 60 dofs, but each free
  // object's rows touch only its own 6 dofs (and the arm's), and the solver's J'DJ products
  // then cost a third less: clutter (58 dofs) 150 -> 109 us per step at rest, 295 -> 200 us
  // while settling; single objects (16 dofs) the same. Same equations, only the linear algebra
  // differs.
  Add(root, "option",
      {{"timestep", Num(ph.timestep)}, {"integrator", ph.integrator}, {"cone", ph.cone},
       {"impratio", Num(ph.impratio)}, {"iterations", std::to_string(ph.iterations)},
       {"jacobian", "sparse"}, {"gravity", "0 0 -9.81"}});
  // Contact and constraint buffers sized by the number of objects. MuJoCo 2.2.2's mjData holds
  // dense njmax x njmax matrices (efc_AR and its column indices, 12 njmax^2 bytes), and every
  // new mjData and every reset clears all of it: the buffer is resident whether used or not
  // (150 rows per object made a 60-object bin 1.3 GB per worker). Measured peaks (maxuse_con /
  // maxuse_efc over settle and pick, reliability_figures and the oracle): 1 object 15 / 55,
  // 8 (clutter) 46 / 203, 9 (household) 51 / 213, 20 boxes 156 / 471, 20 cylinders 84 / 508,
  // 60 mixed 262 / 1196; these sizes leave 2.5 to 5 times that (60 objects: 3250 rows,
  // 127 MB). Scenario::objects is limited to kMaxObjects; a mesh object of several convex parts counts once per part (set below, once they are known). A full buffer would silently drop
  // contacts, so SimState::Step treats one as an error (the trial's sim_unstable).
  XMLElement* size_element = Add(root, "size");
  int n_obj = 0;
  // A fixed extent makes the depth buffer's near/far planes (znear, zfar * extent) the same
  // for every scene: 0.02 m to 10 m.
  Add(root, "statistic", {{"extent", "2"}, {"center", "0.5 0 0.8"}});
  XMLElement* visual = Add(root, "visual");
  Add(visual, "global",
      {{"offwidth", std::to_string(cc.camera.width)}, {"offheight", std::to_string(cc.camera.height)}});
  // No multisampling: colours of the segmentation pass must not blend across edges.
  Add(visual, "quality", {{"offsamples", "0"}, {"shadowsize", "2048"}});
  Add(visual, "map", {{"znear", "0.01"}, {"zfar", "5"}});
  Add(visual, "headlight",
      {{"ambient", Vec(Eigen::Vector3d::Constant(sc.light_variation.ambient))},
       {"diffuse", "0 0 0"}, {"specular", "0 0 0"}});

  XMLElement* asset = Add(root, "asset");
  Add(asset, "texture",
      {{"name", "floor_tex"}, {"type", "2d"}, {"builtin", "checker"}, {"rgb1", "0.35 0.36 0.38"},
       {"rgb2", "0.30 0.31 0.33"}, {"width", "256"}, {"height", "256"}});
  Add(asset, "material", {{"name", "floor_mat"}, {"texture", "floor_tex"}, {"texrepeat", "8 8"}});
  Add(asset, "material", {{"name", "rack_wood"}, {"rgba", Rgba(cc.rack.color)}, {"specular", "0.1"}});

  XMLElement* world = Add(root, "worldbody");
  Add(world, "geom",
      {{"name", "floor"}, {"type", "plane"}, {"size", "4 4 0.1"}, {"material", "floor_mat"},
       {"contype", std::to_string(kEnvContype)}, {"conaffinity", std::to_string(kEnvConaffinity)}});
  for (std::size_t i = 0; i < sc.lights.size(); ++i) {
    const LightConfig& l = sc.lights[i];
    Add(world, "light",
        {{"name", "light" + std::to_string(i)}, {"pos", Vec(l.pos)}, {"dir", Vec(l.dir)},
         {"diffuse", Vec(Eigen::Vector3d::Constant(l.diffuse))},
         {"specular", Vec(Eigen::Vector3d::Constant(l.specular))},
         {"directional", l.directional ? "true" : "false"},
         {"castshadow", l.castshadow ? "true" : "false"}});
  }

  // --- the robot: UR10 from models/ur10.xml on its base pose, RG2 on the flange ---
  scene->X_WB_ = scene->cell_.X_WB;
  const auto ur10_path = models_dir / "ur10.xml";
  const auto rg2_path = models_dir / "rg2.xml";
  auto ur10 = LoadModelFile(ur10_path);
  auto rg2 = LoadModelFile(rg2_path);
  MergeSections(ur10->RootElement(), root);
  MergeSections(rg2->RootElement(), root);
  if (const auto ped = MakePedestal(cc.robot))
    Add(world, "geom",
        {{"name", "pedestal"}, {"type", "cylinder"}, {"size", Num(ped->radius) + " " + Num(ped->half_height)},
         {"pos", Vec(ped->centre_W)}, {"rgba", "0.25 0.25 0.27 1"}, {"contype", std::to_string(kEnvContype)},
         {"conaffinity", std::to_string(kEnvConaffinity)}});
  XMLElement* robot_mount = Add(world, "body",
                                {{"name", "robot_mount"}, {"pos", Vec(scene->X_WB_.translation())},
                                 {"quat", Quat(scene->X_WB_.linear())}});
  XMLElement* ur10_base = TopBody(ur10->RootElement(), "ur10_base", ur10_path);
  XMLElement* ur10_copy = ur10_base->DeepClone(&doc)->ToElement();
  robot_mount->InsertEndChild(ur10_copy);
  XMLElement* flange = FindBody(robot_mount, "flange");
  if (!flange) throw InputError(ur10_path.string() + ": no body named 'flange'");
  XMLElement* rg2_base = TopBody(rg2->RootElement(), "rg2_base", rg2_path)->DeepClone(&doc)->ToElement();
  flange->InsertEndChild(rg2_base);
  // A tool extension: a tube from the flange along its z, the RG2 at its end (pipeline/robot/cell.h).
  if (const ToolExtensionConfig& ext = cc.gripper.extension; ext.length > 0) {
    Add(flange, "geom",
        {{"name", "tool_extension"}, {"type", "cylinder"}, {"fromto", "0 0 0 0 0 " + Num(ext.length)},
         {"size", Num(ext.radius)}, {"mass", Num(ext.mass)}, {"rgba", "0.55 0.56 0.58 1"},
         {"contype", std::to_string(kRobotContype)}, {"conaffinity", std::to_string(kRobotConaffinity)}});
    rg2_base->SetAttribute("pos", ("0 0 " + Num(ext.length)).c_str());
  }

  // Wrist camera: a Kinect-sized housing beside the gripper; the MuJoCo camera looks
  // along its -z, so the optical frame C (z forward, y down) is rotated by diag(1, -1, -1).
  scene->X_FC_ = scene->cell_.X_FC;
  const double fovy_deg =
      2.0 * std::atan(cc.camera.height / 2.0 / cc.camera.fy) * 180.0 / M_PI;
  XMLElement* cam_body = Add(flange, "body",
                             {{"name", "wrist_camera_body"}, {"pos", Vec(scene->X_FC_.translation())},
                              {"quat", Quat(scene->X_FC_.linear())}});
  // Housing behind the optical centre (z < 0 in C) so it never occludes the view.
  Add(cam_body, "geom",
      {{"name", "wrist_camera_housing"}, {"type", "box"}, {"size", Vec(cc.camera.housing.size / 2)},
       {"pos", Vec(cc.camera.housing.centre)}, {"rgba", "0.08 0.08 0.09 1"}, {"mass", Num(cc.camera.housing.mass)},
       {"contype", std::to_string(kRobotContype)}, {"conaffinity", std::to_string(kRobotConaffinity)}});
  Add(cam_body, "camera",
      {{"name", kWristCameraName}, {"pos", "0 0 0"}, {"quat", Quat(kOpticalToMujocoCam)},
       {"fovy", Num(fovy_deg)}});
  if (cc.camera.fixed) {
    const Eigen::Isometry3d X_WC = cc.camera.fixed->ToIsometry();
    Add(world, "camera",
        {{"name", kFixedCameraName}, {"pos", Vec(X_WC.translation())},
         {"quat", Quat(X_WC.linear() * kOpticalToMujocoCam)}, {"fovy", Num(fovy_deg)}});
  }

  // --- the rack: shelves, side walls, back, lips; bin frame of the target bin ---
  const RackConfig& rk = cc.rack;
  const RackGeometry rack_geometry = MakeRackGeometry(rk);
  const Eigen::Isometry3d& X_WR = rack_geometry.X_WR;
  XMLElement* rack = Add(world, "body",
                         {{"name", "rack"}, {"pos", Vec(X_WR.translation())},
                          {"quat", Quat(X_WR.linear())}});
  for (const CellBox& b : rack_geometry.boxes) {
    XMLElement* board = RackBox(rack, b.name, b.X_BO.translation(), b.half_extents, rk);
    if (b.name == "rack_shelf" + std::to_string(rk.target_row)) {
      board->SetAttribute("contype", kTargetBoardContype);
      board->SetAttribute("conaffinity", kTargetBoardConaffinity);
    }
  }
  {
    const Eigen::Vector3d floor_R = rack_geometry.p_RN;
    scene->bin_.X_WN = rack_geometry.X_WN;
    scene->bin_.interior = rack_geometry.interior;
    Add(rack, "geom",
        {{"name", "bin_floor_plane"}, {"type", "plane"},
         {"pos", Vec(floor_R)},
         {"size", Num(rk.bin_depth / 2) + " " + Num(rk.bin_width / 2) + " 0.01"},
         {"friction", Num(rk.friction) + " 0.005 0.0001"}, {"group", "3"},
         {"rgba", "0 0 0 0"}, {"contype", std::to_string(kBinFloorContype)},
         {"conaffinity", std::to_string(kBinFloorConaffinity)}});
  }

  // The recording camera of the trials' grasp strips (sim/trial_recorder.h): in front of the
  // target bin and to one side, level with the bin's opening, looking in under the bin above.
  {
    const Eigen::Vector3d eye = scene->bin_.X_WN * Eigen::Vector3d(-0.62, -0.34, 0.30);
    const Eigen::Vector3d at = scene->bin_.X_WN * Eigen::Vector3d(0.0, 0.0, 0.06);
    const Eigen::Vector3d z = (at - eye).normalized();
    const Eigen::Vector3d x = z.cross(Eigen::Vector3d::UnitZ()).normalized();
    Eigen::Matrix3d R_WC;
    R_WC << x, z.cross(x), z;  // optical frame: x right, y down, z forward
    Add(world, "camera", {{"name", kRecordCameraName}, {"pos", Vec(eye)}, {"quat", Quat(R_WC * kOpticalToMujocoCam)},
                          {"fovy", "55"}});
  }

  // --- the objects: one free body each ---
  for (std::size_t i = 0; i < sc.objects.size(); ++i) {
    const ObjectConfig& o = sc.objects[i];
    SceneObject so;
    so.name = o.name;
    so.shape = o.shape;
    so.mass = o.mass;
    std::string material = "mat_" + o.name;
    if (o.texture.type == TextureType::kChecker) {
      Add(asset, "texture",
          {{"name", "tex_" + o.name}, {"type", "2d"}, {"builtin", "checker"},
           {"rgb1", Vec(o.color)}, {"rgb2", Vec(o.texture.color2)}, {"width", "64"},
           {"height", "64"}});
    } else if (o.texture.type == TextureType::kStripes) {
      const std::string file = "textures/" + o.name + ".png";
      scene->files_[file] = StripesPng(o.color, o.texture.color2);
      Add(asset, "texture", {{"name", "tex_" + o.name}, {"type", "2d"}, {"file", file}});
    }
    // A mesh is read first: its texture may come from its own material.
    const std::string object_key = "objects[" + std::to_string(i) + "]";
    std::optional<ObjectMesh> om;
    if (o.shape == Shape::kMesh) om = ImportObjectMesh(o, sc.Where(object_key + ".mesh") + " (object '" + o.name + "')");
    if (o.texture.type == TextureType::kImage) {
      const std::string file = "textures/" + o.name + ".png";
      if (om) {
        scene->files_[file] = om->texture_png;
      } else {
        const cv::Mat img = cv::imread(o.texture.file.string(), cv::IMREAD_COLOR);
        if (img.empty()) throw InputError(sc.Where(object_key + ".texture.file") + ": cannot read " + o.texture.file.string());
        std::vector<unsigned char> png;
        cv::imencode(".png", img, png);
        scene->files_[file] = png;
      }
      Add(asset, "texture", {{"name", "tex_" + o.name}, {"type", "2d"}, {"file", file}});
    }
    if (o.texture.type == TextureType::kNone) {
      Add(asset, "material", {{"name", material}, {"rgba", Rgba(o.color)}, {"specular", "0.2"}});
    } else {
      const double rep = o.texture.type == TextureType::kImage && om ? 1.0 : o.texture.scale;
      Add(asset, "material",
          {{"name", material}, {"texture", "tex_" + o.name}, {"texrepeat", Num(rep) + " " + Num(rep)},
           {"specular", "0.2"}});
    }
    std::string type, size, mesh_name;
    switch (o.shape) {
      case Shape::kUnknown:
        throw InputError(sc.Where("objects[" + std::to_string(i) + "].shape") + ": object '" + o.name +
                         "' has no shape");
      case Shape::kBox:
        type = "box", size = Vec(o.size / 2);
        so.size = o.size;
        break;
      case Shape::kCylinder:
        type = "cylinder", size = Num(o.radius) + " " + Num(o.height / 2);
        so.radius = o.radius, so.height = o.height;
        so.size = {2 * o.radius, 2 * o.radius, o.height};
        break;
      case Shape::kSphere:
        type = "sphere", size = Num(o.radius);
        so.radius = o.radius;
        so.size = Eigen::Vector3d::Constant(2 * o.radius);
        break;
      case Shape::kMesh: {
        const std::string file = "meshes/" + o.name + "." + om->visual_ext;
        scene->files_[file] = om->visual;
        mesh_name = "mesh_" + o.name;
        Add(asset, "mesh", {{"name", mesh_name}, {"file", file}});
        for (std::size_t k = 0; k < om->parts.size(); ++k) {
          const std::string part = "meshes/" + o.name + "_c" + std::to_string(k) + ".stl";
          scene->files_[part] = ToBinaryStl(om->parts[k].vertices, om->parts[k].triangles);
          Add(asset, "mesh", {{"name", mesh_name + "_c" + std::to_string(k)}, {"file", part}});
        }
        type = "mesh";
        so.size = om->extent;
        // Now that the mesh size is known, check that it fits the bin.
        const double d = 2 * om->radius;
        const double room = std::min(rk.bin_width, rk.bin_depth);
        if (d > room || d > rk.bin_height)
          throw InputError(sc.Where(object_key + ".mesh") + ": mesh '" +
                           o.name + "' (bounding diameter " + Num(d) +
                           " m) does not fit in the bin (" + Num(rk.bin_depth) + " x " +
                           Num(rk.bin_width) + " x " + Num(rk.bin_height) + " m)");
        break;
      }
    }
    // Mass: given, or density x volume (a mesh's own volume when closed, else its parts').
    if (o.density) {
      const double volume = o.shape == Shape::kBox        ? o.size.prod()
                            : o.shape == Shape::kCylinder ? M_PI * o.radius * o.radius * o.height
                            : o.shape == Shape::kSphere   ? 4.0 / 3.0 * M_PI * std::pow(o.radius, 3)
                                                          : om->volume;
      so.mass = *o.density * volume;
      if (!(so.mass >= 0.001 && so.mass <= 10.0))
        throw InputError(sc.Where(object_key + ".density") + ": object '" + o.name + "' of " + Num(volume * 1e6) +
                         " cm^3 at " + Num(*o.density) + " kg/m^3 weighs " + Num(so.mass) +
                         " kg, outside [0.001, 10] kg");
    }
    XMLElement* body = Add(world, "body", {{"name", "obj_" + o.name}, {"pos", Vec(ObjectParkingSpot(*scene, i))}});
    Add(body, "freejoint", {{"name", "obj_" + o.name + "_joint"}});
    // Contact dimension (a contact takes the larger of its two geoms'; the pads' priority
    // makes theirs, 4, win on the fingers). Spheres, cylinders and meshes touch with one
    // point (MuJoCo 2.2.2 gives one contact for a cylinder on a box and for mesh pairs) and
    // need rolling and torsional friction (6) to come to rest; a box rests on a face or
    // edge with several contact points, whose sliding friction already resists rolling and
    // turning, so 3 is enough. Box-box contacts with 3 rather than 6 rows halve the solver's
    // cost while a cluttered bin settles (200 -> 100 us per step).
    const char* condim = o.shape == Shape::kBox ? "3" : "6";
    // Friction from the object's material or friction value (sim/contact_material.h): the
    // geom's for shelves and other objects, an explicit pair per pad for the grasp.
    ObjectFriction fr = ResolveObjectFriction(
        o.material, o.friction, o.friction_given,
        sc.Where("objects[" + std::to_string(i) + "]." + (o.material.empty() ? "friction" : "material")));
    if (o.friction_scale != 1.0) {  // a perturbed run: the scaled coefficient, capped at the pads as always
      fr.geom *= o.friction_scale;
      fr.pad = std::min(Rg2DatasheetFriction(), fr.geom);
    }
    const std::array<double, 5> pad_friction = PadPairFriction(fr.pad);
    std::string pad_friction_text;
    for (double f : pad_friction) {
      if (!pad_friction_text.empty()) pad_friction_text += ' ';
      pad_friction_text += Num(f);
    }
    // A primitive is one geom that is seen and collides. A mesh is a visual geom (no contacts,
    // no mass) and one colliding geom per convex part, hidden in group 3, the mass shared out by
    // the parts' volumes.
    std::vector<std::pair<std::string, std::string>> colliders;  // geom name, mesh asset ("" for primitives)
    if (o.shape == Shape::kMesh) {
      Add(body, "geom",
          {{"name", "obj_" + o.name}, {"type", "mesh"}, {"mesh", mesh_name}, {"material", material},
           {"mass", "0"}, {"contype", "0"}, {"conaffinity", "0"}, {"group", "0"}});
      for (std::size_t k = 0; k < om->parts.size(); ++k)
        colliders.emplace_back("obj_" + o.name + "_c" + std::to_string(k), mesh_name + "_c" + std::to_string(k));
      so.hull_points_override = om->parts.size() == 1 ? om->parts[0].vertices : ComputeConvexHull(om->vertices).vertices;
    } else {
      colliders.emplace_back("obj_" + o.name, "");
    }
    double parts_volume = 0;
    if (om)
      for (const auto& part : om->parts) parts_volume += part.volume;
    for (std::size_t k = 0; k < colliders.size(); ++k) {
      const auto& [geom_name, part_mesh] = colliders[k];
      const double mass = part_mesh.empty() ? so.mass : so.mass * om->parts[k].volume / parts_volume;
      XMLElement* g = Add(body, "geom",
                          {{"name", geom_name}, {"type", type}, {"material", material},
                           {"mass", Num(mass)}, {"friction", Num(fr.geom) + " 0.005 0.002"},
                           {"condim", condim}, {"solref", "0.004 1"}, {"solimp", "0.95 0.99 0.001"},
                           {"contype", std::to_string(kObjContype)},
                           {"conaffinity", std::to_string(kObjConaffinity)}, {"group", part_mesh.empty() ? "0" : "3"}});
      if (!part_mesh.empty()) g->SetAttribute("mesh", part_mesh.c_str());
      else g->SetAttribute("size", size.c_str());
      for (const char* pad : kRg2PadGeoms)
        Add(Section(root, "contact"), "pair",
            {{"geom1", pad}, {"geom2", geom_name}, {"condim", std::to_string(kPadPairCondim)},
             {"friction", pad_friction_text}, {"solref", kPadPairSolref}, {"solimp", kPadPairSolimp}});
      ++n_obj;
    }
    scene->objects_.push_back(std::move(so));
  }

  size_element->SetAttribute("nconmax", std::to_string(kNconmaxBase + kNconmaxPerObject * n_obj).c_str());
  size_element->SetAttribute("njmax", std::to_string(kNjmaxBase + kNjmaxPerObject * n_obj).c_str());

  tinyxml2::XMLPrinter printer;
  doc.Print(&printer);
  scene->xml_ = printer.CStr();

  // --- compile from a virtual file system: the XML and the generated files ---
  // nullptr and `error` set when MuJoCo refuses the text.
  auto compile = [&](const std::string& xml, std::string& error) -> mjModel* {
    auto vfs = std::make_unique<mjVFS>();
    mj_defaultVFS(vfs.get());
    auto add_file = [&](const std::string& name, const void* data, std::size_t size) {
      PB_CHECK(mj_makeEmptyFileVFS(vfs.get(), name.c_str(), static_cast<int>(size)) == 0,
               "cannot add " << name << " to the MuJoCo VFS");
      const int k = mj_findFileVFS(vfs.get(), name.c_str());
      std::memcpy(vfs->filedata[k], data, size);
    };
    add_file("scene.xml", xml.data(), xml.size());
    for (const auto& [name, bytes] : scene->files_) add_file(name, bytes.data(), bytes.size());
    char text[1024] = "";
    mjModel* model = mj_loadXML("scene.xml", vfs.get(), text, sizeof text);
    mj_deleteVFS(vfs.get());
    error = text;
    return model;
  };
  std::string error;
  scene->visual_model_ = compile(scene->xml_, error);
  if (!scene->visual_model_ && error.find("could not create mjData") != std::string::npos)
    throw InputError(sc.Where("objects") + ": MuJoCo cannot allocate the simulation buffers for " +
                     std::to_string(n_obj) + " objects (nconmax " +
                     std::to_string(kNconmaxBase + kNconmaxPerObject * n_obj) + ", njmax " +
                     std::to_string(kNjmaxBase + kNjmaxPerObject * n_obj) + "): out of memory? (" + error + ")");
  if (!scene->visual_model_)
    throw InputError(sc.file.string() + ": the assembled scene does not compile: " + error);
  // The physics model: the same scene without the geoms that are only seen (sim/scene.h).
  scene->model_ = scene->visual_model_;
  if (geoms == SceneGeoms::kPhysicsWithoutDisplayOnly) {
    const std::set<std::string> display_only = DisplayOnlyGeoms(scene->visual_model_);
    if (!display_only.empty()) {
      RemoveGeoms(doc.RootElement()->FirstChildElement("worldbody"), display_only);
      tinyxml2::XMLPrinter physics_printer;
      doc.Print(&physics_printer);
      std::string physics_error;
      mjModel* physics = compile(physics_printer.CStr(), physics_error);
      // Kept only when the two models simulate alike (same bodies, masses, inertias, joints,
      // actuators, pairs); else, say for a model file whose visual geoms carry mass, the scene
      // simulates the whole model as before.
      if (physics && SameDynamics(scene->visual_model_, physics))
        scene->model_ = physics;
      else if (physics)
        mj_deleteModel(physics);
    }
  }
  const mjModel* m = scene->model_;

  // --- ids the rest of the harness needs ---
  for (int j = 0; j < 6; ++j) {
    const int jid = mj_name2id(m, mjOBJ_JOINT, kUr10JointNames[j]);
    if (jid < 0) throw InputError(ur10_path.string() + ": no joint named " + kUr10JointNames[j]);
    scene->arm_qpos_adr_[j] = m->jnt_qposadr[jid];
    scene->arm_dof_adr_[j] = m->jnt_dofadr[jid];
    scene->arm_actuator_[j] = -1;
    for (int a = 0; a < m->nu; ++a)
      if (m->actuator_trntype[a] == mjTRN_JOINT && m->actuator_trnid[2 * a] == jid)
        scene->arm_actuator_[j] = a;
    if (scene->arm_actuator_[j] < 0)
      throw InputError(ur10_path.string() + ": no actuator drives " + kUr10JointNames[j]);
  }
  scene->flange_body_id_ = mj_name2id(m, mjOBJ_BODY, "flange");
  scene->wrist_camera_id_ = mj_name2id(m, mjOBJ_CAMERA, kWristCameraName);
  scene->fixed_camera_id_ = mj_name2id(m, mjOBJ_CAMERA, kFixedCameraName);
  scene->record_camera_id_ = mj_name2id(m, mjOBJ_CAMERA, kRecordCameraName);
  const mjModel* vm = scene->visual_model_;
  scene->geom_instance_.assign(m->ngeom, 0);
  scene->visual_geom_instance_.assign(vm->ngeom, 0);
  for (std::size_t i = 0; i < scene->objects_.size(); ++i) {
    SceneObject& so = scene->objects_[i];
    so.body_id = mj_name2id(m, mjOBJ_BODY, ("obj_" + so.name).c_str());
    so.geom_id = mj_name2id(vm, mjOBJ_GEOM, ("obj_" + so.name).c_str());
    const int jid = m->body_jntadr[so.body_id];
    so.qpos_adr = m->jnt_qposadr[jid];
    so.dof_adr = m->jnt_dofadr[jid];
    for (int g = 0; g < m->ngeom; ++g)
      if (m->geom_bodyid[g] == so.body_id) scene->geom_instance_[g] = static_cast<int>(i) + 1;
    for (int g = 0; g < vm->ngeom; ++g)
      if (vm->geom_bodyid[g] == so.body_id) scene->visual_geom_instance_[g] = static_cast<int>(i) + 1;
    // Surface points in the body frame: corners, rims, a sphere sampling or mesh vertices.
    const Eigen::Vector3d h = so.size / 2;
    switch (so.shape) {
      case Shape::kUnknown:
      case Shape::kBox:
        for (int k = 0; k < 8; ++k)
          so.hull_points.emplace_back(k & 1 ? h.x() : -h.x(), k & 2 ? h.y() : -h.y(), k & 4 ? h.z() : -h.z());
        break;
      case Shape::kCylinder:
        for (int k = 0; k < 360; ++k) {
          const double a = k * M_PI / 180;
          for (double z : {-h.z(), h.z()})
            so.hull_points.emplace_back(so.radius * std::cos(a), so.radius * std::sin(a), z);
        }
        break;
      case Shape::kSphere:
        // Fibonacci sphere: dense enough that the projected box is exact to ~0.1 px.
        for (int k = 0; k < 4000; ++k) {
          const double z = 1 - 2 * (k + 0.5) / 4000, rr = std::sqrt(1 - z * z);
          const double a = k * M_PI * (3 - std::sqrt(5.0));
          so.hull_points.emplace_back(so.radius * rr * std::cos(a), so.radius * rr * std::sin(a), so.radius * z);
        }
        break;
      case Shape::kMesh: {
        if (!so.hull_points_override.empty()) {
          so.hull_points = std::move(so.hull_points_override);
          break;
        }
        const int mid = vm->geom_dataid[so.geom_id];
        const Eigen::Vector3d gp(vm->geom_pos[3 * so.geom_id], vm->geom_pos[3 * so.geom_id + 1],
                                 vm->geom_pos[3 * so.geom_id + 2]);
        const Eigen::Quaterniond gq(vm->geom_quat[4 * so.geom_id], vm->geom_quat[4 * so.geom_id + 1],
                                    vm->geom_quat[4 * so.geom_id + 2], vm->geom_quat[4 * so.geom_id + 3]);
        for (int v = 0; v < vm->mesh_vertnum[mid]; ++v) {
          const float* p = vm->mesh_vert + 3 * (vm->mesh_vertadr[mid] + v);
          so.hull_points.push_back(gp + gq * Eigen::Vector3d(p[0], p[1], p[2]));
        }
        break;
      }
    }
    for (const auto& p : so.hull_points) so.bounding_radius = std::max(so.bounding_radius, p.norm());
    so.hull_points_shared = std::make_shared<const std::vector<Eigen::Vector3d>>(so.hull_points);
  }

  return scene;
}

}  // namespace pb

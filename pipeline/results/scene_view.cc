#include "pipeline/results/scene_view.h"

#include <cstdio>
#include <cstdlib>

#include "pipeline/core/check.h"
#include "pipeline/core/file_io.h"

namespace pb {

std::optional<std::filesystem::path> FindThreeJs() {
  std::vector<std::filesystem::path> candidates;
  if (const char* env = std::getenv("PICKBENCH_THREE_JS")) candidates.emplace_back(env);
  const std::filesystem::path rel = std::filesystem::path("node_modules") / "three" / "build" / "three.min.js";
  candidates.push_back(std::filesystem::path(PICKBENCH_SOURCE_WEB_DIR) / rel);
  candidates.push_back(std::filesystem::path(PICKBENCH_BINARY_WEB_DIR) / rel);
  if (const char* home = std::getenv("HOME")) candidates.push_back(std::filesystem::path(home) / ".cache/pickbench/web" / rel);
  for (const auto& c : candidates) {
    std::error_code ec;
    if (std::filesystem::is_regular_file(c, ec)) return c;
  }
  return std::nullopt;
}

std::filesystem::path RequireThreeJs() {
  if (auto p = FindThreeJs()) return *p;
  throw IoError(std::string("three.js not found (looked in ") + PICKBENCH_SOURCE_WEB_DIR +
                "/node_modules/three/build/three.min.js and beside the build); tools/setup installs it with "
                "npm (npm install --prefix build/web three@0.158.0), or set PICKBENCH_THREE_JS");
}

namespace {

// Text inside <script>: a "</" would end the element.
std::string ScriptSafe(std::string s) {
  for (std::size_t i = 0; (i = s.find("</", i)) != std::string::npos; i += 3) s.replace(i, 2, "<\\/");
  return s;
}

std::string Html(const std::string& s) {
  std::string o;
  for (char c : s) {
    if (c == '<') o += "&lt;";
    else if (c == '>') o += "&gt;";
    else if (c == '&') o += "&amp;";
    else o += c;
  }
  return o;
}

constexpr const char* kViewerJs = R"JS(
(function () {
  const D = VIEW;
  const G = D.geometry;
  const W = document.documentElement.clientWidth || window.innerWidth, H = document.documentElement.clientHeight || window.innerHeight;
  const renderer = new THREE.WebGLRenderer({antialias: true, preserveDrawingBuffer: true});
  renderer.setPixelRatio(1);
  renderer.setSize(W, H);
  document.body.appendChild(renderer.domElement);
  const scene = new THREE.Scene();
  scene.background = new THREE.Color(0xeef0f3);
  scene.add(new THREE.HemisphereLight(0xffffff, 0x707070, 1.6));
  const sun = new THREE.DirectionalLight(0xffffff, 1.4);
  sun.position.set(0.3, -1.0, 2.0);
  scene.add(sun);
  const camera = new THREE.PerspectiveCamera(40, W / H, 0.01, 30);
  camera.up.set(0, 0, 1);
  const target = new THREE.Vector3(...G.look_at);
  const eye = new THREE.Vector3(...G.eye);
  let off = eye.clone().sub(target);
  let dist = off.length(), az = Math.atan2(off.y, off.x), el = Math.asin(off.z / dist);
  function place() {
    camera.position.set(target.x + dist * Math.cos(el) * Math.cos(az), target.y + dist * Math.cos(el) * Math.sin(az),
                        target.z + dist * Math.sin(el));
    camera.lookAt(target);
  }
  place();
  let drag = null;
  renderer.domElement.addEventListener('mousedown', e => { drag = [e.clientX, e.clientY]; });
  window.addEventListener('mouseup', () => { drag = null; });
  window.addEventListener('mousemove', e => {
    if (!drag) return;
    az -= (e.clientX - drag[0]) * 0.008; el = Math.max(-1.4, Math.min(1.5, el + (e.clientY - drag[1]) * 0.008));
    drag = [e.clientX, e.clientY]; place(); draw();
  });
  renderer.domElement.addEventListener('wheel', e => { dist *= e.deltaY > 0 ? 1.1 : 0.9; place(); draw(); e.preventDefault(); });

  const q = a => new THREE.Quaternion(a[1], a[2], a[3], a[0]);  // MuJoCo (w, x, y, z)
  const bodies = G.bodies.map(b => { const g = new THREE.Group(); g.position.set(...b.pos); g.quaternion.copy(q(b.quat)); scene.add(g); return g; });
  const yToZ = new THREE.Quaternion().setFromAxisAngle(new THREE.Vector3(1, 0, 0), Math.PI / 2);
  for (const g of G.geoms) {
    let geo = null, rot = null;
    const s = g.size;
    if (g.type === 'box') geo = new THREE.BoxGeometry(2 * s[0], 2 * s[1], 2 * s[2]);
    else if (g.type === 'sphere') geo = new THREE.SphereGeometry(s[0], 32, 16);
    else if (g.type === 'ellipsoid') { geo = new THREE.SphereGeometry(1, 24, 12); geo.scale(s[0], s[1], s[2]); }
    else if (g.type === 'cylinder') { geo = new THREE.CylinderGeometry(s[0], s[0], 2 * s[1], 32); rot = yToZ; }
    else if (g.type === 'capsule') { geo = new THREE.CapsuleGeometry(s[0], 2 * s[1], 8, 16); rot = yToZ; }
    else if (g.type === 'mesh') {
      geo = new THREE.BufferGeometry();
      geo.setAttribute('position', new THREE.Float32BufferAttribute(g.v, 3));
      geo.setIndex(g.f); geo.computeVertexNormals();
    } else if (g.type === 'plane') {
      const grid = new THREE.GridHelper(8, 40, 0x9aa0a6, 0xc8ccd0); grid.quaternion.copy(yToZ);
      grid.position.set(...g.pos); bodies[g.body].add(grid); continue;
    }
    if (!geo) continue;
    const mat = new THREE.MeshStandardMaterial({color: new THREE.Color(g.rgba[0], g.rgba[1], g.rgba[2]), roughness: 0.8,
                                                metalness: 0.05, transparent: g.rgba[3] < 1, opacity: g.rgba[3],
                                                side: THREE.DoubleSide});
    const mesh = new THREE.Mesh(geo, mat);
    mesh.position.set(...g.pos);
    mesh.quaternion.copy(q(g.quat));
    if (rot) mesh.quaternion.multiply(rot);
    mesh.userData.instance = g.instance;
    bodies[g.body].add(mesh);
  }
  // The captured cloud.
  let cloud = null;
  if (D.cloud && D.cloud.p.length) {
    const geo = new THREE.BufferGeometry();
    geo.setAttribute('position', new THREE.Float32BufferAttribute(D.cloud.p, 3));
    geo.setAttribute('color', new THREE.Float32BufferAttribute(D.cloud.c.map(v => v / 255), 3));
    cloud = new THREE.Points(geo, new THREE.PointsMaterial({size: 0.005, vertexColors: true}));
    scene.add(cloud);
  }
  // Handles: the approach arrow ends at the tool centre; the pads at the handle's width.
  const handles = new THREE.Group();
  for (const h of D.handles) {
    const col = h.chosen ? 0x16a34a : 0x06b6d4;
    const g = new THREE.Group();
    g.position.set(...h.pos); g.quaternion.copy(q(h.quat));
    g.add(new THREE.ArrowHelper(new THREE.Vector3(0, 0, 1), new THREE.Vector3(0, 0, -0.1), 0.1, col, 0.025, 0.012));
    for (const side of [-1, 1]) {
      const pad = new THREE.Mesh(new THREE.BoxGeometry(0.02, 0.006, 0.03), new THREE.MeshBasicMaterial({color: col}));
      pad.position.set(0, side * (h.width / 2 + 0.003), 0); g.add(pad);
    }
    handles.add(g);
  }
  scene.add(handles);
  // Motion: the moving bodies' poses per frame; the target's path as a line.
  const F = D.frames || [];
  const moving = G.moving;
  const slider = document.getElementById('t'), label = document.getElementById('tl');
  slider.max = Math.max(0, F.length - 1);
  slider.value = slider.max;
  const ti = D.info.target_body;
  if (ti !== undefined && ti >= 0 && F.length > 1) {
    const k = moving.indexOf(ti);
    if (k >= 0) {
      const pts = F.map(f => new THREE.Vector3(f.p[7 * k], f.p[7 * k + 1], f.p[7 * k + 2]));
      scene.add(new THREE.Line(new THREE.BufferGeometry().setFromPoints(pts), new THREE.LineBasicMaterial({color: 0xdc2626})));
    }
  }
  function show(i) {
    if (!F.length) return;
    const f = F[i];
    moving.forEach((b, k) => { bodies[b].position.set(f.p[7 * k], f.p[7 * k + 1], f.p[7 * k + 2]);
                               bodies[b].quaternion.copy(q(f.p.slice(7 * k + 3, 7 * k + 7))); });
    label.textContent = 't = ' + f.t.toFixed(2) + ' s (' + (i + 1) + '/' + F.length + ')';
  }
  function draw() { renderer.render(scene, camera); }
  window.addEventListener('resize', () => {
    const w = document.documentElement.clientWidth, h = document.documentElement.clientHeight;
    renderer.setSize(w, h); camera.aspect = w / h; camera.updateProjectionMatrix(); draw();
  });
  slider.addEventListener('input', () => { show(+slider.value); draw(); });
  document.getElementById('cloud').addEventListener('change', e => { if (cloud) cloud.visible = e.target.checked; draw(); });
  document.getElementById('handles').addEventListener('change', e => { handles.visible = e.target.checked; draw(); });
  let timer = null;
  document.getElementById('play').addEventListener('click', () => {
    if (timer) { clearInterval(timer); timer = null; return; }
    if (+slider.value >= F.length - 1) slider.value = 0;
    timer = setInterval(() => { const i = +slider.value + 1; if (i >= F.length) { clearInterval(timer); timer = null; return; }
                                slider.value = i; show(i); draw(); }, 50);
  });
  // The first frame shows the settled bin as the camera captured it; a trial opens at its end.
  show(+slider.value);
  draw();
  document.title += ' (ready)';
})();
)JS";

}  // namespace

std::string SceneViewHtml(const nlohmann::json& view, const std::string& three_js) {
  const nlohmann::json info = view.value("info", nlohmann::json::object());
  const std::string title = info.value("title", std::string("pickbench view"));
  std::string sub;
  if (!info.value("target", std::string()).empty()) sub += " target " + info.value("target", std::string());
  if (!info.value("outcome", std::string()).empty()) sub += ": " + info.value("outcome", std::string());
  std::string h;
  h += "<!doctype html>\n<html><head><meta charset=\"utf-8\"><title>" + Html(title) + "</title>\n";
  h += "<style>html,body{margin:0;height:100%;overflow:hidden;font:13px sans-serif}#ui{position:absolute;top:0;left:0;right:0;"
       "padding:6px 10px;background:rgba(255,255,255,.85);display:flex;gap:14px;align-items:center}"
       "#t{flex:1}</style></head>\n<body>\n<div id=\"ui\"><b>" + Html(title) + "</b><span>" + Html(sub) +
       "</span><label><input type=\"checkbox\" id=\"cloud\" checked> point cloud</label>"
       "<label><input type=\"checkbox\" id=\"handles\" checked> handles</label>"
       "<button id=\"play\">play</button><input type=\"range\" id=\"t\" min=\"0\" max=\"0\" value=\"0\">"
       "<span id=\"tl\"></span></div>\n";
  h += "<script>\n" + ScriptSafe(three_js) + "\n</script>\n";
  h += "<script>\nconst VIEW = " + ScriptSafe(view.dump()) + ";\n" + kViewerJs + "</script>\n</body></html>\n";
  return h;
}

void WriteSceneView(const nlohmann::json& view, const std::filesystem::path& file) {
  const std::string three = ReadInputFile(RequireThreeJs(), "three.js");
  WriteFileAtomically(file, SceneViewHtml(view, three), false);
}

std::string TrialViewPage(const std::string& view_json) {
  const std::string suffix = ".view.json";
  if (view_json.size() > suffix.size() && view_json.compare(view_json.size() - suffix.size(), suffix.size(), suffix) == 0)
    return view_json.substr(0, view_json.size() - suffix.size()) + ".view.html";
  return view_json + ".html";
}

int WriteTrialViews(const std::vector<nlohmann::json>& records, const std::filesystem::path& out_dir, int max_pages) {
  std::vector<const nlohmann::json*> order;
  for (const bool success : {false, true})
    for (const auto& r : records)
      if (r.contains("view") && r["view"].is_string() && (r.value("outcome", "") == "success") == success)
        order.push_back(&r);
  if (order.empty()) return 0;
  const auto three = FindThreeJs();
  if (!three) {
    std::fprintf(stderr, "3D views of the trials not written: three.js not found (tools/setup installs it with npm)\n");
    return 0;
  }
  const std::string js = ReadInputFile(*three, "three.js");
  int written = 0;
  for (const nlohmann::json* r : order) {
    if (written >= max_pages) break;
    const std::string rel = (*r)["view"].get<std::string>();
    std::error_code ec;
    if (!std::filesystem::is_regular_file(out_dir / rel, ec)) continue;
    nlohmann::json view;
    try {
      view = nlohmann::json::parse(ReadInputFile(out_dir / rel, "trial view"));
    } catch (const nlohmann::json::parse_error&) {
      continue;  // a torn file of an interrupted run: the record keeps its images
    }
    WriteFileAtomically(out_dir / TrialViewPage(rel), SceneViewHtml(view, js), false);
    ++written;
  }
  return written;
}

}  // namespace pb

// Prop bundles: prop.json (nlohmann/json), mesh.glb (our own small reader of the glTF binary
// container, enough for the meshes python/vrprop/props/gltf.py writes) and model.onnx.
#include "bundle/bundle.hpp"

#include <cmath>
#include <cstring>
#include <fstream>
#include <iterator>
#include <sstream>

#include <Eigen/Eigenvalues>
#include <nlohmann/json.hpp>

#include "core/errors.hpp"

namespace vrp {
namespace {

using json = nlohmann::json;

constexpr const char* kFormat = "vrprop-prop";
constexpr int kFormatVersion = 1;
constexpr uint32_t kGlbMagic = 0x46546C67;      // "glTF"
constexpr uint32_t kChunkJson = 0x4E4F534A;     // "JSON"
constexpr uint32_t kChunkBin = 0x004E4942;      // "BIN\0"
constexpr int kFloat = 5126, kUnsignedInt = 5125, kUnsignedShort = 5123;  // glTF componentType

[[noreturn]] void bad(const std::string& file, const std::string& where, const std::string& problem) {
  throw Error(VRP_ERROR_BAD_BUNDLE, file + ": " + where + ": " + problem);
}

std::string read_file(const std::string& path, const std::string& named_by) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(VRP_ERROR_BAD_BUNDLE, path + ": missing" + (named_by.empty() ? "" : " (named by " + named_by + ")"));
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

// Typed access to prop.json whose errors name the file and the field.
class Fields {
 public:
  explicit Fields(std::string file) : file_(std::move(file)) {}

  const json& get(const json& obj, const std::string& key, const std::string& where, json::value_t kind) const {
    if (!obj.is_object()) bad(file_, where.empty() ? "(top level)" : where, "must be an object");
    auto it = obj.find(key);
    if (it == obj.end() || it->is_null()) bad(file_, where + key, "missing");
    const bool ok = kind == json::value_t::number_float ? it->is_number() : it->type() == kind ||
        (kind == json::value_t::number_integer && it->is_number_unsigned());
    if (!ok) bad(file_, where + key, std::string("must be ") + type_name(kind) + ", got " + it->type_name());
    return *it;
  }

  std::vector<double> numbers(const json& value, const std::string& where, size_t count) const {
    if (!value.is_array() || value.size() != count)
      bad(file_, where, "must be an array of " + std::to_string(count) + " numbers");
    std::vector<double> out;
    for (const json& x : value) {
      if (!x.is_number()) bad(file_, where, "must be an array of numbers");
      const double d = x.get<double>();
      if (!std::isfinite(d)) bad(file_, where, "contains NaN or infinity");
      out.push_back(d);
    }
    return out;
  }

  [[noreturn]] void fail(const std::string& where, const std::string& problem) const { bad(file_, where, problem); }

 private:
  static const char* type_name(json::value_t kind) {
    switch (kind) {
      case json::value_t::string: return "string";
      case json::value_t::number_integer: return "int";
      case json::value_t::number_float: return "float";
      case json::value_t::array: return "list";
      case json::value_t::object: return "dict";
      default: return "a value";
    }
  }
  std::string file_;
};

bool valid_name(const std::string& name) {
  if (name.empty() || name.size() > 64) return false;
  for (char c : name)
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-')) return false;
  return true;
}

CropRule read_crop(const Fields& f, const json& crop) {
  const std::string mode = f.get(crop, "mode", "network.crop.", json::value_t::string).get<std::string>();
  CropRule rule;
  if (mode == "fixed") {
    rule.fixed = true;
    rule.side = f.get(crop, "side", "network.crop.", json::value_t::number_integer).get<int>();
    if (rule.side < 16 || rule.side > 2048) f.fail("network.crop.side", "a whole number of pixels, 16-2048");
  } else if (mode == "silhouette") {
    rule.scale = f.get(crop, "scale", "network.crop.", json::value_t::number_float).get<double>();
    if (!(rule.scale >= 1 && rule.scale <= 20)) f.fail("network.crop.scale", "a number, 1-20");
    if (crop.contains("min_side")) {
      rule.min_side = f.get(crop, "min_side", "network.crop.", json::value_t::number_integer).get<int>();
      if (rule.min_side < 8 || rule.min_side > 2048) f.fail("network.crop.min_side", "a whole number of pixels, 8-2048");
    }
  } else {
    f.fail("network.crop.mode", "one of fixed, silhouette, got '" + mode + "'");
  }
  return rule;
}

std::vector<Gaussian> read_gmm(const Fields& f, const json& gm, size_t i) {
  const std::string where = "segmentation.gmm[" + std::to_string(i) + "].";
  const json& weights = f.get(gm, "weights", where, json::value_t::array);
  const size_t k = weights.size();
  if (k < 1) f.fail(where + "weights", "at least one component");
  const json& means = f.get(gm, "means", where, json::value_t::array);
  const json& covs = f.get(gm, "covariances", where, json::value_t::array);
  if (means.size() != k) f.fail(where + "means", "must have shape (" + std::to_string(k) + ", 3)");
  if (covs.size() != k) f.fail(where + "covariances", "must have shape (" + std::to_string(k) + ", 3, 3)");
  std::vector<Gaussian> out(k);
  for (size_t c = 0; c < k; ++c) {
    const auto m = f.numbers(means[c], where + "means", 3);
    out[c].mean = Eigen::Vector3d(m[0], m[1], m[2]);
    if (!covs[c].is_array() || covs[c].size() != 3) f.fail(where + "covariances", "must have shape (k, 3, 3)");
    for (int r = 0; r < 3; ++r) {
      const auto row = f.numbers(covs[c][static_cast<size_t>(r)], where + "covariances", 3);
      for (int col = 0; col < 3; ++col) out[c].covariance(r, col) = row[static_cast<size_t>(col)];
    }
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(out[c].covariance, Eigen::EigenvaluesOnly);
    if (eig.eigenvalues().minCoeff() <= 0) f.fail(where + "covariances", "must be positive definite");
  }
  return out;
}

// ---- mesh.glb ----------------------------------------------------------------------------------

struct Glb {
  std::string file;
  json doc;
  std::string bin;

  // An accessor's values as doubles (float32 / uint32 / uint16 data), `width` per element.
  std::vector<double> read(int accessor, int width, const std::string& where) const {
    const json& accessors = doc.at("accessors");
    if (accessor < 0 || static_cast<size_t>(accessor) >= accessors.size())
      bad(file, where, "accessor " + std::to_string(accessor) + " does not exist");
    const json& a = accessors[static_cast<size_t>(accessor)];
    const int component = a.at("componentType").get<int>();
    const std::string type = a.at("type").get<std::string>();
    const int type_width = type == "SCALAR" ? 1 : type == "VEC3" ? 3 : 0;
    const size_t item = component == kFloat || component == kUnsignedInt ? 4 : component == kUnsignedShort ? 2 : 0;
    if (item == 0 || type_width != width) bad(file, where, "accessor " + std::to_string(accessor) + " has an unsupported type");
    const json& view = doc.at("bufferViews").at(a.at("bufferView").get<size_t>());
    const size_t start = view.value("byteOffset", size_t{0}) + a.value("byteOffset", size_t{0});
    const size_t n = a.at("count").get<size_t>() * static_cast<size_t>(width);
    if (start + n * item > bin.size()) bad(file, where, "accessor " + std::to_string(accessor) + " runs past the binary chunk");
    std::vector<double> out(n);
    const char* p = bin.data() + start;
    for (size_t i = 0; i < n; ++i) {
      if (component == kFloat) { float v; std::memcpy(&v, p + 4 * i, 4); out[i] = v; }
      else if (component == kUnsignedInt) { uint32_t v; std::memcpy(&v, p + 4 * i, 4); out[i] = v; }
      else { uint16_t v; std::memcpy(&v, p + 2 * i, 2); out[i] = v; }
    }
    return out;
  }
};

Glb parse_glb(const std::string& path) {
  const std::string data = read_file(path, "");
  auto u32 = [&](size_t at) { uint32_t v; std::memcpy(&v, data.data() + at, 4); return v; };
  if (data.size() < 20 || u32(0) != kGlbMagic) bad(path, "header", "not a glTF binary (no 'glTF' magic)");
  Glb glb{path, {}, {}};
  size_t at = 12;
  while (at + 8 <= data.size()) {
    const size_t length = u32(at), type = u32(at + 4);
    if (at + 8 + length > data.size()) bad(path, "chunks", "a chunk runs past the end of the file");
    if (type == kChunkJson) {
      glb.doc = json::parse(data.begin() + static_cast<long>(at + 8), data.begin() + static_cast<long>(at + 8 + length),
                            nullptr, false);
      if (glb.doc.is_discarded()) bad(path, "JSON chunk", "not valid JSON");
    } else if (type == kChunkBin) {
      glb.bin = data.substr(at + 8, length);
    }
    at += 8 + length;
  }
  if (!glb.doc.is_object() || glb.bin.empty() || !glb.doc.contains("meshes") || glb.doc["meshes"].empty())
    bad(path, "meshes", "no mesh or no binary chunk");
  return glb;
}

// A primitive's material name (its section's), or "section<p>" without one.
std::string material_name(const json& doc, const json& prim, size_t p) {
  std::string name = "section" + std::to_string(p);
  if (prim.contains("material") && doc.contains("materials")) {
    const size_t m = prim["material"].get<size_t>();
    if (m < doc["materials"].size()) name = doc["materials"][m].value("name", name);
  }
  return name;
}

Vertices to_vertices(const std::vector<double>& flat) {
  Vertices v(static_cast<Eigen::Index>(flat.size() / 3), 3);
  for (size_t i = 0; i < flat.size(); ++i) v(static_cast<Eigen::Index>(i / 3), static_cast<Eigen::Index>(i % 3)) = flat[i];
  return v;
}

}  // namespace

int CropRule::side_for(double spread) const {
  if (fixed) return side;
  return std::max(min_side, static_cast<int>(std::floor(scale * spread + 0.5)));
}

Vertices PropModel::deformed(const std::vector<float>& w) const {
  if (static_cast<int>(w.size()) != n_weights())
    throw Error(VRP_ERROR_INVALID_ARGUMENT, "prop " + name + " has " + std::to_string(n_weights()) +
                                                " blend shapes, got " + std::to_string(w.size()) + " weights");
  Vertices out = vertices;
  if (w.empty()) return out;
  // float32 arithmetic, as numpy's float32 tensordot: sum_k w_k B_k, then added to the vertices.
  for (Eigen::Index i = 0; i < vertices.rows(); ++i)
    for (Eigen::Index c = 0; c < 3; ++c) {
      float offset = 0.0f;
      for (size_t k = 0; k < w.size(); ++k) offset += w[k] * static_cast<float>(blend_shapes[k](i, c));
      out(i, c) = static_cast<double>(static_cast<float>(vertices(i, c)) + offset);
    }
  return out;
}

double PropModel::radius() const {
  const int n = n_weights();
  double best = 0;
  for (uint32_t corner = 0; corner < (1u << n); ++corner) {
    std::vector<float> w(static_cast<size_t>(n));
    for (int k = 0; k < n; ++k) w[static_cast<size_t>(k)] = (corner >> k) & 1u ? 1.0f : 0.0f;
    best = std::max(best, deformed(w).rowwise().norm().maxCoeff());
  }
  return best;
}

PropModel read_glb(const std::string& path, const std::string& name) {
  const Glb glb = parse_glb(path);
  try {
    const json& mesh = glb.doc["meshes"][0];
    std::vector<std::string> target_names;
    if (mesh.contains("extras") && mesh["extras"].contains("targetNames"))
      target_names = mesh["extras"]["targetNames"].get<std::vector<std::string>>();
    const size_t n = target_names.size();
    std::vector<std::vector<double>> verts, deltas(n);
    std::vector<int32_t> faces, sections;
    std::vector<std::string> model_sections;
    size_t offset = 0;
    const json& primitives = mesh.at("primitives");
    for (size_t p = 0; p < primitives.size(); ++p) {
      const json& prim = primitives[p];
      const std::string where = "meshes[0].primitives[" + std::to_string(p) + "]";
      const auto v = glb.read(prim.at("attributes").at("POSITION").get<int>(), 3, where);
      const auto f = glb.read(prim.at("indices").get<int>(), 1, where);
      const size_t count = v.size() / 3;
      for (double index : f) {
        if (index >= static_cast<double>(count)) bad(path, where, "an index points past the vertices");
        faces.push_back(static_cast<int32_t>(index + static_cast<double>(offset)));
      }
      const json targets = prim.value("targets", json::array());
      if (targets.size() != n)
        bad(path, where, std::to_string(targets.size()) + " morph targets, extras.targetNames has " + std::to_string(n));
      for (size_t k = 0; k < n; ++k) {
        const auto d = glb.read(targets[k].at("POSITION").get<int>(), 3, where);
        if (d.size() != v.size()) bad(path, where, "morph target " + std::to_string(k) + " has another vertex count");
        deltas[k].insert(deltas[k].end(), d.begin(), d.end());
      }
      model_sections.push_back(material_name(glb.doc, prim, p));
      verts.push_back(v);
      sections.insert(sections.end(), count, static_cast<int32_t>(p));
      offset += count;
    }
    std::vector<double> all;
    for (const auto& v : verts) all.insert(all.end(), v.begin(), v.end());
    PropModel model;
    model.name = name;
    model.vertices = to_vertices(all);
    model.faces = Faces(static_cast<Eigen::Index>(faces.size() / 3), 3);
    for (size_t i = 0; i < faces.size(); ++i)
      model.faces(static_cast<Eigen::Index>(i / 3), static_cast<Eigen::Index>(i % 3)) = faces[i];
    model.vertex_sections = sections;
    for (size_t k = 0; k < n; ++k) model.blend_shapes.push_back(to_vertices(deltas[k]));
    model.blend_shape_names = target_names;
    model.section_names = model_sections;
    if (!model.vertices.allFinite()) bad(path, "POSITION", "vertices contain NaN or infinity");
    for (const auto& b : model.blend_shapes)
      if (!b.allFinite()) bad(path, "targets", "morph targets contain NaN or infinity");
    return model;
  } catch (const json::exception& e) {
    bad(path, "meshes[0]", std::string("malformed glTF: ") + e.what());
  }
}

PropBundle load_bundle(const std::string& folder_in) {
  std::string folder = folder_in;
  const std::string suffix = "/prop.json";
  if (folder.size() >= suffix.size() && folder.compare(folder.size() - suffix.size(), suffix.size(), suffix) == 0)
    folder.resize(folder.size() - suffix.size());
  while (folder.size() > 1 && folder.back() == '/') folder.pop_back();
  const std::string file = folder + "/prop.json";
  std::ifstream probe(file);
  if (!probe) throw Error(VRP_ERROR_BAD_BUNDLE, file + ": missing (a prop bundle is a folder with prop.json and mesh.glb)");
  const json data = json::parse(read_file(file, ""), nullptr, false);
  if (data.is_discarded()) throw Error(VRP_ERROR_BAD_BUNDLE, file + ": not valid JSON");
  const Fields f(file);
  using T = json::value_t;
  if (f.get(data, "format", "", T::string).get<std::string>() != kFormat) f.fail("format", std::string("must be '") + kFormat + "'");
  if (f.get(data, "format_version", "", T::number_integer).get<int>() > kFormatVersion)
    f.fail("format_version", "newer than this reader (" + std::to_string(kFormatVersion) + ")");
  PropBundle b;
  b.folder = folder;
  b.name = f.get(data, "name", "", T::string).get<std::string>();
  if (!valid_name(b.name)) f.fail("name", "1-64 characters from [A-Za-z0-9_-] (it becomes the protocol's prop id)");
  if (f.get(data, "units", "", T::string).get<std::string>() != "metres") f.fail("units", "must be 'metres'");

  const json& sections = f.get(data, "sections", "", T::array);
  if (sections.empty()) f.fail("sections", "at least one section");
  for (size_t i = 0; i < sections.size(); ++i) {
    const std::string where = "sections[" + std::to_string(i) + "].";
    Section s;
    s.name = f.get(sections[i], "name", where, T::string).get<std::string>();
    const auto c = f.numbers(f.get(sections[i], "color", where, T::array), where + "color", 3);
    for (int k = 0; k < 3; ++k) {
      if (c[static_cast<size_t>(k)] < 0 || c[static_cast<size_t>(k)] > 1) f.fail(where + "color", "components must be in 0-1");
      s.color[static_cast<size_t>(k)] = c[static_cast<size_t>(k)];
    }
    b.sections.push_back(s);
  }
  const json& blend = f.get(data, "blend_shapes", "", T::array);
  std::vector<std::string> blend_names;
  for (const json& x : blend) {
    if (!x.is_string() || x.get<std::string>().empty()) f.fail("blend_shapes", "must be distinct non-empty names");
    blend_names.push_back(x.get<std::string>());
  }
  const size_t n = blend_names.size();
  const json& weights = f.get(data, "weights", "", T::object);
  b.weight_mean = f.numbers(f.get(weights, "mean", "weights.", T::array), "weights.mean", n);
  b.weight_std = f.numbers(f.get(weights, "std", "weights.", T::array), "weights.std", n);
  for (double s : b.weight_std)
    if (!(s > 0)) f.fail("weights.std", "must be positive");
  const json& network = f.get(data, "network", "", T::object);
  b.input_size = f.get(network, "input_size", "network.", T::number_integer).get<int>();
  if (b.input_size < 16 || b.input_size > 1024) f.fail("network.input_size", "must be 16-1024 pixels");
  b.crop = read_crop(f, f.get(network, "crop", "network.", T::object));
  const json& seg = f.get(data, "segmentation", "", T::object);
  b.threshold = f.get(seg, "threshold", "segmentation.", T::number_float).get<double>();
  if (!(b.threshold > 0)) f.fail("segmentation.threshold", "must be positive");
  if (!seg.contains("gmm") || seg["gmm"].is_null())
    f.fail("segmentation.gmm", "not fitted yet (vrprop train fits it); the tracker needs it");
  const json& gmms = f.get(seg, "gmm", "segmentation.", T::array);
  if (gmms.size() != sections.size())
    f.fail("segmentation.gmm", "one mixture per section (" + std::to_string(sections.size()) + "), got " + std::to_string(gmms.size()));
  for (size_t i = 0; i < gmms.size(); ++i) b.sections[i].gmm = read_gmm(f, gmms[i], i);

  const std::string mesh_file = folder + "/" + f.get(data, "mesh", "", T::string).get<std::string>();
  { std::ifstream m(mesh_file); if (!m) throw Error(VRP_ERROR_BAD_BUNDLE, mesh_file + ": missing (named by " + file + ": mesh)"); }
  b.model = read_glb(mesh_file, b.name);
  const auto& materials = b.model.section_names;
  for (size_t i = 0; i < b.sections.size(); ++i)
    if (i >= materials.size() || materials[i] != b.sections[i].name)
      throw Error(VRP_ERROR_BAD_BUNDLE, mesh_file + ": materials do not match " + file + ": sections (section " +
                                            std::to_string(i) + " is '" + b.sections[i].name + "')");
  if (materials.size() != b.sections.size())
    throw Error(VRP_ERROR_BAD_BUNDLE, mesh_file + ": " + std::to_string(materials.size()) + " primitives, " + file +
                                          ": sections has " + std::to_string(b.sections.size()));
  if (b.model.blend_shape_names != blend_names)
    throw Error(VRP_ERROR_BAD_BUNDLE, mesh_file + ": morph targets do not match " + file + ": blend_shapes");
  if (!data.contains("model") || data["model"].is_null())
    f.fail("model", "no trained model (prop.json: model is null); run vrprop train");
  b.model_path = folder + "/" + f.get(data, "model", "", T::string).get<std::string>();
  { std::ifstream m(b.model_path); if (!m) throw Error(VRP_ERROR_BAD_BUNDLE, b.model_path + ": missing (named by " + file + ": model)"); }
  return b;
}

}  // namespace vrp

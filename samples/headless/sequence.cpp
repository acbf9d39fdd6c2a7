#include "sequence.hpp"

#include <fstream>

#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

namespace sequence {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

constexpr const char* kFormat = "vrprop-sequence";
constexpr int kFormatVersion = 1;

// The field `key` of `j`, or an Error naming where it is missing or of the wrong type.
template <typename T>
T field(const json& j, const char* key, const std::string& where) {
  if (!j.is_object() || !j.contains(key)) throw Error(where + ": missing \"" + key + "\"");
  try {
    return j.at(key).get<T>();
  } catch (const json::exception&) {
    throw Error(where + "." + key + ": " + j.at(key).dump() + " is not of the expected type");
  }
}

vrp_intrinsics read_intrinsics(const json& j, const std::string& where) {
  vrp_intrinsics k{};
  k.fx = field<double>(j, "fx", where), k.fy = field<double>(j, "fy", where);
  k.cx = field<double>(j, "cx", where), k.cy = field<double>(j, "cy", where);
  k.width = field<uint32_t>(j, "width", where), k.height = field<uint32_t>(j, "height", where);
  if (!(k.fx > 0 && k.fy > 0) || k.width == 0 || k.height == 0) throw Error(where + ": fx, fy, width, height must be positive");
  return k;
}

Board read_board(const json& j, const std::string& where) {
  Board b;
  b.dictionary = field<std::string>(j, "dictionary", where);
  b.markers_x = field<uint32_t>(j, "markers_x", where), b.markers_y = field<uint32_t>(j, "markers_y", where);
  b.marker_length_m = field<float>(j, "marker_length_m", where);
  b.marker_separation_m = field<float>(j, "marker_separation_m", where);
  b.first_marker_id = field<uint32_t>(j, "first_marker_id", where);
  return b;
}

fs::path resolve_bundle(const fs::path& folder, const std::string& name, const std::string& given, const fs::path& props_dir,
                        const std::string& where) {
  const fs::path from_file = folder / given;
  if (!given.empty() && fs::is_directory(from_file)) return fs::weakly_canonical(from_file);
  if (!props_dir.empty() && fs::is_directory(props_dir / name)) return fs::weakly_canonical(props_dir / name);
  throw Error(where + ": the bundle of \"" + name + "\" is neither " + from_file.string() +
              (props_dir.empty() ? std::string(" (give --props DIR to look elsewhere)")
                                 : " nor " + (props_dir / name).string()));
}

vrp_pose pose_of(const json& j, const std::string& where) {
  const auto position = field<std::vector<float>>(j, "position", where);
  const auto orientation = field<std::vector<float>>(j, "orientation", where);
  if (position.size() != 3 || orientation.size() != 4)
    throw Error(where + ": position must have 3 numbers and orientation 4 (x, y, z, w)");
  vrp_pose p{};
  std::copy(position.begin(), position.end(), p.position);
  std::copy(orientation.begin(), orientation.end(), p.orientation);
  return p;
}

}  // namespace

vrp_pose read_extrinsic(const fs::path& file) {
  std::ifstream in(file);
  if (!in) throw Error(file.string() + ": cannot be read");
  json doc;
  try {
    doc = json::parse(in);
  } catch (const json::parse_error& e) {
    throw Error(file.string() + ": not JSON: " + e.what());
  }
  if (field<std::string>(doc, "format", file.string()) != "vrprop-extrinsic")
    throw Error(file.string() + ": format must be \"vrprop-extrinsic\" (written by vrprop calibrate hand-eye)");
  return pose_of(field<json>(doc, "headset_to_camera", file.string()), file.string() + ": headset_to_camera");
}

Sequence read(const fs::path& folder, const fs::path& props_dir) {
  const fs::path file = folder / "sequence.json";
  std::ifstream in(file);
  if (!in) throw Error(file.string() + ": cannot be read (is " + folder.string() + " a sequence folder?)");
  json doc;
  try {
    doc = json::parse(in);
  } catch (const json::parse_error& e) {
    throw Error(file.string() + ": not JSON: " + e.what());
  }
  const std::string where = file.string();
  if (field<std::string>(doc, "format", where) != kFormat || field<int>(doc, "format_version", where) != kFormatVersion)
    throw Error(where + ": format must be \"" + kFormat + "\" version " + std::to_string(kFormatVersion));
  Sequence s;
  s.folder = folder;
  s.intrinsics = read_intrinsics(field<json>(doc, "intrinsics", where), where + ": intrinsics");
  s.depth_scale_m = field<double>(doc, "depth_scale_m", where);
  if (!(s.depth_scale_m > 0)) throw Error(where + ": depth_scale_m must be positive");
  if (doc.contains("fps")) s.fps = field<double>(doc, "fps", where);
  if (doc.contains("board")) s.board = read_board(doc["board"], where + ": board"), s.has_board = true;
  for (const json& p : field<json>(doc, "props", where)) {
    const std::string name = field<std::string>(p, "name", where + ": props[]");
    s.props.push_back({name, resolve_bundle(folder, name, p.value("bundle", ""), props_dir, where + ": props[" + name + "]")});
  }
  if (s.props.empty()) throw Error(where + ": props is empty: nothing to track");
  for (const json& f : field<json>(doc, "frames", where)) {
    const std::string at = where + ": frames[" + std::to_string(s.frames.size()) + "]";
    s.frames.push_back({field<uint64_t>(f, "index", at), field<uint64_t>(f, "timestamp_ns", at),
                        folder / field<std::string>(f, "color", at), folder / field<std::string>(f, "depth", at), std::nullopt});
    if (f.contains("headset_pose")) s.frames.back().headset_pose = pose_of(f["headset_pose"], at + ".headset_pose");
    if (s.frames.size() > 1 && s.frames.back().timestamp_ns < s.frames[s.frames.size() - 2].timestamp_ns)
      throw Error(at + ".timestamp_ns: earlier than the frame before (timestamps must not go back)");
  }
  if (s.frames.empty()) throw Error(where + ": frames is empty");
  return s;
}

Images load(const Sequence& s, const FrameFiles& f) {
  Images out;
  out.bgr = cv::imread(f.color.string(), cv::IMREAD_COLOR);
  if (out.bgr.empty()) throw Error(f.color.string() + ": missing or not an image");
  out.depth = cv::imread(f.depth.string(), cv::IMREAD_UNCHANGED);
  if (out.depth.empty()) throw Error(f.depth.string() + ": missing or not an image");
  if (out.depth.type() != CV_16UC1) throw Error(f.depth.string() + ": depth must be a 16-bit single-channel PNG");
  const cv::Size size(static_cast<int>(s.intrinsics.width), static_cast<int>(s.intrinsics.height));
  if (out.bgr.size() != size || out.depth.size() != size)
    throw Error(f.color.string() + ": frame is not " + std::to_string(size.width) + "x" + std::to_string(size.height) +
                " as the intrinsics say");
  return out;
}

}  // namespace sequence

// vrprop-track: the headless sample app. Tracks every prop of a recorded sequence with the native
// tracker (world frame from the sequence's ArUco board), publishes the prop states and the camera
// pose over zenoh, prints a status line a second and writes every pose to a results file.
//
//   vrprop-track SEQUENCE_DIR [--config zenoh.json5] [--rig NAME] [--realtime] [--loop]
//       [--props DIR] [--out results.json] [--no-publish] [--listen | --connect] [--port 7447]
//       [--endpoint tcp/127.0.0.1:7448 ...] [--wait-subscribers SECONDS] [--frames N] [--quiet]
//       [--smooth FRAMES] [--one-euro] [--predict-frames N] [--async] [--headset-extrinsic extrinsic.json]
//       [--prop-threads N]
//
// A sequence whose frames carry headset_pose (the headset's own tracking, T_world_headset) gives the
// tracker that pose with each frame, composed with --headset-extrinsic (T_headset_camera, from
// `vrprop calibrate hand-eye`; default identity): the camera's pose then comes from the headset,
// not the board. --prop-threads: threads a frame's props are tracked on (default: one per core, at
// most one per prop; 1 tracks them one after another).
//
// Exit status: 0 when every frame was tracked (props may be lost in some), 1 when frames were
// skipped or refused (each is named on stderr and counted in the results), 2 for bad arguments or
// a sequence or bundle that cannot be used.
#include <algorithm>
#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "sequence.hpp"
#include "vrprop.h"

namespace {

using nlohmann::json;
using Clock = std::chrono::steady_clock;

constexpr int kMaxWeights = 64;               // blend shapes per prop this app reads (the bundles have 0-2)
constexpr double kStatusEverySeconds = 1.0;
constexpr int kWorkerWaitSeconds = 60;        // far longer than a frame takes: a worker that long is stuck

struct Args {
  std::string sequence_dir;
  std::string config_file, rig = "default", props_dir, out = "results.json";
  bool realtime = false, loop = false, publish = true, listen = true, quiet = false;
  int port = VRP_DEFAULT_PORT;
  std::vector<std::string> endpoints;
  double wait_subscribers = 0;
  long max_frames = -1;
  uint32_t smooth = 1, predict_frames = 0;  // the library's defaults: no smoothing, lost at once
  bool one_euro = false, async = false;
  std::string headset_extrinsic;  // extrinsic.json of `vrprop calibrate hand-eye`
  uint32_t prop_threads = std::max(1u, std::thread::hardware_concurrency());  // the library uses one per prop at most
};

[[noreturn]] void usage(const std::string& why) {
  std::fprintf(stderr, "vrprop-track: %s\n(see the comment at the top of samples/headless/vrprop_track.cpp, "
                       "or samples/README.md)\n", why.c_str());
  std::exit(2);
}

Args parse(int argc, char** argv) {
  Args a;
  for (int i = 1; i < argc; ++i) {
    const std::string k = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) usage("missing value after " + k);
      return argv[++i];
    };
    if (k == "--config") a.config_file = value();
    else if (k == "--rig") a.rig = value();
    else if (k == "--realtime") a.realtime = true;
    else if (k == "--loop") a.loop = true;
    else if (k == "--props") a.props_dir = value();
    else if (k == "--out") a.out = value();
    else if (k == "--no-publish") a.publish = false;
    else if (k == "--listen") a.listen = true;
    else if (k == "--connect") a.listen = false;
    else if (k == "--port") a.port = std::atoi(value().c_str());
    else if (k == "--endpoint") a.endpoints.push_back(value());
    else if (k == "--wait-subscribers") a.wait_subscribers = std::atof(value().c_str());
    else if (k == "--frames") a.max_frames = std::atol(value().c_str());
    else if (k == "--quiet") a.quiet = true;
    else if (k == "--smooth") a.smooth = static_cast<uint32_t>(std::strtoul(value().c_str(), nullptr, 10));
    else if (k == "--one-euro") a.one_euro = true;
    else if (k == "--async") a.async = true;
    else if (k == "--headset-extrinsic") a.headset_extrinsic = value();
    else if (k == "--prop-threads") a.prop_threads = static_cast<uint32_t>(std::strtoul(value().c_str(), nullptr, 10));
    else if (k == "--predict-frames") a.predict_frames = static_cast<uint32_t>(std::strtoul(value().c_str(), nullptr, 10));
    else if (!k.empty() && k[0] == '-') usage("unknown option " + k);
    else if (a.sequence_dir.empty()) a.sequence_dir = k;
    else usage("one SEQUENCE_DIR only (also got " + k + ")");
  }
  if (a.sequence_dir.empty()) usage("missing SEQUENCE_DIR");
  return a;
}

std::atomic<bool> g_stop{false};
void on_signal(int) { g_stop = true; }

uint64_t wall_ns() {
  return static_cast<uint64_t>(
      std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::system_clock::now().time_since_epoch()).count());
}

std::string status_message(int32_t status) { return std::string(vrp_status_string(status)) + ": " + vrp_last_error(); }

// The tracker over the sequence's props and board; exits with a clear message when it cannot be made.
vrp_tracker* create_tracker(const Args& a, const sequence::Sequence& s, vrp_board_options& board, vrp_publisher* publisher) {
  std::vector<std::string> folders;
  for (const auto& p : s.props) folders.push_back(p.bundle.string());
  std::vector<const char*> paths;
  for (const auto& f : folders) paths.push_back(f.c_str());
  vrp_tracker_options o;
  vrp_tracker_options_default(&o);
  o.intrinsics = s.intrinsics;
  o.bundle_paths = paths.data();
  o.bundle_count = static_cast<uint32_t>(paths.size());
  o.smoothing_window = a.smooth;
  o.one_euro = a.one_euro ? 1 : 0;
  o.predict_frames = a.predict_frames;
  o.publisher = publisher;  // the tracker publishes every frame it tracks: states and the camera pose
  o.async_mode = a.async ? 1 : 0;
  o.prop_threads = std::min<uint32_t>(a.prop_threads, o.bundle_count);
  if (!a.headset_extrinsic.empty()) {
    try {
      o.headset_to_camera = sequence::read_extrinsic(a.headset_extrinsic);
    } catch (const sequence::Error& e) {
      usage(e.what());
    }
  }
  if (s.has_board) {
    vrp_board_options_default(&board);
    board.dictionary = s.board.dictionary.c_str();
    board.markers_x = s.board.markers_x, board.markers_y = s.board.markers_y;
    board.marker_length_m = s.board.marker_length_m, board.marker_separation_m = s.board.marker_separation_m;
    board.first_marker_id = s.board.first_marker_id;
    o.board = &board;
  }
  vrp_tracker* t = nullptr;
  const int32_t status = vrp_tracker_create(&o, &t);
  if (status != VRP_OK) {
    std::fprintf(stderr, "vrprop-track: cannot create the tracker: %s\n", status_message(status).c_str());
    std::exit(2);
  }
  return t;
}

// --endpoint: a peer on those endpoints, with the tx queue of the library's default config (16
// batches, not zenoh's 2), so that a burst of express puts on a busy machine is not dropped.
std::string session_config(const Args& a) {
  if (a.endpoints.empty()) return {};
  std::string c = std::string(R"({"mode":"peer",")") + (a.listen ? "listen" : "connect") + R"(":{"endpoints":[)";
  for (size_t i = 0; i < a.endpoints.size(); ++i) c += (i ? ",\"" : "\"") + a.endpoints[i] + "\"";
  return c + R"(]},"scouting":{"multicast":{"enabled":false}},"transport":{"link":{"tx":{"queue":{"size":{"data":16}}}}}})";
}

struct Publishing {
  vrp_session* session = nullptr;
  vrp_publisher* publisher = nullptr;
};

Publishing open_publishing(const Args& a) {
  Publishing p;
  if (!a.publish) return p;
  const std::string config = session_config(a);
  vrp_session_options so;
  vrp_session_options_default(&so);
  so.loopback_listen = a.listen ? 1 : 0;
  so.loopback_port = static_cast<uint16_t>(a.port);
  if (!config.empty()) so.config_json5 = config.c_str();
  if (!a.config_file.empty()) so.config_file = a.config_file.c_str();
  int32_t status = vrp_session_open(&so, &p.session);
  if (status != VRP_OK) usage("cannot open the zenoh session: " + status_message(status));
  vrp_publisher_options po;
  vrp_publisher_options_default(&po);
  po.rig = a.rig.c_str();
  status = vrp_publisher_create(p.session, &po, &p.publisher);
  if (status != VRP_OK) usage("cannot create the publisher (--rig " + a.rig + "?): " + status_message(status));
  return p;
}

// What is published before a subscriber joins is lost: wait up to `seconds` for one.
void wait_for_subscriber(const Publishing& p, const std::string& first_prop, double seconds) {
  if (p.publisher == nullptr || seconds <= 0) return;
  const auto give_up = Clock::now() + std::chrono::duration<double>(seconds);
  int32_t matching = 0;
  while (Clock::now() < give_up && !g_stop) {
    if (vrp_publisher_matching(p.publisher, first_prop.c_str(), &matching) == VRP_OK && matching) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  if (!matching) std::fprintf(stderr, "vrprop-track: no subscriber after %.1f s, publishing anyway\n", seconds);
  std::this_thread::sleep_for(std::chrono::milliseconds(300));  // a second subscriber joining at once is matched too
}

void close_publishing(Publishing& p) {
  if (p.session == nullptr) return;
  std::this_thread::sleep_for(std::chrono::milliseconds(200));  // the last express messages leave first
  vrp_publisher_destroy(p.publisher);
  vrp_session_close(p.session);
}

const char* state_name(int32_t s) { return s == VRP_TRACKING_TRACKING ? "tracking" : s == VRP_TRACKING_PREDICTED ? "predicted" : "lost"; }

json pose_json(const float* position, const float* orientation) {
  return {{"position", {position[0], position[1], position[2]}},
          {"orientation", {orientation[0], orientation[1], orientation[2], orientation[3]}}};
}

// The stages in the order a frame passes them, as the status line lists them.
const char* const kStages[] = {"localisation", "segment", "crop", "network", "position", "refine", "agreement"};

// Per-stage milliseconds summed over the frames since the last status line.
struct StageSums {
  std::map<std::string, double> ms;
  long frames = 0;
  void add(const std::string& stage, double value) { ms[stage] += value; }
};

// Hands one frame to the tracker (sync: tracked in the call; async: queued for the worker).
void submit_frame(vrp_tracker* tracker, const sequence::Sequence& s, const sequence::FrameFiles& f, const sequence::Images& im,
                  uint64_t capture_time_ns) {
  vrp_rgbd_frame frame{};
  frame.size = sizeof frame;
  frame.width = s.intrinsics.width, frame.height = s.intrinsics.height;
  frame.color = im.bgr.data, frame.color_format = VRP_PIXEL_BGR8, frame.color_stride = static_cast<uint32_t>(im.bgr.step);
  frame.depth = im.depth.data, frame.depth_format = VRP_DEPTH_U16, frame.depth_stride = static_cast<uint32_t>(im.depth.step);
  frame.depth_scale = static_cast<float>(s.depth_scale_m);
  frame.capture_time_ns = capture_time_ns;
  frame.headset_pose = f.headset_pose ? &*f.headset_pose : nullptr;
  const int32_t status = vrp_tracker_process_frame(tracker, &frame);
  if (status != VRP_OK) throw sequence::Error("the tracker refused the frame: " + status_message(status));
}

// The results of the last frame the tracker tracked, as a record of the results file; `frames`
// maps capture times to the sequence's frames (in async mode the tracked frame is not the last given).
json read_record(vrp_tracker* tracker, const sequence::Sequence& s, const std::map<uint64_t, const sequence::FrameFiles*>& frames,
                 StageSums& sums, std::vector<std::string>& status_props) {
  json record;
  vrp_camera_pose camera{};
  camera.size = sizeof camera;
  if (vrp_tracker_get_camera_pose(tracker, &camera) == VRP_OK) {  // a board, or frames with the headset's pose
    record["camera"] = pose_json(camera.position, camera.orientation);
    record["camera"]["found"] = camera.tracking_state == VRP_TRACKING_TRACKING;
    record["camera"]["markers"] = 0;
  }
  vrp_localisation_info info{};
  info.size = sizeof info;
  if (s.has_board && vrp_tracker_get_localisation(tracker, &info) == VRP_OK) {
    record["camera"]["markers"] = info.markers;
    sums.add("localisation", info.localisation_us / 1000.0);
  }
  std::vector<vrp_prop_state> states(s.props.size());
  std::vector<std::vector<float>> weights(s.props.size(), std::vector<float>(kMaxWeights));
  status_props.clear();
  for (uint32_t i = 0; i < s.props.size(); ++i) {
    vrp_prop_state& st = states[i];
    st = vrp_prop_state{};
    st.size = sizeof st, st.weights = weights[i].data(), st.weight_capacity = kMaxWeights;
    vrp_tracker_get_result(tracker, i, &st);
    vrp_tracker_timings t{};
    t.size = sizeof t;
    vrp_tracker_get_timings(tracker, i, &t);
    const std::map<std::string, float> stage_ms = {{"segment", t.segment_us / 1000}, {"crop", t.crop_us / 1000},
                                                   {"network", t.network_us / 1000}, {"position", t.position_us / 1000},
                                                   {"refine", t.refine_us / 1000}, {"agreement", t.agreement_us / 1000}};
    for (const auto& [stage, ms] : stage_ms) sums.add(stage, ms);
    json p = pose_json(st.position, st.orientation);
    p["tracking_state"] = state_name(st.tracking_state);
    p["frame"] = st.frame == VRP_FRAME_WORLD ? "world" : "camera";
    p["confidence"] = st.confidence;
    p["weights"] = std::vector<float>(st.weights, st.weights + st.weight_count);
    p["stage_ms"] = stage_ms;
    record["props"][s.props[i].name] = p;
    if (i == 0) {
      const auto f = frames.find(st.capture_time_ns);
      record["capture_time_ns"] = st.capture_time_ns;
      record["index"] = f != frames.end() ? f->second->index : 0;
      record["timestamp_ns"] = f != frames.end() ? f->second->timestamp_ns : 0;
    }
    char text[96];
    if (st.tracking_state == VRP_TRACKING_TRACKING) std::snprintf(text, sizeof text, "%s %.2f", st.prop_id, st.confidence);
    else std::snprintf(text, sizeof text, "%s %s", st.prop_id, state_name(st.tracking_state));
    status_props.emplace_back(text);
  }
  ++sums.frames;
  return record;
}

vrp_tracker_counts tracker_counts(vrp_tracker* tracker) {
  vrp_tracker_counts c{};
  c.size = sizeof c;
  vrp_tracker_get_counts(tracker, &c);
  return c;
}

// Async mode: until the worker has taken every frame given (tracked, dropped or failed on).
void wait_for_worker(vrp_tracker* tracker, uint64_t submitted) {
  const auto give_up = Clock::now() + std::chrono::seconds(kWorkerWaitSeconds);
  while (Clock::now() < give_up) {
    const vrp_tracker_counts c = tracker_counts(tracker);
    if (c.processed + c.dropped + c.worker_errors >= submitted) return;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  std::fprintf(stderr, "vrprop-track: the tracker's worker is still busy after %d s\n", kWorkerWaitSeconds);
}

void print_status(double seconds, size_t done, size_t total, double fps, const StageSums& sums,
                  const std::vector<std::string>& props, const json& last) {
  std::string stages;
  for (const char* stage : kStages) {
    const auto it = sums.ms.find(stage);
    if (it == sums.ms.end()) continue;
    char part[48];
    std::snprintf(part, sizeof part, " %s %.1f", stage, it->second / static_cast<double>(std::max(1L, sums.frames)));
    stages += part;
  }
  std::string tracked;
  for (const auto& p : props) tracked += "  " + p;
  std::string camera;
  if (last.contains("camera"))
    camera = last["camera"]["found"].get<bool>() ? "  camera " + std::to_string(last["camera"]["markers"].get<int>()) + " markers"
                                                 : "  camera lost";
  std::fprintf(stderr, "vrprop-track: %6.1f s  frame %zu/%zu  %.1f fps  ms:%s |%s%s\n", seconds, done, total, fps, stages.c_str(),
               tracked.c_str(), camera.c_str());
}

bool write_results(const std::string& path, json doc) {
  std::ofstream out(path);
  out << doc.dump(1) << "\n";
  return static_cast<bool>(out);
}

}  // namespace

int main(int argc, char** argv) {
  const Args a = parse(argc, argv);
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  sequence::Sequence s;
  try {
    s = sequence::read(a.sequence_dir, a.props_dir);
  } catch (const sequence::Error& e) {
    usage(e.what());
  }
  Publishing pub = open_publishing(a);
  vrp_board_options board;
  vrp_tracker* tracker = create_tracker(a, s, board, pub.publisher);
  wait_for_subscriber(pub, s.props[0].name, a.wait_subscribers);
  if (!a.quiet)
    std::fprintf(stderr, "vrprop-track: %zu frames of %zu props from %s%s\n", s.frames.size(), s.props.size(),
                 a.sequence_dir.c_str(), pub.publisher ? (", publishing on rig " + a.rig).c_str() : "");

  json frames = json::array();
  uint64_t skipped = 0, submitted = 0, tracked = 0, seen_processed = 0;
  std::map<uint64_t, const sequence::FrameFiles*> by_capture;
  StageSums sums;
  std::vector<std::string> status_props;
  json last;
  bool first_pass = true;
  // Records the tracker's newest frame when it has tracked one since the last look.
  auto collect = [&] {
    const vrp_tracker_counts c = tracker_counts(tracker);
    if (c.processed == seen_processed) return;
    seen_processed = c.processed;
    last = read_record(tracker, s, by_capture, sums, status_props);
    ++tracked;
    if (first_pass) frames.push_back(last);
  };
  const auto start = Clock::now();
  auto status_start = start;
  for (; !g_stop && (first_pass || a.loop); first_pass = false) {
    const auto pass_start = Clock::now();
    const uint64_t pass_start_ns = wall_ns();
    for (size_t i = 0; i < s.frames.size() && !g_stop; ++i) {
      if (a.max_frames >= 0 && static_cast<long>(submitted + skipped) >= a.max_frames) { g_stop = true; break; }
      const sequence::FrameFiles& f = s.frames[i];
      const uint64_t offset_ns = f.timestamp_ns - s.frames.front().timestamp_ns;  // the sequence's clock, from its first frame
      try {
        const sequence::Images images = sequence::load(s, f);
        // --realtime: decoded first and handed over at the sequence's clock, stamped with it, as a camera
        // capturing at its own rate hands over frames ready (PNG decoding is the replay's cost; a tracker
        // that falls behind shows as latency); else stamped when handed over.
        if (a.realtime) std::this_thread::sleep_until(pass_start + std::chrono::nanoseconds(offset_ns));
        const uint64_t capture = a.realtime ? pass_start_ns + offset_ns : wall_ns();
        by_capture[capture] = &f;
        submit_frame(tracker, s, f, images, capture);
        ++submitted;
        collect();
      } catch (const sequence::Error& e) {
        ++skipped;
        std::fprintf(stderr, "vrprop-track: frame %llu skipped: %s\n", static_cast<unsigned long long>(f.index), e.what());
      }
      const auto now = Clock::now();
      const double since_status = std::chrono::duration<double>(now - status_start).count();
      if (!a.quiet && since_status >= kStatusEverySeconds) {
        print_status(std::chrono::duration<double>(now - start).count(), i + 1, s.frames.size(),
                     static_cast<double>(sums.frames) / since_status, sums, status_props, last);
        sums = StageSums{};
        status_start = now;
      }
    }
    if (a.async) {
      wait_for_worker(tracker, submitted);
      collect();  // the last frame the worker tracked
    }
  }
  const double seconds = std::chrono::duration<double>(Clock::now() - start).count();
  const vrp_tracker_counts counts = tracker_counts(tracker);
  const uint64_t published = pub.publisher ? counts.processed - counts.publish_errors : 0;
  json summary = {{"frames_submitted", submitted}, {"frames_tracked", counts.processed}, {"frames_dropped", counts.dropped},
                  {"frames_skipped", skipped}, {"frames_refused_by_tracker", counts.bad},
                  {"seconds", seconds}, {"fps", seconds > 0 ? static_cast<double>(counts.processed) / seconds : 0.0},
                  {"frames_published", published}, {"publish_errors", counts.publish_errors}, {"interrupted", g_stop.load()}};
  std::vector<std::string> names;
  for (const auto& p : s.props) names.push_back(p.name);
  const json doc = {{"format", "vrprop-results"}, {"format_version", 1}, {"sequence", a.sequence_dir},
                    {"props", names}, {"frames", frames}, {"summary", summary}};
  const bool written = write_results(a.out, doc);
  std::fprintf(stderr, "vrprop-track: %llu frames tracked in %.1f s (%.2f fps), %llu dropped, %llu skipped; %s%s\n",
               static_cast<unsigned long long>(counts.processed), seconds, summary["fps"].get<double>(),
               static_cast<unsigned long long>(counts.dropped), static_cast<unsigned long long>(skipped),
               written ? "results in " : "CANNOT WRITE ", a.out.c_str());
  vrp_tracker_destroy(tracker);  // first: the tracker publishes through the publisher until it is gone
  close_publishing(pub);
  return !written ? 2 : skipped ? 1 : 0;
}

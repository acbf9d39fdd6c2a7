// vrprop_scripted_publisher: publishes a deterministic, scripted motion of a few props through the
// C ABI. Used by the end-to-end tests and the transport benchmark, and handy for checking a
// subscriber without a camera.
//
//   vrprop_scripted_publisher [--rig lab] [--props cup,pizza:2] [--count 1000] [--rate 100 | --rate 0 (flood)]
//       [--listen | --connect] [--port 7447] [--endpoint tcp/127.0.0.1:7448 ...] [--config zenoh.json5]
//       [--wait-subscribers 10] [--settle-ms 300] [--log sent.jsonl] [--no-bundle] [--no-per-prop]
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <thread>
#include <vector>

#include "vrprop.h"

namespace {

struct PropSpec {
  std::string id;
  uint32_t weights = 0;
};

struct Args {
  std::string rig = "lab";
  std::vector<PropSpec> props = {{"cup", 0}, {"pizza", 2}};
  long count = 1000;
  double rate = 100;
  bool listen = true;
  int port = VRP_DEFAULT_PORT;
  std::vector<std::string> endpoints;
  std::string config_file;
  double wait_subscribers = 10;
  int settle_ms = 300;
  std::string log;
  bool bundle = true, per_prop = true;
};

[[noreturn]] void usage(const char* why) {
  std::fprintf(stderr, "vrprop_scripted_publisher: %s\n(see the comment at the top of scripted_publisher.cpp)\n", why);
  std::exit(2);
}

std::vector<PropSpec> parse_props(const std::string& text) {
  std::vector<PropSpec> out;
  size_t start = 0;
  while (start <= text.size()) {
    const size_t end = std::min(text.find(',', start), text.size());
    const std::string item = text.substr(start, end - start);
    const size_t colon = item.find(':');
    PropSpec p;
    p.id = item.substr(0, colon);
    if (colon != std::string::npos) p.weights = static_cast<uint32_t>(std::strtoul(item.c_str() + colon + 1, nullptr, 10));
    if (p.id.empty()) usage("--props: empty prop id");
    out.push_back(p);
    start = end + 1;
  }
  return out;
}

Args parse(int argc, char** argv) {
  Args a;
  for (int i = 1; i < argc; ++i) {
    const std::string k = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) usage(("missing value after " + k).c_str());
      return argv[++i];
    };
    if (k == "--rig") a.rig = value();
    else if (k == "--props") a.props = parse_props(value());
    else if (k == "--count") a.count = std::atol(value().c_str());
    else if (k == "--rate") a.rate = std::atof(value().c_str());
    else if (k == "--listen") a.listen = true;
    else if (k == "--connect") a.listen = false;
    else if (k == "--port") a.port = std::atoi(value().c_str());
    else if (k == "--endpoint") a.endpoints.push_back(value());
    else if (k == "--config") a.config_file = value();
    else if (k == "--wait-subscribers") a.wait_subscribers = std::atof(value().c_str());
    else if (k == "--settle-ms") a.settle_ms = std::atoi(value().c_str());
    else if (k == "--log") a.log = value();
    else if (k == "--no-bundle") a.bundle = false;
    else if (k == "--no-per-prop") a.per_prop = false;
    else usage(("unknown option " + k).c_str());
  }
  return a;
}

uint64_t now_ns() {
  return static_cast<uint64_t>(
      std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::system_clock::now().time_since_epoch()).count());
}

// The script: smooth motion and deformation, a function of the frame index alone.
void script(long frame, size_t k, uint32_t n_weights, vrp_prop_state* s, float* weights) {
  const double t = static_cast<double>(frame), kk = static_cast<double>(k);
  const double ax = 1, ay = 2, az = 3 + kk, an = std::sqrt(ax * ax + ay * ay + az * az);
  const double angle = 0.01 * t + kk, h = std::sin(angle / 2);
  s->orientation[0] = static_cast<float>(ax / an * h);
  s->orientation[1] = static_cast<float>(ay / an * h);
  s->orientation[2] = static_cast<float>(az / an * h);
  s->orientation[3] = static_cast<float>(std::cos(angle / 2));
  s->position[0] = static_cast<float>(0.1 * std::sin(0.02 * t + kk));
  s->position[1] = static_cast<float>(0.05 * std::cos(0.02 * t));
  s->position[2] = static_cast<float>(0.6 + 0.1 * kk);
  for (uint32_t j = 0; j < n_weights; ++j) weights[j] = static_cast<float>(0.5 + 0.5 * std::sin(0.03 * t + j));
  s->weights = weights;
  s->weight_count = n_weights;
  s->confidence = 0.9f;
  s->frame = VRP_FRAME_WORLD;
  s->tracking_state = VRP_TRACKING_TRACKING;
}

void log_state(FILE* f, const vrp_prop_state& s, uint64_t sequence) {
  std::fprintf(f, "{\"prop_id\":\"%s\",\"sequence\":%llu,\"capture_time_ns\":%llu,\"position\":[%.9g,%.9g,%.9g],"
                  "\"orientation\":[%.9g,%.9g,%.9g,%.9g],\"weights\":[",
               s.prop_id, static_cast<unsigned long long>(sequence), static_cast<unsigned long long>(s.capture_time_ns),
               s.position[0], s.position[1], s.position[2], s.orientation[0], s.orientation[1], s.orientation[2],
               s.orientation[3]);
  for (uint32_t j = 0; j < s.weight_count; ++j) std::fprintf(f, "%s%.9g", j ? "," : "", s.weights[j]);
  std::fprintf(f, "]}\n");
}

int fail(const char* what) {
  std::fprintf(stderr, "vrprop_scripted_publisher: %s: %s\n", what, vrp_last_error());
  return 1;
}

}  // namespace

int main(int argc, char** argv) {
  const Args a = parse(argc, argv);
  std::string config;
  if (!a.endpoints.empty()) {
    config = std::string(R"({"mode":"peer",")") + (a.listen ? "listen" : "connect") + R"(":{"endpoints":[)";
    for (size_t i = 0; i < a.endpoints.size(); ++i) config += (i ? ",\"" : "\"") + a.endpoints[i] + "\"";
    config += R"(]},"scouting":{"multicast":{"enabled":false}},"transport":{"link":{"tx":{"queue":{"size":{"data":16}}}}}})";
  }
  vrp_session_options so;
  vrp_session_options_default(&so);
  so.loopback_listen = a.listen ? 1 : 0;
  so.loopback_port = static_cast<uint16_t>(a.port);
  if (!config.empty()) so.config_json5 = config.c_str();
  if (!a.config_file.empty()) so.config_file = a.config_file.c_str();
  vrp_session* session = nullptr;
  if (vrp_session_open(&so, &session) != VRP_OK) return fail("opening the zenoh session");

  vrp_publisher_options po;
  vrp_publisher_options_default(&po);
  po.rig = a.rig.c_str();
  po.publish_bundle = a.bundle;
  po.publish_per_prop = a.per_prop;
  vrp_publisher* pub = nullptr;
  if (vrp_publisher_create(session, &po, &pub) != VRP_OK) return fail("creating the publisher");
  for (const auto& p : a.props)
    if (vrp_publisher_declare_prop(pub, p.id.c_str()) != VRP_OK) return fail("declaring a prop");

  // What is published before a subscriber has joined is lost; wait for one (then a moment more,
  // so that a second subscriber connecting at the same time is matched too).
  const auto give_up = std::chrono::steady_clock::now() + std::chrono::duration<double>(a.wait_subscribers);
  int32_t matching = 0;
  while (a.wait_subscribers > 0 && std::chrono::steady_clock::now() < give_up) {
    if (vrp_publisher_matching(pub, a.per_prop ? a.props[0].id.c_str() : nullptr, &matching) != VRP_OK) return fail("matching");
    if (matching) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  if (a.wait_subscribers > 0 && !matching) std::fprintf(stderr, "vrprop_scripted_publisher: no subscriber after %.1f s, publishing anyway\n", a.wait_subscribers);
  std::this_thread::sleep_for(std::chrono::milliseconds(a.settle_ms));

  FILE* log = a.log.empty() ? nullptr : std::fopen(a.log.c_str(), "w");
  if (!a.log.empty() && log == nullptr) {
    std::fprintf(stderr, "vrprop_scripted_publisher: cannot write %s\n", a.log.c_str());
    return 1;
  }
  std::vector<vrp_prop_state> states(a.props.size());
  std::vector<std::vector<float>> weights(a.props.size());
  for (size_t k = 0; k < a.props.size(); ++k) weights[k].resize(a.props[k].weights);
  const auto period = a.rate > 0 ? std::chrono::duration<double>(1.0 / a.rate) : std::chrono::duration<double>(0);
  const auto t0 = std::chrono::steady_clock::now();
  long errors = 0;
  for (long frame = 0; frame < a.count; ++frame) {
    if (a.rate > 0) std::this_thread::sleep_until(t0 + std::chrono::duration_cast<std::chrono::steady_clock::duration>(period * frame));
    const uint64_t capture = now_ns();
    for (size_t k = 0; k < a.props.size(); ++k) {
      states[k] = vrp_prop_state{};
      states[k].size = sizeof(vrp_prop_state);
      std::snprintf(states[k].prop_id, sizeof states[k].prop_id, "%s", a.props[k].id.c_str());
      states[k].capture_time_ns = capture;
      script(frame, k, a.props[k].weights, &states[k], weights[k].data());
    }
    if (vrp_publisher_publish(pub, states.data(), static_cast<uint32_t>(states.size())) != VRP_OK) {
      ++errors;
      std::fprintf(stderr, "vrprop_scripted_publisher: frame %ld: %s\n", frame, vrp_last_error());
      continue;
    }
    if (log)
      for (const auto& s : states) log_state(log, s, static_cast<uint64_t>(frame));
  }
  if (log) std::fclose(log);
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::fprintf(stderr, "vrprop_scripted_publisher: %ld frames of %zu props in %.3f s (%ld errors)\n", a.count, a.props.size(), secs, errors);
  // Let the last express messages leave before the session closes.
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  vrp_publisher_destroy(pub);
  vrp_session_close(session);
  return errors ? 1 : 0;
}

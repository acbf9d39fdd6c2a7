// vrp_publisher_*: numbers, stamps, encodes and sends prop states and camera poses on the key
// expressions of protocol/README.md §1. Buffers are reused, so a steady stream allocates nothing.
#include <algorithm>
#include <chrono>
#include <memory>
#include <string>
#include <unordered_map>
#include <vector>

#include "core/abi_checks.hpp"
#include "protocol/abi_convert.hpp"
#include "transport/session.hpp"
#include "transport/shim_call.hpp"

namespace {

using vrp::Error;
using vrp::transport::check_shim;

uint64_t now_ns() {
  return static_cast<uint64_t>(
      std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::system_clock::now().time_since_epoch()).count());
}

bool valid_name(const std::string& s) {
  if (s.empty() || s.size() > VRP_MAX_PROP_ID) return false;
  for (char c : s)
    if (!((c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_' || c == '-')) return false;
  return true;
}

// A zenoh publisher declared on first use and undeclared with its owner.
struct LazyPublisher {
  VrpzPublisher* zenoh = nullptr;
  ~LazyPublisher() { vrpz_publisher_undeclare(zenoh); }
  VrpzPublisher* get(VrpzSession* s, const std::string& key) {
    if (zenoh == nullptr) check_shim(vrpz_publisher_declare(s, key.c_str(), &zenoh));
    return zenoh;
  }
};

struct PropChannel {
  LazyPublisher publisher;
  VrpzToken* token = nullptr;  // liveliness: the prop is live while this exists
  uint64_t next_sequence = 0;
  ~PropChannel() { vrpz_token_undeclare(token); }
};

}  // namespace

struct vrp_publisher {
  vrp_session* session = nullptr;
  std::string rig;
  bool per_prop = true;
  bool bundle = true;
  std::unordered_map<std::string, PropChannel> props;
  LazyPublisher bundle_publisher;
  LazyPublisher camera_publisher;
  uint64_t bundle_sequence = 0;
  uint64_t camera_sequence = 0;
  std::vector<vrp::protocol::RecordInput> inputs;
  std::vector<PropChannel*> channels;
  std::vector<uint8_t> buffer;

  std::string prop_key(const std::string& id) const { return "vrprop/" + rig + "/prop/" + id + "/state"; }
  std::string token_key(const std::string& id) const { return "vrprop/" + rig + "/prop/" + id; }

  PropChannel& channel(const std::string& id) {
    auto it = props.find(id);
    if (it != props.end()) return it->second;
    if (!valid_name(id)) throw Error(VRP_ERROR_INVALID_ARGUMENT, "prop id '" + id + "': 1-64 characters from [A-Za-z0-9_-]");
    PropChannel& c = props[id];
    try {
      c.publisher.get(session->zenoh, prop_key(id));
      check_shim(vrpz_token_declare(session->zenoh, token_key(id).c_str(), &c.token));
    } catch (...) {
      props.erase(id);
      throw;
    }
    return c;
  }

  void put(VrpzPublisher* p, size_t n) { check_shim(vrpz_publisher_put(p, buffer.data(), n)); }
};

namespace {

void publisher_defaults(vrp_publisher_options* o) {
  *o = vrp_publisher_options{};
  o->size = sizeof(vrp_publisher_options);
  o->rig = "default";
  o->publish_per_prop = 1;
  o->publish_bundle = 1;
}

}  // namespace

extern "C" int32_t vrp_publisher_options_init(vrp_publisher_options* o, uint32_t size) {
  return vrp::guard("vrp_publisher_options_init", [&] {
    vrp::init_versioned(o, size, sizeof(vrp_publisher_options), "vrp_publisher_options", publisher_defaults);
  });
}

extern "C" int32_t vrp_publisher_create(vrp_session* session, const vrp_publisher_options* o, vrp_publisher** out) {
  return vrp::guard("vrp_publisher_create", [&] {
    vrp::require(out, "publisher (output)");
    *out = nullptr;
    vrp::require(session, "session");
    vrp::require(o, "options");
    vrp::require_size(o->size, sizeof(vrp_publisher_options), "vrp_publisher_options");
    auto p = std::make_unique<vrp_publisher>();
    p->session = session;
    p->rig = o->rig ? o->rig : "default";
    if (!valid_name(p->rig)) throw Error(VRP_ERROR_INVALID_ARGUMENT, "rig '" + p->rig + "': 1-64 characters from [A-Za-z0-9_-]");
    p->per_prop = o->publish_per_prop != 0;
    p->bundle = o->publish_bundle != 0;
    if (!p->per_prop && !p->bundle) throw Error(VRP_ERROR_INVALID_ARGUMENT, "options publish neither per prop nor as a bundle");
    *out = p.release();
  });
}

extern "C" int32_t vrp_publisher_destroy(vrp_publisher* publisher) {
  return vrp::guard("vrp_publisher_destroy", [&] { delete publisher; });
}

extern "C" int32_t vrp_publisher_declare_prop(vrp_publisher* publisher, const char* prop_id) {
  return vrp::guard("vrp_publisher_declare_prop", [&] {
    vrp::require(publisher, "publisher");
    publisher->channel(vrp::require(prop_id, "prop_id"));
  });
}

extern "C" int32_t vrp_publisher_set_prop_live(vrp_publisher* publisher, const char* prop_id, int32_t live) {
  return vrp::guard("vrp_publisher_set_prop_live", [&] {
    vrp::require(publisher, "publisher");
    PropChannel& c = publisher->channel(vrp::require(prop_id, "prop_id"));
    if (live && c.token == nullptr) {
      check_shim(vrpz_token_declare(publisher->session->zenoh, publisher->token_key(prop_id).c_str(), &c.token));
    } else if (!live && c.token != nullptr) {
      vrpz_token_undeclare(c.token);
      c.token = nullptr;
    }
  });
}

extern "C" int32_t vrp_publisher_publish(vrp_publisher* p, const vrp_prop_state* states, uint32_t count) {
  return vrp::guard("vrp_publisher_publish", [&] {
    namespace proto = vrp::protocol;
    vrp::require(p, "publisher");
    if (count > 0) vrp::require(states, "states");
    if (count > VRP_MAX_BUNDLE) throw Error(VRP_ERROR_INVALID_ARGUMENT, "more than VRP_MAX_BUNDLE states");
    p->inputs.clear();
    p->channels.clear();
    const uint64_t stamp = now_ns();
    for (uint32_t i = 0; i < count; ++i) {
      const std::string where = "states[" + std::to_string(i) + "]";
      proto::RecordInput in = proto::record_input(states[i], where.c_str());
      for (const auto& prev : p->inputs)
        if (prev.prop_id == in.prop_id) throw Error(VRP_ERROR_INVALID_ARGUMENT, where + ": prop '" + std::string(in.prop_id) + "' appears twice");
      PropChannel& c = p->channel(std::string(in.prop_id));
      in.sequence = c.next_sequence;
      in.publish_time_ns = stamp;
      p->inputs.push_back(in);
      p->channels.push_back(&c);
    }
    // Encode the bundle first even when it is not sent: it validates every state, so a bad one
    // stops the call before anything went out.
    p->buffer.resize(proto::frame_bundle_size(p->inputs.data(), p->inputs.size()));
    proto::DecodeStatus st;
    const size_t bundle_size = proto::encode_frame_bundle(p->inputs.data(), p->inputs.size(), p->buffer.data(), p->buffer.size(), &st);
    if (bundle_size == 0) throw Error(VRP_ERROR_INVALID_ARGUMENT, "invalid state: " + st.detail);
    if (p->bundle) p->put(p->bundle_publisher.get(p->session->zenoh, "vrprop/" + p->rig + "/frame"), bundle_size);
    if (p->per_prop) {
      for (size_t i = 0; i < p->inputs.size(); ++i) {
        p->buffer.resize(std::max(p->buffer.size(), proto::prop_state_size(p->inputs[i])));
        const size_t n = proto::encode_prop_state(p->inputs[i], p->buffer.data(), p->buffer.size(), &st);
        p->put(p->channels[i]->publisher.zenoh, n);
      }
    }
    for (PropChannel* c : p->channels) ++c->next_sequence;
  });
}

extern "C" int32_t vrp_publisher_publish_camera_pose(vrp_publisher* p, const vrp_camera_pose* pose) {
  return vrp::guard("vrp_publisher_publish_camera_pose", [&] {
    vrp::require(p, "publisher");
    vrp::protocol::CameraPoseValue v = vrp::protocol::camera_pose_input(*vrp::require(pose, "pose"));
    v.sequence = p->camera_sequence;
    v.publish_time_ns = now_ns();
    p->buffer.resize(std::max<size_t>(p->buffer.size(), vrp::protocol::kHeaderSize + vrp::protocol::kCameraPoseSize));
    vrp::protocol::DecodeStatus st;
    const size_t n = vrp::protocol::encode_camera_pose(v, p->buffer.data(), p->buffer.size(), &st);
    if (n == 0) throw Error(VRP_ERROR_INVALID_ARGUMENT, "invalid camera pose: " + st.detail);
    p->put(p->camera_publisher.get(p->session->zenoh, "vrprop/" + p->rig + "/camera/pose"), n);
    ++p->camera_sequence;
  });
}

extern "C" int32_t vrp_publisher_matching(vrp_publisher* p, const char* prop_id, int32_t* matching) {
  return vrp::guard("vrp_publisher_matching", [&] {
    vrp::require(p, "publisher");
    vrp::require(matching, "matching");
    VrpzPublisher* z = nullptr;
    if (prop_id == nullptr) {
      z = p->bundle_publisher.get(p->session->zenoh, "vrprop/" + p->rig + "/frame");
    } else {
      auto it = p->props.find(prop_id);
      if (it == p->props.end())
        throw Error(VRP_ERROR_INVALID_ARGUMENT, std::string("prop '") + prop_id + "' was never declared or published");
      z = it->second.publisher.zenoh;
    }
    check_shim(vrpz_publisher_matching(z, matching));
  });
}

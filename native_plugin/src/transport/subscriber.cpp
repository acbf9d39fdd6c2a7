// vrp_subscriber_*: raw samples of a key expression, handed to the caller's callback (callback
// mode) or kept in a bounded queue the caller polls (queue mode).
#include <chrono>
#include <cstring>
#include <memory>

#include "core/abi_checks.hpp"
#include "transport/sample_queue.hpp"
#include "transport/session.hpp"
#include "transport/shim_call.hpp"

using vrp::transport::Sample;
using vrp::transport::SampleQueue;

struct vrp_subscriber {
  VrpzSubscriber* zenoh = nullptr;
  std::shared_ptr<SampleQueue> queue;  // queue mode only
};

namespace {

int64_t now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::system_clock::now().time_since_epoch()).count();
}

// Queue mode's callbacks: ctx is a heap shared_ptr to the queue, released by the drop callback.
void queue_sample(void* ctx, const char* key, size_t key_len, const uint8_t* data, size_t size) {
  Sample s;
  s.received_time_ns = now_ns();
  s.key.assign(key, key_len);
  s.data.assign(data, data + size);
  (*static_cast<std::shared_ptr<SampleQueue>*>(ctx))->push(std::move(s));
}

void queue_drop(void* ctx) { delete static_cast<std::shared_ptr<SampleQueue>*>(ctx); }

void subscriber_defaults(vrp_subscriber_options* o) {
  *o = vrp_subscriber_options{};
  o->size = sizeof(vrp_subscriber_options);
  o->key_expr = "vrprop/**";
  o->queue_capacity = 1024;
}

}  // namespace

extern "C" int32_t vrp_subscriber_options_init(vrp_subscriber_options* o, uint32_t size) {
  return vrp::guard("vrp_subscriber_options_init", [&] {
    vrp::init_versioned(o, size, sizeof(vrp_subscriber_options), "vrp_subscriber_options", subscriber_defaults);
  });
}

extern "C" int32_t vrp_subscriber_create(vrp_session* session, const vrp_subscriber_options* o, vrp_subscriber** out) {
  // In callback mode on_drop must run exactly once whatever happens; once the shim has the
  // callbacks, it owns that.
  bool shim_owns_drop = false;
  const int32_t status = vrp::guard("vrp_subscriber_create", [&] {
    vrp::require(out, "subscriber (output)");
    *out = nullptr;
    vrp::require(o, "options");
    vrp::require_size(o->size, sizeof(vrp_subscriber_options), "vrp_subscriber_options");
    vrp::require(session, "session");
    auto sub = std::make_unique<vrp_subscriber>();
    vrpz_sample_fn call = o->on_sample;
    vrpz_drop_fn drop = o->on_drop;
    void* ctx = o->ctx;
    if (call == nullptr) {
      sub->queue = std::make_shared<SampleQueue>(o->queue_capacity ? o->queue_capacity : 1024);
      call = &queue_sample;
      drop = &queue_drop;
      ctx = new std::shared_ptr<SampleQueue>(sub->queue);
    }
    shim_owns_drop = true;
    vrp::transport::check_shim(
        vrpz_subscriber_declare(session->zenoh, o->key_expr ? o->key_expr : "vrprop/**", call, drop, ctx, &sub->zenoh));
    *out = sub.release();
  });
  if (status != VRP_OK && !shim_owns_drop && o != nullptr && o->on_sample != nullptr && o->on_drop != nullptr)
    o->on_drop(o->ctx);
  return status;
}

extern "C" int32_t vrp_subscriber_poll(vrp_subscriber* sub, uint32_t timeout_ms, char* key, uint32_t key_capacity,
                                       uint8_t* data, uint32_t data_capacity, vrp_sample_info* info) {
  int32_t result = VRP_NO_SAMPLE;
  const int32_t status = vrp::guard("vrp_subscriber_poll", [&] {
    vrp::require(sub, "subscriber");
    vrp::require(info, "info");
    vrp::require_size(info->size, sizeof(vrp_sample_info), "vrp_sample_info");
    if (!sub->queue) throw vrp::Error(VRP_ERROR_INVALID_ARGUMENT, "the subscriber is in callback mode (on_sample set): nothing to poll");
    sub->queue->with_front(std::chrono::milliseconds(timeout_ms), [&](const Sample& s, uint64_t dropped) {
      info->key_length = static_cast<uint32_t>(s.key.size());
      info->data_length = static_cast<uint32_t>(s.data.size());
      info->received_time_ns = s.received_time_ns;
      info->dropped = dropped;
      if ((key == nullptr && key_capacity) || (data == nullptr && data_capacity) || key_capacity < s.key.size() + 1 ||
          data_capacity < s.data.size()) {
        result = VRP_ERROR_BUFFER_TOO_SMALL;
        return false;
      }
      std::memcpy(key, s.key.data(), s.key.size());
      key[s.key.size()] = '\0';
      if (!s.data.empty()) std::memcpy(data, s.data.data(), s.data.size());
      result = VRP_OK;
      return true;
    });
    if (result == VRP_ERROR_BUFFER_TOO_SMALL)
      throw vrp::Error(VRP_ERROR_BUFFER_TOO_SMALL, "the sample needs " + std::to_string(info->key_length + 1) + " key bytes and " +
                                                       std::to_string(info->data_length) + " data bytes");
  });
  return status != VRP_OK ? status : result;
}

extern "C" int32_t vrp_subscriber_destroy(vrp_subscriber* subscriber) {
  return vrp::guard("vrp_subscriber_destroy", [&] {
    if (subscriber == nullptr) return;
    VrpzSubscriber* z = subscriber->zenoh;
    delete subscriber;
    vrp::transport::check_shim(vrpz_subscriber_undeclare(z));
  });
}

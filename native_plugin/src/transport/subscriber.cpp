// vrp_subscriber_*: raw samples of a key expression, handed to the caller's callback.
#include "core/abi_checks.hpp"
#include "transport/session.hpp"
#include "transport/shim_call.hpp"

struct vrp_subscriber {
  VrpzSubscriber* zenoh;
};

extern "C" void vrp_subscriber_options_default(vrp_subscriber_options* o) {
  if (o == nullptr) return;
  *o = vrp_subscriber_options{};
  o->size = sizeof(vrp_subscriber_options);
  o->key_expr = "vrprop/**";
}

extern "C" int32_t vrp_subscriber_create(vrp_session* session, const vrp_subscriber_options* o, vrp_subscriber** out) {
  // on_drop must run exactly once whatever happens; once the shim has the callbacks, it owns that.
  bool shim_owns_drop = false;
  const int32_t status = vrp::guard("vrp_subscriber_create", [&] {
    vrp::require(out, "subscriber (output)");
    *out = nullptr;
    vrp::require(o, "options");
    vrp::require_size(o->size, sizeof(vrp_subscriber_options), "vrp_subscriber_options");
    vrp::require(session, "session");
    if (o->on_sample == nullptr) throw vrp::Error(VRP_ERROR_INVALID_ARGUMENT, "options.on_sample is NULL");
    VrpzSubscriber* z = nullptr;
    shim_owns_drop = true;
    vrp::transport::check_shim(vrpz_subscriber_declare(session->zenoh, o->key_expr ? o->key_expr : "vrprop/**",
                                                       o->on_sample, o->on_drop, o->ctx, &z));
    *out = new vrp_subscriber{z};
  });
  if (status != VRP_OK && !shim_owns_drop && o != nullptr && o->on_drop != nullptr) o->on_drop(o->ctx);
  return status;
}

extern "C" int32_t vrp_subscriber_destroy(vrp_subscriber* subscriber) {
  return vrp::guard("vrp_subscriber_destroy", [&] {
    if (subscriber == nullptr) return;
    VrpzSubscriber* z = subscriber->zenoh;
    delete subscriber;
    vrp::transport::check_shim(vrpz_subscriber_undeclare(z));
  });
}

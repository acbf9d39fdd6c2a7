// vrp_session_*: a zenoh session opened from a JSON5 config, a config file, or the loopback default.
#include <fstream>
#include <sstream>
#include <string>

#include "core/abi_checks.hpp"
#include "transport/session.hpp"
#include "transport/shim_call.hpp"

namespace {

// Multicast scouting is off: the default scouts the whole LAN, which a loopback set-up never wants.
// zenoh keeps 2 batches per priority queue and drops an express message that waits over 1 ms for
// one: on a busy 2-core machine that lost a few poses in 10 000 at 1 kHz, so the queue is deeper.
std::string loopback_config(bool listen, uint16_t port) {
  return std::string(R"({"mode":"peer",")") + (listen ? "listen" : "connect") + R"(":{"endpoints":["tcp/127.0.0.1:)" +
         std::to_string(port) +
         R"("]},"scouting":{"multicast":{"enabled":false}},"transport":{"link":{"tx":{"queue":{"size":{"data":16}}}}}})";
}

std::string read_config_file(const char* path) {
  std::ifstream f(path);
  if (!f) throw vrp::Error(VRP_ERROR_IO, std::string("cannot read zenoh config file '") + path + "'");
  std::ostringstream text;
  text << f.rdbuf();
  return text.str();
}

void session_defaults(vrp_session_options* o) {
  *o = vrp_session_options{};
  o->size = sizeof(vrp_session_options);
  o->api_version = VRP_API_VERSION;
  o->loopback_port = VRP_DEFAULT_PORT;
}

}  // namespace

extern "C" int32_t vrp_session_options_init(vrp_session_options* o, uint32_t size) {
  return vrp::guard("vrp_session_options_init", [&] {
    vrp::init_versioned(o, size, sizeof(vrp_session_options), "vrp_session_options", session_defaults);
  });
}

extern "C" int32_t vrp_session_open(const vrp_session_options* o, vrp_session** out) {
  return vrp::guard("vrp_session_open", [&] {
    vrp::require(out, "session (output)");
    *out = nullptr;
    vrp::require(o, "options");
    vrp::require_size(o->size, sizeof(vrp_session_options), "vrp_session_options");
    if (vrp_check_api_version(o->api_version) != VRP_OK) throw vrp::Error(VRP_ERROR_VERSION_MISMATCH, vrp_last_error());
    std::string config;
    if (o->config_json5 != nullptr) config = o->config_json5;
    else if (o->config_file != nullptr) config = read_config_file(o->config_file);
    else config = loopback_config(o->loopback_listen != 0, o->loopback_port ? o->loopback_port : VRP_DEFAULT_PORT);
    VrpzSession* z = nullptr;
    vrp::transport::check_shim(vrpz_session_open(config.c_str(), &z));
    *out = new vrp_session{z};
  });
}

extern "C" int32_t vrp_session_close(vrp_session* session) {
  return vrp::guard("vrp_session_close", [&] {
    if (session == nullptr) return;
    VrpzSession* z = session->zenoh;
    delete session;
    vrp::transport::check_shim(vrpz_session_close(z));
  });
}

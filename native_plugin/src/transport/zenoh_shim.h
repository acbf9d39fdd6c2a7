/* The C ABI of our Rust zenoh shim (native_plugin/zenoh_shim/src/lib.rs). Internal to the plugin:
 * C and C# clients use vrprop.h, never these. Statuses are vrp_status values. */
#ifndef VRPROP_ZENOH_SHIM_H
#define VRPROP_ZENOH_SHIM_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define VRPZ_ABI_VERSION 2u

typedef struct VrpzSession VrpzSession;
typedef struct VrpzPublisher VrpzPublisher;
typedef struct VrpzSubscriber VrpzSubscriber;
typedef struct VrpzToken VrpzToken;

typedef void (*vrpz_sample_fn)(void* ctx, const char* key, size_t key_len, const uint8_t* data, size_t len);
typedef void (*vrpz_drop_fn)(void* ctx);

uint32_t vrpz_abi_version(void);
const char* vrpz_zenoh_version(void);
const char* vrpz_last_error(void);

int32_t vrpz_session_open(const char* config_json5, VrpzSession** out);
int32_t vrpz_session_close(VrpzSession* session);

int32_t vrpz_publisher_declare(VrpzSession* session, const char* key_expr, VrpzPublisher** out);
int32_t vrpz_publisher_put(VrpzPublisher* publisher, const uint8_t* data, size_t len);
int32_t vrpz_publisher_matching(VrpzPublisher* publisher, int32_t* matching);
int32_t vrpz_publisher_undeclare(VrpzPublisher* publisher);

int32_t vrpz_subscriber_declare(VrpzSession* session, const char* key_expr, vrpz_sample_fn call, vrpz_drop_fn drop,
                                void* ctx, VrpzSubscriber** out);
int32_t vrpz_subscriber_undeclare(VrpzSubscriber* subscriber);

int32_t vrpz_token_declare(VrpzSession* session, const char* key_expr, VrpzToken** out);
int32_t vrpz_token_undeclare(VrpzToken* token);

#ifdef __cplusplus
}
#endif

#endif

/*
 * vrprop.h — the C ABI of the VRProp native plugin.
 *
 * This header is the reference manual. Conventions (learned from OpenXR, zenoh-c, librealsense):
 *  - every public name starts with vrp_ / VRP_;
 *  - every call that can fail returns a vrp_status; VRP_OK is 0, errors are negative;
 *  - vrp_last_error() gives the detailed message of the last failing call on this thread;
 *  - no C++ exception ever crosses this boundary;
 *  - objects are opaque handles, created with *_create(options, &handle) and freed with *_destroy;
 *  - structs start with their own size so new fields can be appended without breaking callers
 *    compiled against an older header: any size from the struct's first version up is accepted;
 *    fields past the caller's size take their defaults (inputs) or are left unwritten (outputs);
 *  - options structs get their defaults from vrp_<name>_options_init(&o, size), which writes only the
 *    first `size` bytes (the caller's sizeof, at least the first version's; smaller, or NULL, is
 *    VRP_ERROR_INVALID_ARGUMENT) and sets o.size to the bytes written; vrp_<name>_options_default(&o)
 *    is the inline that passes sizeof o, so a caller's own version of the struct is never written past.
 *
 * Thread-safety is stated per function. Functions documented as "any thread" may be called
 * concurrently.
 */
#ifndef VRPROP_H
#define VRPROP_H

#include <stddef.h>
#include <stdint.h>

#if defined(_WIN32)
#  if defined(VRP_BUILDING_LIBRARY)
#    define VRP_API __declspec(dllexport)
#  else
#    define VRP_API __declspec(dllimport)
#  endif
#else
#  define VRP_API __attribute__((visibility("default")))
#endif

#ifdef __cplusplus
extern "C" {
#endif

/* ---------------------------------------------------------------------------------------------
 * Versions
 * ------------------------------------------------------------------------------------------- */

/** Packs an API version: major in bits 22..31, minor in 12..21, patch in 0..11. */
#define VRP_MAKE_VERSION(major, minor, patch) \
  ((((uint32_t)(major)) << 22) | (((uint32_t)(minor)) << 12) | ((uint32_t)(patch)))
#define VRP_VERSION_MAJOR(v) ((uint32_t)(v) >> 22)
#define VRP_VERSION_MINOR(v) (((uint32_t)(v) >> 12) & 0x3FFu)
#define VRP_VERSION_PATCH(v) ((uint32_t)(v) & 0xFFFu)

/**
 * The ABI version this header describes. Creation functions take it and fail with
 * VRP_ERROR_VERSION_MISMATCH when the library's major version differs, or when the caller's
 * minor version is newer than the library's (the caller would use fields the library lacks).
 */
#define VRP_API_VERSION VRP_MAKE_VERSION(0, 4, 0)  /* 0.2: the tracker; 0.3: options from vrp_*_options_init; 0.4: prop_threads */

/** The ABI version the loaded library implements. Any thread. */
VRP_API uint32_t vrp_api_version(void);

/** The product version of the loaded library, e.g. "0.1.0" (static storage). Any thread. */
VRP_API const char* vrp_version_string(void);

/**
 * One line naming this build and what it links, e.g.
 * "vrprop 0.1.0 (api 0.1.0; onnxruntime 1.29.0; zenoh 1.10.2)". Static storage. Any thread.
 */
VRP_API const char* vrp_build_info(void);

/**
 * Checks that a caller compiled against `caller_api_version` can use this library.
 * Returns VRP_OK or VRP_ERROR_VERSION_MISMATCH (with vrp_last_error() saying why). Any thread.
 */
VRP_API int32_t vrp_check_api_version(uint32_t caller_api_version);

/* ---------------------------------------------------------------------------------------------
 * Status codes and errors
 * ------------------------------------------------------------------------------------------- */

/** Result of every fallible call. Values are stable across versions; new ones are appended. */
typedef enum vrp_status {
  VRP_OK = 0,
  VRP_NO_SAMPLE = 1,                /**< not an error: vrp_subscriber_poll found nothing in time */
  VRP_ERROR_INVALID_ARGUMENT = -1,  /**< a NULL pointer, a wrong size field, a value out of range */
  VRP_ERROR_VERSION_MISMATCH = -2,  /**< VRP_API_VERSION of the caller is incompatible */
  VRP_ERROR_OUT_OF_MEMORY = -3,
  VRP_ERROR_BUFFER_TOO_SMALL = -4,  /**< a caller buffer cannot hold the result; count says how many */
  VRP_ERROR_DECODE = -5,            /**< a malformed protocol message */
  VRP_ERROR_TRANSPORT = -6,         /**< zenoh failed (session, publisher, subscriber) */
  VRP_ERROR_IO = -7,                /**< a file could not be read or written */
  VRP_ERROR_BAD_BUNDLE = -8,        /**< a prop bundle is missing a file or has a bad field */
  VRP_ERROR_INFERENCE = -9,         /**< ONNX Runtime failed */
  VRP_ERROR_BAD_FRAME = -10,        /**< a frame's pixels, sizes or formats are unusable; the tracker is unchanged */
  VRP_ERROR_INTERNAL = -100         /**< a bug in the library; the message says where */
} vrp_status;

/** A short constant name for a status, e.g. "VRP_ERROR_DECODE". Never NULL. Any thread. */
VRP_API const char* vrp_status_string(int32_t status);

/**
 * The detailed message of the last call on this thread that failed, or "" if none has.
 * Valid until the next vrp_ call on the same thread. Never NULL.
 */
VRP_API const char* vrp_last_error(void);

/* ---------------------------------------------------------------------------------------------
 * Protocol v1 values (protocol/README.md)
 * ------------------------------------------------------------------------------------------- */

#define VRP_MAX_PROP_ID 64     /**< characters in a prop id, from [A-Za-z0-9_-] */
#define VRP_MAX_WEIGHTS 1024   /**< blend-shape weights per prop */
#define VRP_MAX_BUNDLE 256     /**< prop records in one frame bundle */
#define VRP_DEFAULT_PORT 7447  /**< loopback TCP port of the default session config */

typedef enum vrp_frame {
  VRP_FRAME_CAMERA = 0,  /**< OpenCV camera frame: x right, y down, z forward */
  VRP_FRAME_WORLD = 1    /**< ArUco board frame, origin at the board centre */
} vrp_frame;

typedef enum vrp_tracking_state {
  VRP_TRACKING_LOST = 0,
  VRP_TRACKING_TRACKING = 1,
  VRP_TRACKING_PREDICTED = 2  /**< extrapolated this frame, not measured */
} vrp_tracking_state;

typedef enum vrp_message_type {
  VRP_MESSAGE_PROP_STATE = 1,
  VRP_MESSAGE_FRAME_BUNDLE = 2,
  VRP_MESSAGE_CAMERA_POSE = 3
} vrp_message_type;

/**
 * One prop's state. Publishing reads it; decoding fills it. The weights live in a caller buffer:
 * set `weights` and `weight_capacity` before decoding; `weight_count` is then how many the message
 * held (if more than the capacity, the call fails with VRP_ERROR_BUFFER_TOO_SMALL and only
 * weight_count is set — the two-call idiom).
 */
typedef struct vrp_prop_state {
  uint32_t size;                      /**< sizeof(vrp_prop_state), set by the caller */
  char prop_id[VRP_MAX_PROP_ID + 1];  /**< NUL-terminated */
  int32_t frame;                      /**< vrp_frame */
  int32_t tracking_state;             /**< vrp_tracking_state */
  uint64_t sequence;                  /**< decoding: as sent; publishing: ignored (the publisher numbers) */
  uint64_t capture_time_ns;           /**< camera capture time, ns since the Unix epoch */
  uint64_t publish_time_ns;           /**< decoding: as sent; publishing: ignored (stamped at publish) */
  float position[3];                  /**< metres */
  float orientation[4];               /**< unit quaternion x, y, z, w */
  float confidence;                   /**< 0-1 */
  float* weights;                     /**< caller buffer of blend-shape weights, 0-1 */
  uint32_t weight_capacity;           /**< decoding: floats the buffer holds */
  uint32_t weight_count;              /**< publishing: weights to send; decoding: weights received */
} vrp_prop_state;

/** The camera's pose in the world frame (T_world_camera). */
typedef struct vrp_camera_pose {
  uint32_t size;             /**< sizeof(vrp_camera_pose) */
  int32_t tracking_state;
  uint64_t sequence;
  uint64_t capture_time_ns;
  uint64_t publish_time_ns;
  float position[3];
  float orientation[4];
  float confidence;
} vrp_camera_pose;

/** What a message is, once it has been validated. */
typedef struct vrp_message_info {
  uint32_t size;           /**< sizeof(vrp_message_info) */
  int32_t type;            /**< vrp_message_type */
  uint32_t version_minor;
  uint32_t record_count;   /**< prop records: 1 (PropState), 0-256 (FrameBundle), 0 (CameraPose) */
} vrp_message_info;

/**
 * Validates a whole protocol message. VRP_ERROR_DECODE names the broken rule: vrp_last_error()
 * starts with the spec's error name, e.g. "bad_magic: ...". Never reads outside data[0, size).
 * Any thread.
 */
VRP_API int32_t vrp_message_parse(const uint8_t* data, size_t size, vrp_message_info* info);

/** Decodes prop record `index` of a PropState (index 0) or FrameBundle message. Any thread. */
VRP_API int32_t vrp_message_prop_state(const uint8_t* data, size_t size, uint32_t index, vrp_prop_state* out);

/** Decodes a CameraPose message. Any thread. */
VRP_API int32_t vrp_message_camera_pose(const uint8_t* data, size_t size, vrp_camera_pose* out);

/* ---------------------------------------------------------------------------------------------
 * Sessions (zenoh)
 * ------------------------------------------------------------------------------------------- */

typedef struct vrp_session vrp_session;

typedef struct vrp_session_options {
  uint32_t size;             /**< sizeof(vrp_session_options) */
  uint32_t api_version;      /**< VRP_API_VERSION */
  const char* config_json5;  /**< a zenoh JSON5 config (text); wins over config_file */
  const char* config_file;   /**< path of a zenoh JSON5 config file */
  /** With neither config: a loopback peer that listens on (1) or connects to (0) this port.
      The long-lived side (the tracker) listens; subscribers connect. */
  int32_t loopback_listen;
  uint16_t loopback_port;    /**< default VRP_DEFAULT_PORT */
} vrp_session_options;

/** The defaults: no config (loopback peer), connect, port VRP_DEFAULT_PORT. (init and default: the conventions above) */
VRP_API int32_t vrp_session_options_init(vrp_session_options* options, uint32_t size);
static inline void vrp_session_options_default(vrp_session_options* options) {
  (void)vrp_session_options_init(options, (uint32_t)sizeof *options);
}

/** Opens a zenoh session. Any thread. */
VRP_API int32_t vrp_session_open(const vrp_session_options* options, vrp_session** session);

/** Closes a session (NULL is a no-op). Destroy its publishers and subscribers first. */
VRP_API int32_t vrp_session_close(vrp_session* session);

/* ---------------------------------------------------------------------------------------------
 * Publisher: protocol messages on vrprop/<rig>/...
 * ------------------------------------------------------------------------------------------- */

typedef struct vrp_publisher vrp_publisher;

typedef struct vrp_publisher_options {
  uint32_t size;              /**< sizeof(vrp_publisher_options) */
  const char* rig;            /**< 1-64 characters [A-Za-z0-9_-]; default "default" */
  int32_t publish_per_prop;   /**< 1: each state on vrprop/<rig>/prop/<id>/state (default 1) */
  int32_t publish_bundle;     /**< 1: all states of a call on vrprop/<rig>/frame (default 1) */
} vrp_publisher_options;

/** The defaults: rig "default", per-prop states and frame bundles both published. (init and default: the conventions above) */
VRP_API int32_t vrp_publisher_options_init(vrp_publisher_options* options, uint32_t size);
static inline void vrp_publisher_options_default(vrp_publisher_options* options) {
  (void)vrp_publisher_options_init(options, (uint32_t)sizeof *options);
}

/** Creates a publisher on a session (which must outlive it). */
VRP_API int32_t vrp_publisher_create(vrp_session* session, const vrp_publisher_options* options, vrp_publisher** publisher);

/** Undeclares everything the publisher declared (NULL is a no-op). */
VRP_API int32_t vrp_publisher_destroy(vrp_publisher* publisher);

/**
 * Declares the per-prop publisher and liveliness token of `prop_id` now (publishing does it on
 * first use), so subscribers can discover the prop and vrp_publisher_matching can see them.
 */
VRP_API int32_t vrp_publisher_declare_prop(vrp_publisher* publisher, const char* prop_id);

/**
 * Declares (live = 1) or withdraws (live = 0) the liveliness token of `prop_id` (declaring the prop
 * first if needed), so that subscribers see which props are being tracked now; publishing goes on
 * either way. A tracker given this publisher keeps each prop's token declared while the prop is
 * tracked or predicted, and withdrawn while it is lost.
 */
VRP_API int32_t vrp_publisher_set_prop_live(vrp_publisher* publisher, const char* prop_id, int32_t live);

/**
 * Publishes one frame's prop states: numbers each (per prop, +1 per state), stamps the publish
 * time, and sends them per prop and/or as one bundle, as the options say. Nothing is sent if any
 * state is invalid (the message names which). One thread at a time per publisher.
 */
VRP_API int32_t vrp_publisher_publish(vrp_publisher* publisher, const vrp_prop_state* states, uint32_t count);

/** Publishes the camera's world pose on vrprop/<rig>/camera/pose (numbered and stamped). */
VRP_API int32_t vrp_publisher_publish_camera_pose(vrp_publisher* publisher, const vrp_camera_pose* pose);

/**
 * *matching = 1 when a subscriber matches the per-prop key of `prop_id` (which must have been
 * declared), or the bundle key when prop_id is NULL.
 */
VRP_API int32_t vrp_publisher_matching(vrp_publisher* publisher, const char* prop_id, int32_t* matching);

/* ---------------------------------------------------------------------------------------------
 * Subscriber: raw samples of any key expression, decoded by the caller
 *
 * Two ways to receive: a callback on zenoh's threads (C and C++ clients), or a queue the caller
 * polls from its own thread (game loops, C#: managed code then never runs on zenoh's threads,
 * which a runtime like Mono cannot shut down cleanly).
 * ------------------------------------------------------------------------------------------- */

typedef struct vrp_subscriber vrp_subscriber;

/** Runs on a zenoh thread per sample. key (not NUL-terminated) and data are valid during the call only. */
typedef void (*vrp_sample_callback)(void* ctx, const char* key, size_t key_len, const uint8_t* data, size_t size);
/** Runs exactly once, after the last sample callback: free ctx here. */
typedef void (*vrp_drop_callback)(void* ctx);

typedef struct vrp_subscriber_options {
  uint32_t size;                 /**< sizeof(vrp_subscriber_options) */
  const char* key_expr;          /**< e.g. "vrprop/lab/prop/cup/state"; NULL: every vrprop key */
  vrp_sample_callback on_sample; /**< callback mode; NULL: queue mode (vrp_subscriber_poll) */
  vrp_drop_callback on_drop;     /**< callback mode, optional; runs even when creation fails */
  void* ctx;                     /**< callback mode: passed to both; must be usable from any thread */
  uint32_t queue_capacity;       /**< queue mode: samples kept (default 1024); when full the oldest is dropped */
} vrp_subscriber_options;

/** What vrp_subscriber_poll returned, or (VRP_ERROR_BUFFER_TOO_SMALL) what it needs. */
typedef struct vrp_sample_info {
  uint32_t size;              /**< sizeof(vrp_sample_info) */
  uint32_t key_length;        /**< bytes of the key, without the NUL */
  uint32_t data_length;       /**< bytes of the payload */
  int64_t received_time_ns;   /**< when zenoh delivered it, ns since the Unix epoch */
  uint64_t dropped;           /**< samples dropped so far because the queue was full */
} vrp_sample_info;

/** The defaults: every vrprop key, a polling queue of 1024 samples. (init and default: the conventions above) */
VRP_API int32_t vrp_subscriber_options_init(vrp_subscriber_options* options, uint32_t size);
static inline void vrp_subscriber_options_default(vrp_subscriber_options* options) {
  (void)vrp_subscriber_options_init(options, (uint32_t)sizeof *options);
}

VRP_API int32_t vrp_subscriber_create(vrp_session* session, const vrp_subscriber_options* options, vrp_subscriber** subscriber);

/**
 * Queue mode: takes the oldest sample, waiting up to timeout_ms (0: do not wait). Copies the key
 * (NUL-terminated) and the payload into the caller's buffers. Returns VRP_OK, VRP_NO_SAMPLE, or
 * VRP_ERROR_BUFFER_TOO_SMALL (info says the sizes; the sample stays queued). One thread at a time.
 */
VRP_API int32_t vrp_subscriber_poll(vrp_subscriber* subscriber, uint32_t timeout_ms, char* key, uint32_t key_capacity,
                                    uint8_t* data, uint32_t data_capacity, vrp_sample_info* info);

/** Undeclares the subscriber (NULL is a no-op). on_drop runs once, after the last on_sample:
    normally before this returns, else when an on_sample still running on a zenoh thread ends. */
VRP_API int32_t vrp_subscriber_destroy(vrp_subscriber* subscriber);

/* ---------------------------------------------------------------------------------------------
 * Tracker: RGB-D frames in, each prop's pose and blend-shape weights out (camera or world frame)
 *
 * Per frame: the camera's pose from the ArUco board (when the options name one); then per prop:
 * segmentation (the bundle's colour GMMs as a lookup table, inside regions of interest that follow
 * the prop), the prop's candidate regions, per candidate a crop, the network (ONNX Runtime), the
 * position from depth, the depth refinement and its agreement with the region; the best-agreeing
 * candidate is the prop. See native_plugin/README.md.
 * ------------------------------------------------------------------------------------------- */

typedef struct vrp_tracker vrp_tracker;

/** Pinhole intrinsics of the colour camera (OpenCV convention), depth registered to it. */
typedef struct vrp_intrinsics {
  double fx, fy;             /**< focal lengths, pixels */
  double cx, cy;             /**< principal point, pixels (pixel centres at integers) */
  uint32_t width, height;    /**< frame size, pixels */
} vrp_intrinsics;

/**
 * The ArUco GridBoard that gives the world frame: origin at the centre of the marker area, x along
 * the columns, y down the rows, z into the board (samples/README.md). Marker i (0-based, row-major
 * from the top-left) has id first_marker_id + i.
 */
typedef struct vrp_board_options {
  uint32_t size;                 /**< sizeof(vrp_board_options) */
  const char* dictionary;        /**< OpenCV predefined dictionary name (default "DICT_4X4_50") */
  uint32_t markers_x;            /**< columns (default 5) */
  uint32_t markers_y;            /**< rows (default 7) */
  float marker_length_m;         /**< side of a marker (default 0.04) */
  float marker_separation_m;     /**< gap between markers (default 0.01) */
  uint32_t first_marker_id;      /**< id of the top-left marker (default 0) */
  uint32_t min_markers;          /**< fewer markers seen: the camera is lost this frame (default 2) */
  float max_reprojection_px;     /**< an RMS reprojection error above this rejects the frame's pose (default 2) */
  int32_t white_balance;         /**< (appended) 1 (default): the board's white paper between the markers, read each
                                      frame the board gives the pose, makes the colours neutral before segmentation
                                      (a camera's white balance drifting off the colour models'); 0: off */
} vrp_board_options;

/** The defaults above. (init and default: the conventions above) */
VRP_API int32_t vrp_board_options_init(vrp_board_options* options, uint32_t size);
static inline void vrp_board_options_default(vrp_board_options* options) {
  (void)vrp_board_options_init(options, (uint32_t)sizeof *options);
}

/** A rigid transform: position (metres) and orientation (unit quaternion x, y, z, w). */
typedef struct vrp_pose {
  float position[3];
  float orientation[4];
} vrp_pose;

typedef struct vrp_tracker_options {
  uint32_t size;                       /**< sizeof(vrp_tracker_options) */
  uint32_t api_version;                /**< VRP_API_VERSION */
  vrp_intrinsics intrinsics;           /**< default: RealSense D435 colour at 848x480 */
  const char* const* bundle_paths;     /**< prop bundle folders (prop.json, mesh.glb, model.onnx) */
  uint32_t bundle_count;               /**< 1 or more */
  uint32_t intra_op_threads;           /**< ONNX Runtime threads per prop (default 1) */
  int32_t refine;                      /**< 1: fit the pose to the depth (default 1) */
  int32_t refine_flip_search;          /**< 1: also try the quarter and half turns the network confuses (default 1) */
  float refine_flip_cost_m;            /**< try the turns only when the fit's cost is above this, metres;
                                            0: on every frame (default: the library's measured choice) */
  float roi_margin;                    /**< ROI = last bounding box grown by this share of its size (default 0.5) */
  uint32_t roi_pad;                    /**< ...plus these pixels (default 8) */
  const vrp_board_options* board;      /**< (appended) the board that gives the world frame; NULL: camera frame only
                                            (default NULL). Read at create, not kept. */
  uint32_t smoothing_window;           /**< (appended) measured frames averaged (orientation by slerp, position and
                                            weights by mean): 1 none (default), 3 the paper's (current + previous two) */
  int32_t one_euro;                    /**< (appended) 1: a One-Euro filter instead of the window (default 0) */
  float one_euro_min_cutoff_hz;        /**< (appended) its cutoff for a still prop (default 1; lower: steadier, more lag) */
  float one_euro_beta;                 /**< (appended) its cutoff rise per unit of speed (default 0.5; higher: less lag) */
  float one_euro_derivative_cutoff_hz; /**< (appended) the cutoff of its speed estimate (default 1) */
  uint32_t predict_frames;             /**< (appended) frames a prop not found is reported PREDICTED, its last state
                                            held, before it is LOST (default 0) */
  int32_t async_mode;                  /**< (appended) 1: vrp_tracker_process_frame copies the frame and returns; a
                                            worker thread tracks the newest (a queue of one: a frame replaced before
                                            it was tracked is counted as dropped); the get_* calls give the last
                                            frame tracked (default 0: tracked in the call) */
  vrp_publisher* publisher;            /**< (appended) every tracked frame's prop states (per prop and as a frame
                                            bundle, as the publisher's options say) and, with a board, the camera
                                            pose are published through it; the props are declared at create. Not
                                            owned: destroy it after the tracker. NULL: nothing published (default) */
  vrp_pose headset_to_camera;          /**< (appended) T_headset_camera: the camera's fixed pose on the headset, for
                                            frames that carry headset_pose (`vrprop calibrate hand-eye` estimates it).
                                            Default: identity */
  uint32_t prop_threads;               /**< (appended) threads a frame's props are tracked on, the calling (or async
                                            worker) thread included, 1-64; each prop's results do not depend on it.
                                            Default 1: the props one after another */
} vrp_tracker_options;

typedef enum vrp_pixel_format {
  VRP_PIXEL_RGB8 = 0,
  VRP_PIXEL_BGR8 = 1,
  VRP_PIXEL_RGBA8 = 2,
  VRP_PIXEL_BGRA8 = 3
} vrp_pixel_format;

typedef enum vrp_depth_format {
  VRP_DEPTH_U16 = 0,    /**< unsigned 16-bit, metres = value x depth_scale; 0 = no measurement */
  VRP_DEPTH_F32 = 1     /**< float metres; 0, negative or NaN = no measurement */
} vrp_depth_format;

/** One RGB-D frame in caller memory; read during vrp_tracker_process_frame only, never kept. */
typedef struct vrp_rgbd_frame {
  uint32_t size;               /**< sizeof(vrp_rgbd_frame) */
  uint32_t width, height;      /**< must equal the tracker's intrinsics */
  const void* color;           /**< width x height pixels of color_format */
  int32_t color_format;        /**< vrp_pixel_format */
  uint32_t color_stride;       /**< bytes per row; 0: tightly packed */
  const void* depth;           /**< width x height values of depth_format, registered to colour */
  int32_t depth_format;        /**< vrp_depth_format */
  uint32_t depth_stride;       /**< bytes per row; 0: tightly packed */
  float depth_scale;           /**< VRP_DEPTH_U16: metres per unit (RealSense: 0.001) */
  uint64_t capture_time_ns;    /**< copied into the results */
  const vrp_pose* headset_pose; /**< (appended) T_world_headset at capture, from the headset's own tracking; NULL: none.
                                     Given, it replaces the board: the camera pose is T_world_headset x
                                     vrp_tracker_options.headset_to_camera, and poses are in the headset's world.
                                     Non-finite, or an orientation whose norm is off 1 by more than 1e-3:
                                     VRP_ERROR_BAD_FRAME */
} vrp_rgbd_frame;

/** Per-stage microseconds of the last frame, for one prop. */
typedef struct vrp_tracker_timings {
  uint32_t size;               /**< sizeof(vrp_tracker_timings) */
  float segment_us, crop_us, network_us, position_us, refine_us, total_us;
  float agreement_us;          /**< (appended) the agreement of each candidate's fit; crop..agreement sum over candidates */
} vrp_tracker_timings;

/** What the tracker saw of one prop in the last frame. */
typedef struct vrp_prop_detection {
  uint32_t size;               /**< sizeof(vrp_prop_detection) */
  uint32_t segmented_pixels;   /**< pixels of the prop's region */
  int32_t bbox[4];             /**< u0, v0, u1, v1 of those pixels (u1, v1 exclusive); zeros when none */
  float centroid[2];           /**< their mean (u, v) */
  int32_t crop[3];             /**< the network's crop: u0, v0, side */
  int32_t refined;             /**< 1: the depth refinement accepted a fit */
  float residual_m;            /**< the refinement's cost (capped RMS residual, metres); NaN without one */
  uint32_t depth_points;       /**< depth points the refinement used */
  uint32_t candidates;         /**< (appended) candidate regions the prop was fitted to this frame */
} vrp_prop_detection;

/** The defaults: D435 848x480 intrinsics, no bundles, 1 thread, refinement and flip search on. (init and default: the conventions above) */
VRP_API int32_t vrp_tracker_options_init(vrp_tracker_options* options, uint32_t size);
static inline void vrp_tracker_options_default(vrp_tracker_options* options) {
  (void)vrp_tracker_options_init(options, (uint32_t)sizeof *options);
}

/**
 * Loads and validates every bundle (a bad one: VRP_ERROR_BAD_BUNDLE naming the file and field),
 * builds each prop's colour table (about 1 s per prop here) and ONNX Runtime session. Any thread.
 */
VRP_API int32_t vrp_tracker_create(const vrp_tracker_options* options, vrp_tracker** tracker);

/** Frees the tracker (NULL is a no-op). */
VRP_API int32_t vrp_tracker_destroy(vrp_tracker* tracker);

/**
 * Tracks every prop in one frame (async_mode: checks and copies the frame for the worker, which
 * tracks the newest; a frame the worker fails on is counted in vrp_tracker_counts.worker_errors).
 * A bad frame (NULL pixels, a size or format that does not fit, a stride smaller than a row) is
 * VRP_ERROR_BAD_FRAME in the call: nothing is changed, and it is counted (vrp_tracker_bad_frames,
 * vrp_tracker_counts.bad). Depth with no measurement anywhere is a good frame in which nothing can
 * be placed. One thread at a time per tracker.
 */
VRP_API int32_t vrp_tracker_process_frame(vrp_tracker* tracker, const vrp_rgbd_frame* frame);

/** How many props the tracker tracks (the bundles, in the order given). */
VRP_API int32_t vrp_tracker_prop_count(vrp_tracker* tracker, uint32_t* count);

/**
 * The last frame's state of prop `prop_index`: in the world frame (frame = VRP_FRAME_WORLD) when the
 * tracker has a board and has ever seen it (the last accepted camera pose composed with the prop's
 * camera-frame pose), else in the camera frame (frame = VRP_FRAME_CAMERA). The temporal stage
 * has smoothed it (smoothing_window, one_euro: in that frame) and holds it as PREDICTED for up to
 * predict_frames frames in which the prop was not found:
 * prop_id, tracking_state (LOST when not seen or not placed), position, orientation, confidence,
 * capture time and the weights (caller buffer; the two-call idiom as in decoding).
 * confidence: how well the pose explains the prop's segmented region, 0-1: the share of the
 * segmented pixels near the pose's silhouette that lie inside it, times the share of those in the
 * section the pose shows there, times the depth fit's quality (1 - RMS residual / 1 cm; 0.5 when
 * placed by depth without a fit). 0.85-0.9: the whole prop segmented in its colours' places, fitting
 * within a millimetre; 0.6: a typical good track; 0.3: half the silhouette unsegmented with nothing
 * nearer over it, or a loose fit (silhouette pixels with something nearer in front, a hand, do not count;
 * those where the camera sees past the pose to something behind count 4 times);
 * below 0.15 no pose explains the region (likely another object) and the prop is LOST. 0 when lost.
 */
VRP_API int32_t vrp_tracker_get_result(vrp_tracker* tracker, uint32_t prop_index, vrp_prop_state* state);

/** Per-stage microseconds of the last frame for prop `prop_index`. */
VRP_API int32_t vrp_tracker_get_timings(vrp_tracker* tracker, uint32_t prop_index, vrp_tracker_timings* timings);

/** Segmented pixels, bounding box, crop and refinement figures of prop `prop_index` in the last frame. */
VRP_API int32_t vrp_tracker_get_detection(vrp_tracker* tracker, uint32_t prop_index, vrp_prop_detection* detection);

/** What the localisation saw in the last frame (a tracker created with a board). */
typedef struct vrp_localisation_info {
  uint32_t size;               /**< sizeof(vrp_localisation_info) */
  int32_t found;               /**< 1: the board gave this frame's camera pose */
  uint32_t markers;            /**< board markers detected */
  float reprojection_px;       /**< RMS reprojection error of the frame's fit; NaN without one */
  float localisation_us;       /**< microseconds the stage took */
  float white_balance[3];      /**< (appended) RGB gains applied to the frame before segmentation (1 1 1: none) */
  uint32_t white_samples;      /**< (appended) paper points read this frame (0: not measured this frame) */
} vrp_localisation_info;

/**
 * The camera's pose in the world frame (T_world_camera) after the last frame. tracking_state:
 * TRACKING when the frame's headset pose or the board gave it; LOST when neither did (too few
 * markers, or a fit rejected), with the last accepted pose (identity before any). confidence: 1 for
 * a headset pose, else 1 - RMS reprojection error / max_reprojection_px (0 when lost).
 * VRP_ERROR_INVALID_ARGUMENT for a tracker without a board that was never given a headset pose.
 */
VRP_API int32_t vrp_tracker_get_camera_pose(vrp_tracker* tracker, vrp_camera_pose* pose);

/** Markers, reprojection error and time of the last frame's localisation (a tracker with a board). */
VRP_API int32_t vrp_tracker_get_localisation(vrp_tracker* tracker, vrp_localisation_info* info);

/** What became of the frames given to the tracker so far. */
typedef struct vrp_tracker_counts {
  uint32_t size;               /**< sizeof(vrp_tracker_counts) */
  uint64_t processed;          /**< frames tracked */
  uint64_t dropped;            /**< async mode: frames replaced by a newer one before they were tracked */
  uint64_t bad;                /**< frames refused by vrp_tracker_process_frame (VRP_ERROR_BAD_FRAME) */
  uint64_t publish_errors;     /**< tracked frames whose publishing failed (vrp_last_error of the worker is not kept) */
  uint64_t worker_errors;      /**< async mode: frames the worker failed on (the next frame goes on) */
} vrp_tracker_counts;

VRP_API int32_t vrp_tracker_get_counts(vrp_tracker* tracker, vrp_tracker_counts* counts);

/** Frames refused by vrp_tracker_process_frame so far. */
VRP_API int32_t vrp_tracker_bad_frames(vrp_tracker* tracker, uint64_t* count);

#ifdef __cplusplus
} /* extern "C" */
#endif

#endif /* VRPROP_H */

// Localisation (python/vrprop/track/localisation.py): the camera's pose in the world frame from the
// ArUco board in the colour image. Markers (corners refined to sub-pixel) -> the board's corners in
// the world frame -> PnP (IPPE: the board is a plane) -> RMS reprojection error. A pose is accepted
// with at least `min_markers` markers and an error under `max_reprojection_px`; otherwise the last
// accepted pose is kept and the camera is reported lost for the frame.
//
// World frame: the board frame (origin at the top-left corner of marker 0, x along the columns, y down
// the rows, z into the board) moved to the centre of the marker area.
#pragma once

#include <array>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <opencv2/aruco.hpp>

#include "bundle/bundle.hpp"
#include "core/image.hpp"

namespace vrp {

constexpr const char* kDefaultDictionary = "DICT_4X4_50";  // the sequences' board: 4x4 bits, 50 ids

struct BoardSpec {
  std::string dictionary = kDefaultDictionary;  // an OpenCV predefined dictionary's name
  int markers_x = 5, markers_y = 7;
  double marker_length_m = 0.04, marker_separation_m = 0.01;
  int first_marker_id = 0;
};

struct LocalisationOptions {
  int min_markers = 2;               // 8 corners over two markers: a steady plane pose; one marker flips
  double max_reprojection_px = 2.0;  // sub-pixel corners reproject within ~0.5 px; a misread id or a bent board does not
  int threshold_window_px = 13;      // one adaptive-threshold window finds 20-80 px markers as OpenCV's three do, at half the time
};

enum class CameraPoseSource { none, board, headset };

struct CameraPoseEstimate {
  bool found = false;                              // a pose was accepted this frame
  CameraPoseSource source = CameraPoseSource::none; // what gave this frame's pose
  std::optional<Eigen::Isometry3d> T_world_camera; // this frame's when found, else the last accepted
  int markers = 0;                                 // board markers detected this frame
  double reprojection_px = 0;                      // RMS of this frame's fit; NaN without one
};

// The OpenCV predefined dictionary of `name` (e.g. "DICT_4X4_50"); throws naming it when unknown.
int dictionary_id(const std::string& name);

// World points of a marker's corners in OpenCV's order (top-left, top-right, bottom-right,
// bottom-left); none for an id not on the board.
std::optional<std::array<Eigen::Vector3d, 4>> marker_corners_world(const BoardSpec& board, int marker_id);

// The camera's pose from the headset's (its own tracking) and the camera's fixed pose on it:
// T_world_camera = T_world_headset x T_headset_camera, always found.
CameraPoseEstimate camera_from_headset(const Eigen::Isometry3d& T_world_headset, const Eigen::Isometry3d& T_headset_camera);

class Localiser {
 public:
  Localiser(const BoardSpec& board, const Intrinsics& k, const LocalisationOptions& options = {});
  CameraPoseEstimate locate(const ColourView& colour);
  const std::optional<Eigen::Isometry3d>& last() const { return last_; }

 private:
  // World and image points of the board's detected marker corners.
  void detect(const ColourView& colour, std::vector<cv::Point3d>& world, std::vector<cv::Point2d>& image);

  BoardSpec board_;
  LocalisationOptions options_;
  cv::Matx33d K_;
  cv::Ptr<cv::aruco::Dictionary> dictionary_;
  cv::Ptr<cv::aruco::DetectorParameters> parameters_;
  cv::Mat grey_;  // reused
  std::optional<Eigen::Isometry3d> last_;
};

}  // namespace vrp

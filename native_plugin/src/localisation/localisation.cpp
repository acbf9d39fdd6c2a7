#include "localisation/localisation.hpp"

#include <cmath>
#include <limits>
#include <utility>

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "core/errors.hpp"

namespace vrp {

namespace {

const std::pair<const char*, int> kDictionaries[] = {
    {"DICT_4X4_50", cv::aruco::DICT_4X4_50},       {"DICT_4X4_100", cv::aruco::DICT_4X4_100},
    {"DICT_4X4_250", cv::aruco::DICT_4X4_250},     {"DICT_4X4_1000", cv::aruco::DICT_4X4_1000},
    {"DICT_5X5_50", cv::aruco::DICT_5X5_50},       {"DICT_5X5_100", cv::aruco::DICT_5X5_100},
    {"DICT_5X5_250", cv::aruco::DICT_5X5_250},     {"DICT_5X5_1000", cv::aruco::DICT_5X5_1000},
    {"DICT_6X6_50", cv::aruco::DICT_6X6_50},       {"DICT_6X6_100", cv::aruco::DICT_6X6_100},
    {"DICT_6X6_250", cv::aruco::DICT_6X6_250},     {"DICT_6X6_1000", cv::aruco::DICT_6X6_1000},
    {"DICT_7X7_50", cv::aruco::DICT_7X7_50},       {"DICT_7X7_100", cv::aruco::DICT_7X7_100},
    {"DICT_7X7_250", cv::aruco::DICT_7X7_250},     {"DICT_7X7_1000", cv::aruco::DICT_7X7_1000},
    {"DICT_ARUCO_ORIGINAL", cv::aruco::DICT_ARUCO_ORIGINAL},
    {"DICT_APRILTAG_16h5", cv::aruco::DICT_APRILTAG_16h5},   {"DICT_APRILTAG_25h9", cv::aruco::DICT_APRILTAG_25h9},
    {"DICT_APRILTAG_36h10", cv::aruco::DICT_APRILTAG_36h10}, {"DICT_APRILTAG_36h11", cv::aruco::DICT_APRILTAG_36h11},
};

// Grey as cv2.cvtColor(rgb, COLOR_RGB2GRAY) gives it, read in place whatever the channel order.
void to_grey(const ColourView& c, cv::Mat& grey) {
  const cv::Mat view(c.height, c.width, c.channels == 4 ? CV_8UC4 : CV_8UC3, const_cast<uint8_t*>(c.data), c.stride);
  const bool rgb_order = c.red < c.blue;
  const int code = c.channels == 4 ? (rgb_order ? cv::COLOR_RGBA2GRAY : cv::COLOR_BGRA2GRAY)
                                   : (rgb_order ? cv::COLOR_RGB2GRAY : cv::COLOR_BGR2GRAY);
  cv::cvtColor(view, grey, code);
}

Eigen::Isometry3d camera_from_world(const cv::Vec3d& rvec, const cv::Vec3d& tvec) {
  cv::Matx33d R;
  cv::Rodrigues(rvec, R);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) T.linear()(r, c) = R(r, c);
    T.translation()[r] = tvec[r];
  }
  return T;
}

double rms_reprojection(const std::vector<cv::Point3d>& world, const std::vector<cv::Point2d>& image,
                        const cv::Vec3d& rvec, const cv::Vec3d& tvec, const cv::Matx33d& K) {
  std::vector<cv::Point2d> projected;
  cv::projectPoints(world, rvec, tvec, K, cv::noArray(), projected);
  double sum = 0;
  for (size_t i = 0; i < image.size(); ++i) {
    const cv::Point2d d = projected[i] - image[i];
    sum += d.dot(d);
  }
  return std::sqrt(sum / static_cast<double>(image.size()));
}

}  // namespace

int dictionary_id(const std::string& name) {
  for (const auto& [n, id] : kDictionaries)
    if (name == n) return id;
  throw Error(VRP_ERROR_INVALID_ARGUMENT, "board dictionary \"" + name + "\" is not an OpenCV ArUco dictionary (e.g. DICT_4X4_50)");
}

std::optional<std::array<Eigen::Vector3d, 4>> marker_corners_world(const BoardSpec& b, int marker_id) {
  const int i = marker_id - b.first_marker_id;
  if (i < 0 || i >= b.markers_x * b.markers_y) return std::nullopt;
  const double pitch = b.marker_length_m + b.marker_separation_m, s = b.marker_length_m;
  const double x = (i % b.markers_x) * pitch, y = (i / b.markers_x) * pitch;
  const Eigen::Vector3d centre(0.5 * (b.markers_x * pitch - b.marker_separation_m),
                               0.5 * (b.markers_y * pitch - b.marker_separation_m), 0);
  return std::array<Eigen::Vector3d, 4>{Eigen::Vector3d(x, y, 0) - centre, Eigen::Vector3d(x + s, y, 0) - centre,
                                        Eigen::Vector3d(x + s, y + s, 0) - centre, Eigen::Vector3d(x, y + s, 0) - centre};
}

Localiser::Localiser(const BoardSpec& board, const Intrinsics& k, const LocalisationOptions& options)
    : board_(board), options_(options), K_(k.fx, 0, k.cx, 0, k.fy, k.cy, 0, 0, 1) {
  if (board.markers_x < 1 || board.markers_y < 1 || !(board.marker_length_m > 0) || !(board.marker_separation_m >= 0))
    throw Error(VRP_ERROR_INVALID_ARGUMENT, "board: markers_x, markers_y must be >= 1, marker_length_m > 0, "
                                            "marker_separation_m >= 0");
  if (options.min_markers < 1 || !(options.max_reprojection_px > 0) || options.threshold_window_px < 3)
    throw Error(VRP_ERROR_INVALID_ARGUMENT, "localisation: min_markers must be >= 1, max_reprojection_px > 0, threshold_window_px >= 3");
  dictionary_ = cv::aruco::getPredefinedDictionary(dictionary_id(board.dictionary));
  if (board.first_marker_id < 0 || board.first_marker_id + board.markers_x * board.markers_y > dictionary_->bytesList.rows)
    throw Error(VRP_ERROR_INVALID_ARGUMENT, "board: ids " + std::to_string(board.first_marker_id) + " to " +
                                                std::to_string(board.first_marker_id + board.markers_x * board.markers_y - 1) +
                                                " do not fit in " + board.dictionary);
  parameters_ = cv::aruco::DetectorParameters::create();
  parameters_->cornerRefinementMethod = cv::aruco::CORNER_REFINE_SUBPIX;
  parameters_->adaptiveThreshWinSizeMin = parameters_->adaptiveThreshWinSizeMax = options.threshold_window_px;
}

void Localiser::detect(const ColourView& colour, std::vector<cv::Point3d>& world, std::vector<cv::Point2d>& image) {
  to_grey(colour, grey_);
  std::vector<std::vector<cv::Point2f>> corners;
  std::vector<int> ids;
  cv::aruco::detectMarkers(grey_, dictionary_, corners, ids, parameters_);
  for (size_t m = 0; m < ids.size(); ++m) {
    const auto w = marker_corners_world(board_, ids[m]);
    if (!w) continue;
    for (int c = 0; c < 4; ++c) {
      world.emplace_back((*w)[c].x(), (*w)[c].y(), (*w)[c].z());
      image.emplace_back(corners[m][c].x, corners[m][c].y);
    }
  }
}

CameraPoseEstimate camera_from_headset(const Eigen::Isometry3d& T_world_headset, const Eigen::Isometry3d& T_headset_camera) {
  CameraPoseEstimate e;
  e.found = true;
  e.source = CameraPoseSource::headset;
  e.reprojection_px = std::numeric_limits<double>::quiet_NaN();
  e.T_world_camera = T_world_headset * T_headset_camera;
  return e;
}

CameraPoseEstimate Localiser::locate(const ColourView& colour) {
  std::vector<cv::Point3d> world;
  std::vector<cv::Point2d> image;
  detect(colour, world, image);
  CameraPoseEstimate e;
  e.markers = static_cast<int>(world.size() / 4);
  e.reprojection_px = std::numeric_limits<double>::quiet_NaN();
  if (e.markers >= options_.min_markers) {
    cv::Vec3d rvec, tvec;
    if (cv::solvePnP(world, image, K_, cv::noArray(), rvec, tvec, false, cv::SOLVEPNP_IPPE)) {
      e.reprojection_px = rms_reprojection(world, image, rvec, tvec, K_);
      if (e.reprojection_px <= options_.max_reprojection_px) {
        last_ = camera_from_world(rvec, tvec).inverse();
        e.found = true;
        e.source = CameraPoseSource::board;
      }
    }
  }
  e.T_world_camera = last_;
  return e;
}

}  // namespace vrp

// Temporal stage (python/vrprop/track/temporal.py): a prop's measured poses, frame after frame ->
// the state published. The paper's smoothing (window 3): orientation by successive slerps, position
// and weights averaged over the current and previous two measured frames; or a One-Euro filter.
// A frame without a measurement holds the last state as PREDICTED for up to predict_frames frames,
// then LOST; a measurement after a loss starts afresh.
#pragma once

#include <deque>
#include <optional>
#include <vector>

#include <Eigen/Geometry>

namespace vrp {

struct TemporalOptions {
  int window = 1;                       // measured frames averaged; 1: none, 3: the paper's
  bool one_euro = false;                // a One-Euro filter instead of the window
  double min_cutoff_hz = 1.0;           // One-Euro: cutoff for a still prop (lower: steadier, more lag)
  double beta = 0.5;                    // One-Euro: cutoff rise per unit of speed (higher: less lag moving)
  double derivative_cutoff_hz = 1.0;    // One-Euro: cutoff of the speed estimate
  int predict_frames = 0;               // frames a missing prop is reported PREDICTED (held) before LOST
};

enum class TemporalStateKind { kTracking, kPredicted, kLost };

struct Measurement {
  Eigen::Matrix3d R;
  Eigen::Vector3d t;
  std::vector<float> weights;
  double confidence = 0;
};

struct TemporalState {
  TemporalStateKind state = TemporalStateKind::kLost;
  Eigen::Vector4d q{0, 0, 0, 1};        // x, y, z, w with w >= 0
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
  std::vector<float> weights;
  double confidence = 0;
};

// From unit quaternion a (x, y, z, w) towards b by the share s of the shorter arc; w >= 0.
Eigen::Vector4d slerp(const Eigen::Vector4d& a, Eigen::Vector4d b, double s);
Eigen::Vector4d quaternion_of(const Eigen::Matrix3d& R);

// One-Euro filter over a vector, each component alike.
class OneEuro {
 public:
  explicit OneEuro(const TemporalOptions& o) : o_(o) {}
  Eigen::VectorXd operator()(const Eigen::VectorXd& x, double dt);
  const std::optional<Eigen::VectorXd>& value() const { return x_; }

 private:
  TemporalOptions o_;
  std::optional<Eigen::VectorXd> x_;
  Eigen::VectorXd dx_;
};

class Temporal {
 public:
  explicit Temporal(const TemporalOptions& options = {});
  // `measured`: this frame's pose, or none when the prop was not measured or is lost.
  const TemporalState& update(const std::optional<Measurement>& measured, double time_s);
  const TemporalState& state() const { return state_; }

 private:
  void reset();
  void window(const Eigen::Vector4d& q, const Eigen::Vector3d& t, const Eigen::VectorXd& w);
  void one_euro(Eigen::Vector4d q, const Eigen::Vector3d& t, const Eigen::VectorXd& w, double time_s);
  const TemporalState& missing();

  TemporalOptions o_;
  struct Sample {
    Eigen::Vector4d q;
    Eigen::Vector3d t;
    Eigen::VectorXd w;
  };
  std::deque<Sample> history_;
  std::vector<OneEuro> filters_;   // orientation, position, weights
  std::optional<double> last_time_;
  bool has_last_ = false;
  int missing_ = 0;
  TemporalState state_;
};

}  // namespace vrp

#include "temporal/temporal.hpp"

#include <cmath>

#include "core/errors.hpp"

namespace vrp {

namespace {

constexpr double kDefaultFrameS = 1.0 / 30;   // the time step when capture times do not advance (30 fps)
constexpr double kNearlyEqual = 0.9995;       // cosine above which the arc is taken as a line

Eigen::Vector4d positive_w(const Eigen::Vector4d& q) { return q[3] >= 0 ? q : Eigen::Vector4d(-q); }

double alpha(double cutoff_hz, double dt) {
  const double tau = 1.0 / (2 * M_PI * cutoff_hz);
  return 1.0 / (1.0 + tau / dt);
}

}  // namespace

Eigen::Vector4d slerp(const Eigen::Vector4d& a, Eigen::Vector4d b, double s) {
  double dot = a.dot(b);
  if (dot < 0) b = -b, dot = -dot;
  Eigen::Vector4d q;
  if (dot > kNearlyEqual) {
    q = a + s * (b - a);
  } else {
    const double theta = std::acos(std::min(dot, 1.0));
    q = (std::sin((1 - s) * theta) * a + std::sin(s * theta) * b) / std::sin(theta);
  }
  return positive_w(q / q.norm());
}

Eigen::Vector4d quaternion_of(const Eigen::Matrix3d& R) {
  const Eigen::Quaterniond q(R);
  return positive_w(Eigen::Vector4d(q.x(), q.y(), q.z(), q.w()).normalized());
}

Eigen::VectorXd OneEuro::operator()(const Eigen::VectorXd& x, double dt) {
  if (!x_) {
    x_ = x;
    dx_ = Eigen::VectorXd::Zero(x.size());
    return *x_;
  }
  const Eigen::VectorXd dx = (x - *x_) / dt;
  dx_ += alpha(o_.derivative_cutoff_hz, dt) * (dx - dx_);
  for (Eigen::Index i = 0; i < x.size(); ++i) {
    const double tau = 1.0 / (2 * M_PI * (o_.min_cutoff_hz + o_.beta * std::abs(dx_[i])));
    (*x_)[i] += (x[i] - (*x_)[i]) / (1.0 + tau / dt);
  }
  return *x_;
}

Temporal::Temporal(const TemporalOptions& options) : o_(options) {
  if (options.window < 1 || options.predict_frames < 0)
    throw Error(VRP_ERROR_INVALID_ARGUMENT, "temporal: window must be >= 1, predict_frames >= 0");
  if (options.one_euro && !(options.min_cutoff_hz > 0 && options.beta >= 0 && options.derivative_cutoff_hz > 0))
    throw Error(VRP_ERROR_INVALID_ARGUMENT, "temporal: One-Euro cutoffs must be positive, beta >= 0");
}

void Temporal::reset() {
  history_.clear();
  filters_.clear();
  last_time_.reset();
  has_last_ = false;
  missing_ = 0;
}

const TemporalState& Temporal::update(const std::optional<Measurement>& measured, double time_s) {
  if (!measured) return missing();
  if (missing_) reset();  // back after frames without it: nothing of before is averaged in
  const Eigen::Vector4d q = quaternion_of(measured->R);
  Eigen::VectorXd w(static_cast<Eigen::Index>(measured->weights.size()));
  for (Eigen::Index i = 0; i < w.size(); ++i) w[i] = measured->weights[static_cast<size_t>(i)];
  if (o_.one_euro) one_euro(q, measured->t, w, time_s);
  else window(q, measured->t, w);
  last_time_ = time_s;
  has_last_ = true;
  state_.state = TemporalStateKind::kTracking;
  state_.confidence = measured->confidence;
  return state_;
}

void Temporal::window(const Eigen::Vector4d& q, const Eigen::Vector3d& t, const Eigen::VectorXd& w) {
  history_.push_back({q, t, w});
  if (static_cast<int>(history_.size()) > o_.window) history_.pop_front();
  Eigen::Vector4d mean_q = history_.front().q;
  Eigen::Vector3d sum_t = Eigen::Vector3d::Zero();
  Eigen::VectorXd sum_w = Eigen::VectorXd::Zero(w.size());
  for (size_t i = 0; i < history_.size(); ++i) {
    if (i > 0) mean_q = slerp(mean_q, history_[i].q, 1.0 / static_cast<double>(i + 1));
    sum_t += history_[i].t;
    sum_w += history_[i].w;
  }
  const double n = static_cast<double>(history_.size());
  state_.q = mean_q;
  state_.t = sum_t / n;
  state_.weights.resize(static_cast<size_t>(w.size()));
  for (Eigen::Index i = 0; i < w.size(); ++i) state_.weights[static_cast<size_t>(i)] = static_cast<float>(sum_w[i] / n);
}

void Temporal::one_euro(Eigen::Vector4d q, const Eigen::Vector3d& t, const Eigen::VectorXd& w, double time_s) {
  double dt = last_time_ ? time_s - *last_time_ : kDefaultFrameS;
  if (!(dt > 0)) dt = kDefaultFrameS;
  if (filters_.empty()) filters_.assign(3, OneEuro(o_));
  else if (q.dot(*filters_[0].value()) < 0) q = -q;  // the same turn as the filtered one, not the far way round
  const Eigen::VectorXd fq = filters_[0](q, dt);
  state_.q = positive_w(Eigen::Vector4d(fq).normalized());
  state_.t = filters_[1](t, dt);
  const Eigen::VectorXd fw = filters_[2](w, dt);
  state_.weights.resize(static_cast<size_t>(fw.size()));
  for (Eigen::Index i = 0; i < fw.size(); ++i) state_.weights[static_cast<size_t>(i)] = static_cast<float>(fw[i]);
}

const TemporalState& Temporal::missing() {
  ++missing_;
  if (has_last_ && missing_ <= o_.predict_frames) {
    state_.state = TemporalStateKind::kPredicted;  // the last state held
    return state_;
  }
  has_last_ = false;
  state_ = TemporalState{};
  return state_;
}

}  // namespace vrp

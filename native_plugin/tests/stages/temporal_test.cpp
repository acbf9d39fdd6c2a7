// The temporal stage held to the reference (python -m vrprop.track.golden writes
// tests/data/temporal/golden.json: scripted measurements with gaps and a sharp turn, and the
// reference's states under a few option sets), and its rules on cases whose answers are known.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <string>

#include <nlohmann/json.hpp>

#include "core/errors.hpp"
#include "temporal/temporal.hpp"

namespace {

using nlohmann::json;
using vrp::TemporalStateKind;

constexpr double kTolerance = 1e-9;        // both sides in double; weights pass through float
constexpr double kWeightTolerance = 1e-6;

json golden() {
  std::ifstream in(std::string(VRP_TEST_TEMPORAL_DIR) + "/golden.json");
  if (!in) throw std::runtime_error("tests/data/temporal/golden.json is missing: python -m vrprop.track.golden");
  return json::parse(in);
}

vrp::TemporalOptions options(const json& o) {
  vrp::TemporalOptions t;
  t.window = o.at("window"), t.one_euro = o.at("one_euro"), t.min_cutoff_hz = o.at("min_cutoff_hz");
  t.beta = o.at("beta"), t.derivative_cutoff_hz = o.at("derivative_cutoff_hz"), t.predict_frames = o.at("predict_frames");
  return t;
}

std::optional<vrp::Measurement> measurement(const json& m) {
  if (m.is_null()) return std::nullopt;
  vrp::Measurement out;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) out.R(r, c) = m.at("R")[r][c];
  for (int i = 0; i < 3; ++i) out.t[i] = m.at("t")[i];
  for (const auto& w : m.at("weights")) out.weights.push_back(w.get<float>());
  out.confidence = m.at("confidence");
  return out;
}

const char* name(TemporalStateKind k) {
  return k == TemporalStateKind::kTracking ? "tracking" : k == TemporalStateKind::kPredicted ? "predicted" : "lost";
}

TEST(Temporal, MatchesTheReferenceUnderEveryGoldenCase) {
  const json g = golden();
  ASSERT_EQ(g.at("cases").size(), 3u);
  for (const auto& [case_name, c] : g.at("cases").items()) {
    vrp::Temporal temporal(options(c.at("options")));
    const json& inputs = g.at("inputs");
    ASSERT_EQ(inputs.size(), c.at("outputs").size());
    int compared = 0;
    for (size_t i = 0; i < inputs.size(); ++i) {
      const vrp::TemporalState& s = temporal.update(measurement(inputs[i].at("measured")), inputs[i].at("time_s"));
      const json& want = c.at("outputs")[i];
      ASSERT_EQ(name(s.state), want.at("state").get<std::string>()) << case_name << " frame " << i;
      if (s.state == TemporalStateKind::kLost) continue;
      for (int k = 0; k < 4; ++k) EXPECT_NEAR(s.q[k], want.at("q")[k].get<double>(), kTolerance) << case_name << " frame " << i;
      for (int k = 0; k < 3; ++k) EXPECT_NEAR(s.t[k], want.at("t")[k].get<double>(), kTolerance) << case_name << " frame " << i;
      ASSERT_EQ(s.weights.size(), want.at("weights").size());
      for (size_t k = 0; k < s.weights.size(); ++k)
        EXPECT_NEAR(s.weights[k], want.at("weights")[k].get<double>(), kWeightTolerance) << case_name << " frame " << i;
      EXPECT_NEAR(s.confidence, want.at("confidence").get<double>(), kTolerance);
      ++compared;
    }
    EXPECT_GT(compared, 0) << case_name << ": every frame lost, no pose compared";
  }
}

vrp::Measurement at(double x, double angle) {
  return {Eigen::AngleAxisd(angle, Eigen::Vector3d::UnitZ()).toRotationMatrix(), Eigen::Vector3d(x, 0, 0.5), {0.2f}, 0.8};
}

TEST(Temporal, ThePapersWindowAveragesTheLastThreeMeasurements) {
  vrp::TemporalOptions o;
  o.window = 3;
  vrp::Temporal t(o);
  t.update(at(0.0, 0.0), 0);
  t.update(at(0.3, 0.3), 1);
  const vrp::TemporalState& s = t.update(at(0.6, 0.6), 2);
  EXPECT_NEAR(s.t.x(), 0.3, 1e-12);
  EXPECT_NEAR(2 * std::atan2(s.q[2], s.q[3]), 0.3, 1e-9);  // about z: the mean angle
  const vrp::TemporalState& next = t.update(at(0.9, 0.9), 3);
  EXPECT_NEAR(next.t.x(), 0.6, 1e-12);                      // the first has left the window
}

TEST(Temporal, AMissingPropIsPredictedThenLostThenStartsAfresh) {
  vrp::TemporalOptions o;
  o.window = 3, o.predict_frames = 2;
  vrp::Temporal t(o);
  t.update(at(0.1, 0), 0);
  t.update(at(0.2, 0), 1);
  EXPECT_EQ(t.update(std::nullopt, 2).state, TemporalStateKind::kPredicted);
  EXPECT_NEAR(t.state().t.x(), 0.15, 1e-12);  // held
  EXPECT_EQ(t.update(std::nullopt, 3).state, TemporalStateKind::kPredicted);
  EXPECT_EQ(t.update(std::nullopt, 4).state, TemporalStateKind::kLost);
  EXPECT_EQ(t.state().confidence, 0.0);
  EXPECT_NEAR(t.update(at(0.9, 0), 5).t.x(), 0.9, 1e-12);  // nothing of before averaged in
}

TEST(Temporal, OneEuroFollowsAStepAndStaysStillWhenStill) {
  vrp::TemporalOptions o;
  o.one_euro = true, o.min_cutoff_hz = 1.0, o.beta = 0.0;
  vrp::Temporal t(o);
  for (int i = 0; i < 30; ++i) t.update(at(0.1, 0.0), i / 30.0);
  EXPECT_NEAR(t.state().t.x(), 0.1, 1e-12);
  double x = 0;
  for (int i = 30; i < 36; ++i) x = t.update(at(0.2, 0.0), i / 30.0).t.x();
  EXPECT_GT(x, 0.1);   // moving towards the step...
  EXPECT_LT(x, 0.2);   // ...smoothed, not jumping
}

TEST(Temporal, BadOptionsAreNamed) {
  vrp::TemporalOptions o;
  o.window = 0;
  EXPECT_THROW(vrp::Temporal{o}, vrp::Error);
  o.window = 1, o.one_euro = true, o.min_cutoff_hz = 0;
  EXPECT_THROW(vrp::Temporal{o}, vrp::Error);
}

}  // namespace

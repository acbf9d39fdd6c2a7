// The network stage held to the reference (python/vrprop/track/network.py): the golden network
// input gives the golden outputs, rotation and weights; the rotation helpers' identities; and a
// model whose shapes do not fit prop.json is a clear error.
#include <gtest/gtest.h>

#include <Eigen/LU>
#include <opencv2/imgproc.hpp>

#include "core/errors.hpp"
#include "golden.hpp"
#include "network/network.hpp"

namespace vrp {
namespace {

constexpr double kOutputTolerance = 1e-4;   // ONNX Runtime's own run-to-run and build differences are far below

TEST(NetworkParity, GoldenInputsGiveTheReferenceOutputsRotationAndWeights) {
  const auto props = golden::props();
  ASSERT_FALSE(props.empty());
  for (const auto& p : props) {
    const PropBundle bundle = load_bundle(golden::bundle_folder(p.name));
    Network network(bundle, golden::intrinsics(p), 1);
    for (const auto& f : p.doc.at("frames")) {
      cv::Mat rgb;
      cv::cvtColor(golden::image(p, f, "input"), rgb, cv::COLOR_BGR2RGB);
      const auto box = f.at("crop_box").get<std::vector<int>>();
      const NetworkOutput& out = network.run(rgb, CropBox{box[0], box[1], box[2]});
      const auto raw = golden::floats(f.at("network_output"));
      ASSERT_EQ(out.raw.size(), raw.size()) << p.name;
      for (size_t i = 0; i < raw.size(); ++i) EXPECT_NEAR(out.raw[i], raw[i], kOutputTolerance) << p.name << " output " << i;
      EXPECT_LT(golden::rotation_deg(out.R, golden::matrix(f.at("R_network"))), 0.01) << p.name;
      const auto w = golden::floats(f.at("weights_network"));
      ASSERT_EQ(out.weights.size(), w.size());
      for (size_t i = 0; i < w.size(); ++i) EXPECT_NEAR(out.weights[i], w[i], kOutputTolerance) << p.name;
    }
  }
}

TEST(Network, RayRotationTurnsTheOpticalAxisOntoThePixelsRay) {
  const Intrinsics k{600, 610, 320, 240, 640, 480};
  const Eigen::Matrix3d R = ray_rotation(500, 100, k);
  const Eigen::Vector3d ray = Eigen::Vector3d((500 - 320) / 600.0, (100 - 240) / 610.0, 1).normalized();
  EXPECT_LT((R * Eigen::Vector3d(0, 0, 1) - ray).norm(), 1e-12);
  EXPECT_LT((R.transpose() * R - Eigen::Matrix3d::Identity()).norm(), 1e-12);
  EXPECT_LT((ray_rotation(320, 240, k) - Eigen::Matrix3d::Identity()).norm(), 1e-12);
}

TEST(Network, So3ProjectionGivesARotationAndKeepsOne) {
  Eigen::Matrix3d m;
  m << 1.1, 0.2, 0, -0.1, 0.9, 0.05, 0, 0, -1.2;  // a reflection-like guess: det < 0
  const Eigen::Matrix3d R = project_so3(m);
  EXPECT_NEAR(R.determinant(), 1.0, 1e-12);
  EXPECT_LT((R.transpose() * R - Eigen::Matrix3d::Identity()).norm(), 1e-12);
  EXPECT_LT((project_so3(R) - R).norm(), 1e-12);
}

TEST(Network, AModelWhoseOutputDoesNotFitTheBundlesBlendShapesIsABadBundle) {
  PropBundle box = load_bundle(golden::bundle_folder("box"));
  box.model_path = load_bundle(golden::bundle_folder("pizza")).model_path;  // 9 + 2 outputs, the box has none
  try {
    Network network(box, golden::intrinsics(golden::props().front()), 1);
    FAIL() << "a mismatched model was accepted";
  } catch (const Error& e) {
    EXPECT_EQ(e.status(), VRP_ERROR_BAD_BUNDLE);
    EXPECT_NE(std::string(e.what()).find("output shape"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace vrp

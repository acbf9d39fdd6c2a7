// The decoder survives mangled and hostile input: it returns an error or a message that holds the
// spec's invariants, never crashes, never reads outside the buffer (run under VRP_SANITIZE=ON to
// have ASan prove the last part).
#include <gtest/gtest.h>

#include <cmath>
#include <memory>

#include "fuzz_corpus.hpp"
#include "protocol/codec.hpp"

using namespace vrp::protocol;

namespace {

// What a PropState record and a CameraPose both hold (§5's value rules).
void expect_state_invariants(const StateFields& s) {
  for (float p : s.pose.position) ASSERT_TRUE(std::isfinite(p));
  double n2 = 0;
  for (float q : s.pose.orientation) n2 += static_cast<double>(q) * q;
  ASSERT_LE(std::fabs(std::sqrt(n2) - 1.0), kQuaternionTolerance);
  ASSERT_TRUE(s.confidence >= 0.0f && s.confidence <= 1.0f);
  ASSERT_LE(static_cast<int>(s.tracking_state), 2);
}

void expect_invariants(const RecordView& r) {
  expect_state_invariants(r);
  ASSERT_GE(r.prop_id.size(), 1u);
  ASSERT_LE(r.weight_count, kMaxWeights);
  for (size_t i = 0; i < r.weight_count; ++i) ASSERT_TRUE(r.weight(i) >= 0.0f && r.weight(i) <= 1.0f);
}

TEST(ProtocolFuzz, MutatedVectorsNeverBreakTheDecoder) {
  const size_t n = vrp::testing::fuzz_iterations(150000);
  vrp::testing::Mutator mutator(0x5652504D, vrp::testing::golden_corpus());
  auto view = std::make_unique<MessageView>();
  size_t accepted = 0, rejected = 0, cameras = 0, records = 0;
  for (size_t i = 0; i < n; ++i) {
    const std::vector<uint8_t> input = mutator.next();
    // An exact-size heap block, so a read one byte past the message is an ASan error.
    std::unique_ptr<uint8_t[]> blob(new uint8_t[input.size() + (input.empty() ? 1 : 0)]);
    std::copy(input.begin(), input.end(), blob.get());
    const DecodeStatus st = view->parse(blob.get(), input.size());
    if (!st) {
      ++rejected;
      ASSERT_NE(st.error, DecodeError::none);
      ASSERT_EQ(st.detail.rfind(error_name(st.error), 0), 0u) << st.detail;
      continue;
    }
    ++accepted;
    if (view->type() == MessageType::camera_pose) {
      ++cameras;
      expect_state_invariants(view->camera_pose());
    }
    for (size_t k = 0; k < view->record_count(); ++k) expect_invariants(view->record(k));
    records += view->record_count();
  }
  EXPECT_GT(cameras, 0u) << "mutated camera poses must reach the invariants too";
  EXPECT_GT(records, 0u) << "mutated prop states must reach the record rules too";
  EXPECT_EQ(accepted + rejected, n);
  EXPECT_GT(rejected, n / 2) << "mutations should break most messages";
  EXPECT_GT(accepted, 0u) << "some mutations (e.g. of reserved bytes) leave a message valid";
  std::printf("fuzzed %zu inputs: %zu accepted, %zu rejected\n", n, accepted, rejected);
}

}  // namespace

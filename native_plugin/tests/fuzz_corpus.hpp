// Bounded, deterministic mutation fuzzing over the golden vectors, shared by the decoder fuzz tests.
// VRP_FUZZ_ITERATIONS overrides the default count (`make fuzz` runs many more).
#pragma once

#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <random>
#include <vector>

namespace vrp::testing {

inline std::vector<std::vector<uint8_t>> golden_corpus() {
  std::vector<std::vector<uint8_t>> corpus;
  for (const auto& e : std::filesystem::directory_iterator(VRP_TEST_VECTORS_DIR)) {
    if (e.path().extension() != ".bin") continue;
    std::ifstream f(e.path(), std::ios::binary);
    corpus.emplace_back(std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>());
  }
  return corpus;
}

inline size_t fuzz_iterations(size_t fallback) {
  const char* env = std::getenv("VRP_FUZZ_ITERATIONS");
  return env ? static_cast<size_t>(std::strtoull(env, nullptr, 10)) : fallback;
}

// One mutation of a random corpus entry: bit flips, boundary bytes, length-field rewrites,
// truncation, extension and splicing — the ways a network or a hostile sender damages a message.
class Mutator {
 public:
  explicit Mutator(uint64_t seed, std::vector<std::vector<uint8_t>> corpus) : rng_(seed), corpus_(std::move(corpus)) {}

  std::vector<uint8_t> next() {
    std::vector<uint8_t> m = pick();
    const int rounds = 1 + static_cast<int>(rng_() % 4);
    for (int r = 0; r < rounds; ++r) mutate(m);
    return m;
  }

 private:
  const std::vector<uint8_t>& pick() { return corpus_[rng_() % corpus_.size()]; }
  size_t pos(const std::vector<uint8_t>& m) { return m.empty() ? 0 : rng_() % m.size(); }

  void mutate(std::vector<uint8_t>& m) {
    static const uint8_t kBoundary[] = {0x00, 0x01, 0x7F, 0x80, 0xFE, 0xFF};
    switch (rng_() % 7) {
      case 0: if (!m.empty()) m[pos(m)] ^= static_cast<uint8_t>(1u << (rng_() % 8)); break;
      case 1: if (!m.empty()) m[pos(m)] = kBoundary[rng_() % sizeof kBoundary]; break;
      case 2: if (!m.empty()) m[pos(m)] = static_cast<uint8_t>(rng_()); break;
      case 3: m.resize(pos(m)); break;
      case 4: for (int n = static_cast<int>(rng_() % 16); n > 0; --n) m.push_back(static_cast<uint8_t>(rng_())); break;
      case 5: {  // a 16- or 32-bit field (lengths, counts) set to a random or extreme value
        if (m.size() < 4) break;
        const size_t at = rng_() % (m.size() - 3);
        const uint32_t v = (rng_() % 2) ? static_cast<uint32_t>(rng_()) : 0xFFFFFFFFu >> (rng_() % 32);
        for (size_t k = 0; k < ((rng_() % 2) ? 2u : 4u); ++k) m[at + k] = static_cast<uint8_t>(v >> (8 * k));
        break;
      }
      default: {  // splice: the head of this message with the tail of another
        const auto& other = pick();
        const size_t cut = pos(m), from = other.empty() ? 0 : rng_() % other.size();
        m.resize(cut);
        m.insert(m.end(), other.begin() + static_cast<std::ptrdiff_t>(from), other.end());
      }
    }
  }

  std::mt19937_64 rng_;
  std::vector<std::vector<uint8_t>> corpus_;
};

}  // namespace vrp::testing

// Configuration batches: the capsules of every configuration in a batch are capsules_W's, and
// every pair's signed distance from the one lean batch is the scalar cycle's per-pair `exact`
// distance (to 1e-12 m) and `reference`'s (to 1e-12 m), for batches of 1 to 8 configurations.
#include "capwatch/backends/exact.hpp"
#include "capwatch/backends/reference.hpp"
#include "capwatch/core/rng.hpp"
#include "capwatch/kinematics/candidates.hpp"
#include "capwatch/kinematics/config_batch.hpp"
#include "kinematics_test_support.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace capwatch::kinematics {
namespace {

using testing::kCell;

std::vector<double> random_configurations(const Cell& cell, std::size_t count, Rng& rng) {
  std::vector<double> q;
  for (std::size_t c = 0; c < count; ++c) {
    for (std::size_t j = 0; j < cell.num_joints(); ++j) {
      q.push_back(rng.uniform(cell.lower_limits()[j], cell.upper_limits()[j]));
    }
  }
  return q;
}

TEST(ConfigurationBatch, MatchesTheScalarCycleInEveryConfiguration) {
  // 442 random configurations of the default cell in batches of 1..8: the capsules are bit-equal
  // to capsules_W of each configuration, and each candidate pair' distance agrees with
  // exact's and reference's per-pair distance to 1e-12 m.
  const Cell cell = Cell::load(kCell);
  const std::vector<PairIndex> pairs = load_candidates(cell, "");
  ConfigurationBatch batch(cell, pairs);
  ASSERT_EQ(batch.max_configurations(), kConfigurationsPerBatch);
  ExactBackend exact, scalar;
  ReferenceBackend reference;
  CellState state = cell.make_state();
  std::vector<Capsule> caps = cell.make_capsule_buffer();
  Rng rng(7);
  double worst_exact_m = 0.0, worst_reference_m = 0.0;
  std::size_t checked = 0;
  for (std::size_t round = 0; round < 100; ++round) {
    const std::size_t count = 1 + round % kConfigurationsPerBatch;
    const std::vector<double> q = random_configurations(cell, count, rng);
    batch.set_configurations(q);
    ASSERT_EQ(batch.count(), count);
    ASSERT_EQ(batch.capsules().size(), count * cell.num_components());
    std::vector<double> d(count * pairs.size());
    batch.signed_distances(exact, d);
    for (std::size_t c = 0; c < count; ++c) {
      cell.capsules_W(std::span<const double>(q).subspan(c * cell.num_joints(), cell.num_joints()),
                      state, caps);
      for (std::size_t i = 0; i < caps.size(); ++i) {
        EXPECT_EQ(batch.capsule(c, i).p0_W, caps[i].p0_W);
        EXPECT_EQ(batch.capsule(c, i).p1_W, caps[i].p1_W);
        EXPECT_EQ(batch.capsules().capsule(c * caps.size() + i).p1_W, caps[i].p1_W);
      }
      for (std::size_t k = 0; k < pairs.size(); ++k) {
        const Capsule& a = caps[pairs[k].a];
        const Capsule& b = caps[pairs[k].b];
        const double got = d[c * pairs.size() + k];
        ASSERT_FALSE(std::isnan(got));
        worst_exact_m = std::max(worst_exact_m, std::abs(got - scalar.distance(a, b).distance_m));
        worst_reference_m =
            std::max(worst_reference_m, std::abs(got - reference.distance(a, b).distance_m));
        ++checked;
      }
    }
  }
  EXPECT_EQ(checked, 442u * pairs.size());
  EXPECT_LE(worst_exact_m, 1e-12);
  EXPECT_LE(worst_reference_m, 1e-12);
}

TEST(ConfigurationBatch, RefusesWrongSizesAndIndices) {
  // A joint vector that is not a whole number of configurations, more configurations than the
  // batch holds, no configuration, a pair outside the cell, or a batch of zero are refused.
  const Cell cell = Cell::load(kCell);
  ConfigurationBatch batch(cell, {{0, 7}}, 2);
  EXPECT_THROW(batch.set_configurations(std::vector<double>(13, 0.0)), std::invalid_argument);
  EXPECT_THROW(batch.set_configurations(std::vector<double>(36, 0.0)), std::invalid_argument);
  EXPECT_THROW(batch.set_configurations({}), std::invalid_argument);
  EXPECT_THROW(ConfigurationBatch(cell, {{0, 12}}), std::invalid_argument);
  EXPECT_THROW(ConfigurationBatch(cell, {{0, 7}}, 0), std::invalid_argument);
  batch.set_configurations(std::vector<double>(24, 0.0));
  ExactBackend exact;
  std::vector<double> wrong(3);
  EXPECT_THROW(batch.signed_distances(exact, wrong), std::invalid_argument);
}

}  // namespace
}  // namespace capwatch::kinematics

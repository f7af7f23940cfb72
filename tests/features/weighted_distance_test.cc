#include "capgrasp/features/weighted_distance.h"

#include <gtest/gtest.h>

#include <cmath>

#include "capgrasp/features/bag.h"
#include "capgrasp/util/error.h"

namespace capgrasp {
namespace {

Bag BagOf(int bits, std::vector<int> words) { return Bag::FromCodewords(bits, words); }

TEST(WeightedDistance, DefaultsAreTheJaccardDistance) {
  const Bag a = BagOf(100, {1, 2, 3, 70});
  const Bag b = BagOf(100, {2, 3, 4});
  const CapDistanceOptions jaccard;
  EXPECT_TRUE(jaccard.IsJaccard());
  EXPECT_DOUBLE_EQ(CapDistance(a, b, jaccard), JaccardDistance(a, b));  // 3/5
  EXPECT_DOUBLE_EQ(CapDistance(a, b, jaccard), 0.6);
  EXPECT_DOUBLE_EQ(CapDistance(Bag(100), Bag(100), jaccard), 1.0);  // eq. 3's empty case
}

TEST(WeightedDistance, WeightsAgainstHandComputedValues) {
  // A = {1, 2, 3, 70}, B = {2, 3, 4}.
  const Bag a = BagOf(100, {1, 2, 3, 70});
  const Bag b = BagOf(100, {2, 3, 4});
  CapDistanceOptions w;
  w.weights.assign(100, 1.0);
  w.weights[2] = 3;   // shared
  w.weights[70] = 0;  // query-only, ignored
  w.weights[4] = 2;   // database-only
  // I = 3 + 1 = 4, a = w(1) + w(70) = 1, b = w(4) = 2: D = 1 - 4 / 7.
  EXPECT_NEAR(CapDistance(a, b, w), 3.0 / 7.0, 1e-15);
  EXPECT_DOUBLE_EQ(WeightedCount(a, w), 5.0);
  w.weights.assign(100, 0.0);  // nothing weighs anything: no evidence
  EXPECT_DOUBLE_EQ(CapDistance(a, b, w), 1.0);
}

TEST(WeightedDistance, IdfWeighsWordsByTheCapsHoldingThem) {
  // Word 0 in all 4 caps, word 1 in 2, word 2 in 1, word 3 in none.
  const std::vector<Bag> caps = {
      BagOf(4, {0, 1, 2}), BagOf(4, {0, 1}), BagOf(4, {0}), BagOf(4, {0})};
  const std::vector<double> w = IdfWeights(caps);
  ASSERT_EQ(w.size(), 4u);
  EXPECT_DOUBLE_EQ(w[0], 0.0);
  EXPECT_DOUBLE_EQ(w[1], std::log(2.0));
  EXPECT_DOUBLE_EQ(w[2], std::log(4.0));
  EXPECT_DOUBLE_EQ(w[3], 0.0);  // a word in no cap can match nothing: no weight
  EXPECT_THROW(IdfWeights(std::vector<Bag>{}), Error);
  EXPECT_THROW(IdfWeights(std::vector<Bag>{Bag(4), Bag(8)}), Error);
}

TEST(WeightedDistance, IdfRanksARareSharedWordAboveACommonOne) {
  // Word 0 is in every cap, word 1 only in y's. For the query {0, 1} Jaccard ranks z first
  // (shares word 0 with the smallest union), idf ranks y first: it alone shares the rare
  // word, and word 0 weighs log(3 / 3) = 0.
  const int bits = 16;
  const CapSet x{.omega_sr = 1, .caps = {BagOf(bits, {0, 2, 3})}};
  const CapSet y{.omega_sr = 1, .caps = {BagOf(bits, {0, 1, 4, 5, 7, 8})}};
  const CapSet z{.omega_sr = 1, .caps = {BagOf(bits, {0})}};
  const std::vector<Bag> all = {x.caps[0], y.caps[0], z.caps[0]};
  const Bag q = BagOf(bits, {0, 1});
  WeightedCapIndex jaccard{CapDistanceOptions{}};
  CapDistanceOptions idf;
  idf.weights = IdfWeights(all);
  WeightedCapIndex weighted(idf);
  for (const CapSet* s : {&x, &y, &z}) {
    jaccard.Add(*s);
    weighted.Add(*s);
  }
  const std::vector<double> dj = jaccard.DistancesTo(q);
  const std::vector<double> dw = weighted.DistancesTo(q);
  EXPECT_NEAR(dj[0], 1.0 - 1.0 / 4.0, 1e-15);
  EXPECT_NEAR(dj[1], 1.0 - 2.0 / 6.0, 1e-15);
  EXPECT_NEAR(dj[2], 1.0 - 1.0 / 2.0, 1e-15);
  // idf: x and z share only the weightless word; y: I = log 3, b = 4 log 3: 1 - 1/5.
  EXPECT_DOUBLE_EQ(dw[0], 1.0);
  EXPECT_DOUBLE_EQ(dw[2], 1.0);
  EXPECT_NEAR(dw[1], 0.8, 1e-12);
}

TEST(WeightedDistance, IndexGivesEquationsOneAndTwo) {
  const int bits = 130;
  // Two models of two caps each.
  CapSet m0{.omega_sr = 1, .caps = {BagOf(bits, {1, 2, 3}), BagOf(bits, {100, 101})}};
  CapSet m1{.omega_sr = 1, .caps = {BagOf(bits, {5, 6}), BagOf(bits, {1, 2, 128})}};
  CapDistanceOptions o;
  o.weights.assign(bits, 1.0);
  o.weights[128] = 2;
  WeightedCapIndex index(o);
  index.Add(m0);
  index.Add(m1);
  ASSERT_EQ(index.size(), 2);
  const Bag q = BagOf(bits, {1, 2});
  const std::vector<double> d = index.DistancesTo(q);
  // m0: best cap {1,2,3}: 1 - 2/3; m1: {1,2,128}: I = 2, b = 2: 1 - 2/4.
  EXPECT_NEAR(d[0], 1.0 / 3.0, 1e-15);
  EXPECT_NEAR(d[1], 0.5, 1e-15);
  // Eq. 2: min over pairs; m0 against itself is 0.
  const std::vector<double> d2 = index.DistancesTo(m0);
  EXPECT_DOUBLE_EQ(d2[0], 0.0);
  EXPECT_NEAR(d2[1], 1.0 - 2.0 / 5.0, 1e-15);  // {1,2,3} vs {1,2,128}: I 2, a 1, b 2
  // Bad options name the field when the first set arrives.
  CapDistanceOptions bad;
  bad.weights.assign(7, 1.0);
  WeightedCapIndex wrong(bad);
  EXPECT_THROW(wrong.Add(m0), Error);
  // A cap or query of another size than the weights is refused, not read past the end.
  CapDistanceOptions fits;
  fits.weights.assign(bits, 1.0);
  WeightedCapIndex sized(fits);
  sized.Add(m0);
  EXPECT_THROW(sized.Add(CapSet{.omega_sr = 1, .caps = {Bag(bits + 64)}}), Error);
  EXPECT_THROW(sized.DistancesTo(Bag(bits + 64)), Error);
  EXPECT_THROW(CapDistance(Bag(bits + 64), Bag(bits + 64), fits), Error);
}

}  // namespace
}  // namespace capgrasp

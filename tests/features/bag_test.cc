#include "capgrasp/features/bag.h"

#include <gtest/gtest.h>

#include <numbers>
#include <random>

#include "capgrasp/util/error.h"

namespace capgrasp {
namespace {

Bag BagOf(int bits, std::vector<int> words) { return Bag::FromCodewords(bits, words); }

TEST(Bag, SetTestCountAndWordLayout) {
  Bag b(130);
  EXPECT_EQ(b.words().size(), 3u);
  b.Set(0);
  b.Set(64);
  b.Set(129);
  b.Set(129);  // presence, not counts
  EXPECT_EQ(b.Count(), 3);
  EXPECT_TRUE(b.Test(64));
  EXPECT_FALSE(b.Test(63));
  EXPECT_EQ(b.words()[0], 1u);
  EXPECT_EQ(b.words()[1], 1u);
  EXPECT_EQ(b.words()[2], 2u);
  EXPECT_THROW(b.Set(130), Error);
  EXPECT_THROW(Bag::FromWords(130, {0, 0, 4}), Error);  // bit 130 is past the end
  EXPECT_EQ(Bag::FromWords(130, {1, 1, 2}), b);
}

TEST(Bag, JaccardAgainstHandComputedValues) {
  // A = {1, 2, 3, 70}, B = {2, 3, 4}: |A n B| = 2, |A u B| = 5, J = 3/5.
  const Bag a = BagOf(100, {1, 2, 3, 70});
  const Bag b = BagOf(100, {2, 3, 4});
  EXPECT_EQ(IntersectionCount(a, b), 2);
  EXPECT_EQ(UnionCount(a, b), 5);
  EXPECT_DOUBLE_EQ(JaccardDistance(a, b), 0.6);
  EXPECT_DOUBLE_EQ(JaccardDistance(a, a), 0.0);
  EXPECT_DOUBLE_EQ(JaccardDistance(a, BagOf(100, {5, 6})), 1.0);
  // Documented convention: two empty bags are maximally distant.
  EXPECT_DOUBLE_EQ(JaccardDistance(Bag(100), Bag(100)), 1.0);
  EXPECT_DOUBLE_EQ(JaccardDistance(a, Bag(100)), 1.0);
  EXPECT_THROW(JaccardDistance(a, Bag(101)), Error);
}

// View v's bag holds only codeword v: a cap's bag is exactly its member set.
std::vector<Bag> OneWordPerView(int bits = 64) {
  std::vector<Bag> bags;
  for (int v = 0; v < kNumViews; ++v) bags.push_back(BagOf(bits, {v}));
  return bags;
}

TEST(Cap, IsTheOrOfItsMemberViews) {
  const auto bags = OneWordPerView();
  for (SolidAngle omega : kStandardSolidAngles) {
    for (int v : {0, 17, 59}) {
      const Bag cap = MakeCap(bags, v, Steradians(omega));
      const auto members = CapMembers(v, omega);
      EXPECT_EQ(cap.Count(), static_cast<int>(members.size()));
      for (int m : members) EXPECT_TRUE(cap.Test(m));
    }
  }
  EXPECT_EQ(MakeCap(bags, 5, 0.0), bags[5]);
  EXPECT_EQ(MakeCap(bags, 5, std::numbers::pi).Count(), 12);  // the table's count
}

TEST(CapSet, SixtyCapsOrOneForTheWholeSphere) {
  const auto bags = OneWordPerView();
  const CapSet pi = MakeCapSet(bags, SolidAngle::kPi);
  ASSERT_EQ(pi.caps.size(), 60u);
  EXPECT_EQ(pi.caps[7], MakeCap(bags, 7, std::numbers::pi));
  const CapSet all = MakeCapSet(bags, SolidAngle::k4Pi);
  ASSERT_EQ(all.caps.size(), 1u);
  EXPECT_EQ(all.caps[0].Count(), 60);
  EXPECT_EQ(all.CenterView(0), 0);
}

TEST(CapSet, DistancesAreMinimaAndBestViewMostShared) {
  // Two "models" over 8 words; caps at Omega = 0 are the view bags themselves.
  std::vector<Bag> m(kNumViews, Bag(8)), n(kNumViews, Bag(8));
  m[3] = BagOf(8, {0, 1, 2, 3});
  m[9] = BagOf(8, {0, 1});
  n[4] = BagOf(8, {0, 1, 2});
  const CapSet a = MakeCapSet(m, SolidAngle::k0);
  const CapSet b = MakeCapSet(n, SolidAngle::k0);
  const Bag q = BagOf(8, {0, 1, 5});
  // m[3]: I = 2, U = 5 -> 0.6; m[9]: I = 2, U = 3 -> 1/3 (eq. 1 takes the minimum).
  EXPECT_DOUBLE_EQ(Distance(a, q), 1.0 / 3.0);
  // Eq. 4: most shared words; views 3 and 9 both share 2 -> the lower index.
  EXPECT_EQ(BestView(a, q), 3);
  // Eq. 2: min over pairs: m[3] vs n[4]: 1/4; m[9] vs n[4]: 1/3.
  EXPECT_DOUBLE_EQ(Distance(a, b), 0.25);
  EXPECT_DOUBLE_EQ(Distance(b, a), 0.25);
}

TEST(Bag, WordsInAtLeastCountsPresenceAcrossBags) {
  const std::vector<Bag> bags = {BagOf(70, {1, 2, 65}), BagOf(70, {2, 3, 65}), BagOf(70, {2, 4})};
  EXPECT_EQ(WordsInAtLeast(bags, 1), BagOf(70, {1, 2, 3, 4, 65}));  // the OR
  EXPECT_EQ(WordsInAtLeast(bags, 2), BagOf(70, {2, 65}));
  EXPECT_EQ(WordsInAtLeast(bags, 3), BagOf(70, {2}));
  // More than there are bags: every bag must have it.
  EXPECT_EQ(WordsInAtLeast(bags, 9), BagOf(70, {2}));
  EXPECT_THROW(WordsInAtLeast(bags, 0), Error);
  EXPECT_THROW(WordsInAtLeast({}, 1), Error);
  Bag a = BagOf(70, {1, 2, 65});
  a &= BagOf(70, {2, 65, 66});
  EXPECT_EQ(a, BagOf(70, {2, 65}));
  EXPECT_THROW(a &= Bag(71), Error);
}

TEST(Cap, MinViewsKeepsWordsSeenInSeveralMembers) {
  // Every view has word 0; view v also has word 1 + v % 2 and its own word 3 + v.
  std::vector<Bag> bags;
  for (int v = 0; v < kNumViews; ++v) bags.push_back(BagOf(64, {0, 1 + v % 2, 3 + v}));
  const Bag all = MakeCap(bags, 0, 4 * std::numbers::pi);
  EXPECT_EQ(all.Count(), 63);  // 0, 1, 2 and 60 own words
  const Bag two = MakeCap(bags, 0, 4 * std::numbers::pi, 2);
  EXPECT_EQ(two, BagOf(64, {0, 1, 2}));                                   // own words are seen once
  EXPECT_EQ(MakeCap(bags, 0, 4 * std::numbers::pi, 31), BagOf(64, {0}));  // 30 views each have 1, 2
  // A one-view cap keeps its words whatever min_views is.
  EXPECT_EQ(MakeCap(bags, 7, 0.0, 3), bags[7]);
  const CapSet set = MakeCapSet(bags, SolidAngle::k4Pi, 2);
  ASSERT_EQ(set.caps.size(), 1u);
  EXPECT_EQ(set.caps[0], two);
}

// A naive reference for CapIndex.
std::vector<CapMatch> Naive(const std::vector<CapSet>& sets, const Bag& q, int k, int exclude) {
  std::vector<CapMatch> all;
  for (int i = 0; i < static_cast<int>(sets.size()); ++i) {
    if (i == exclude) continue;
    CapMatch m{i, Distance(sets[i], q), BestView(sets[i], q), 0};
    for (const Bag& c : sets[i].caps)
      m.shared_words = std::max(m.shared_words, IntersectionCount(c, q));
    all.push_back(m);
  }
  std::stable_sort(all.begin(), all.end(), [](const CapMatch& a, const CapMatch& b) {
    return a.distance < b.distance;
  });
  all.resize(std::min<std::size_t>(k, all.size()));
  return all;
}

TEST(CapIndex, MatchesANaiveLoop) {
  std::mt19937_64 rng(7);
  const int bits = 150;
  for (SolidAngle omega : {SolidAngle::kPiOver3, SolidAngle::k4Pi}) {
    std::vector<CapSet> sets;
    CapIndex index(bits);
    for (int model = 0; model < 40; ++model) {
      std::vector<Bag> views;
      for (int v = 0; v < kNumViews; ++v) {
        Bag b(bits);
        for (int t = 0; t < 6; ++t) b.Set(static_cast<int>(rng() % 40) + (model % 4) * 20);
        views.push_back(b);
      }
      sets.push_back(MakeCapSet(views, omega));
      EXPECT_EQ(index.Add(sets.back()), model);
    }
    for (int trial = 0; trial < 10; ++trial) {
      Bag q(bits);
      for (int t = 0; t < 15; ++t) q.Set(static_cast<int>(rng() % 100));
      const int exclude = trial % 2 ? trial : -1;
      const auto got = index.Search(q, 7, exclude);
      const auto want = Naive(sets, q, 7, exclude);
      ASSERT_EQ(got.size(), want.size());
      for (std::size_t i = 0; i < got.size(); ++i) {
        EXPECT_EQ(got[i].model, want[i].model);
        EXPECT_DOUBLE_EQ(got[i].distance, want[i].distance);
        EXPECT_EQ(got[i].best_view, want[i].best_view);
        EXPECT_EQ(got[i].shared_words, want[i].shared_words);
      }
    }
    // A CapSet query (eq. 2) equals the naive minimum over pairs.
    const auto all = index.MatchAll(sets[3]);
    for (int i = 0; i < index.size(); ++i)
      EXPECT_DOUBLE_EQ(all[i].distance, Distance(sets[i], sets[3]));
    EXPECT_DOUBLE_EQ(all[3].distance, 0.0);
    EXPECT_THROW(index.Search(Bag(bits + 1), 1), Error);
  }
}

}  // namespace
}  // namespace capgrasp

#include "capgrasp/features/codebook.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

#include "capgrasp/util/error.h"
#include "capgrasp/views/viewpoints.h"

namespace capgrasp {
namespace {

// SIFT-like uint8 descriptors: `clusters` random prototypes, each feature a noisy copy.
std::vector<std::uint8_t> SiftLike(int clusters, int per, double noise, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g(0.0, noise);
  std::vector<std::vector<double>> proto(clusters, std::vector<double>(128));
  for (auto& p : proto)
    for (double& v : p) v = (rng() % 4 == 0) ? static_cast<double>(rng() % 160) : 0.0;
  std::vector<std::uint8_t> out;
  for (int i = 0; i < clusters * per; ++i)
    for (int d = 0; d < 128; ++d)
      out.push_back(
          static_cast<std::uint8_t>(std::clamp(proto[i % clusters][d] + g(rng), 0.0, 255.0)));
  return out;
}

TEST(Codebook, TrainingViewsAreTheSixNearestToTheBoxFaces) {
  const auto views = TrainingViews(Eigen::Matrix3d::Identity());
  ASSERT_EQ(views.size(), 6u);
  const Eigen::Vector3d dirs[6] = {Eigen::Vector3d::UnitX(),
                                   -Eigen::Vector3d::UnitX(),
                                   Eigen::Vector3d::UnitY(),
                                   -Eigen::Vector3d::UnitY(),
                                   Eigen::Vector3d::UnitZ(),
                                   -Eigen::Vector3d::UnitZ()};
  for (int i = 0; i < 6; ++i) {
    EXPECT_EQ(views[i], NearestView(dirs[i]));
    // No other view is closer to that face normal.
    for (int v = 0; v < kNumViews; ++v)
      EXPECT_GE(ViewDirections()[views[i]].dot(dirs[i]) + 1e-12, ViewDirections()[v].dot(dirs[i]));
  }
  Eigen::Matrix3d bad = Eigen::Matrix3d::Identity();
  bad(0, 0) = 0;
  EXPECT_THROW(TrainingViews(bad), Error);
}

TEST(Codebook, QuantiseIsTheExactNearestWord) {
  std::mt19937_64 rng(4);
  Codebook cb;
  cb.words = FloatRows(300, 128);
  for (float& v : cb.words.data) v = static_cast<float>(rng() % 2000) / 10.0f;
  // Make words 10 and 11 almost tie for many features: 11 = 10 + tiny.
  for (int d = 0; d < 128; ++d) cb.words.row(11)[d] = cb.words.row(10)[d] + (d == 0 ? 1e-3f : 0.f);
  std::vector<std::uint8_t> desc(500 * 128);
  for (std::size_t i = 0; i < desc.size(); ++i) desc[i] = static_cast<std::uint8_t>(rng() % 200);
  for (int d = 0; d < 128; ++d) desc[7 * 128 + d] = static_cast<std::uint8_t>(cb.words.row(10)[d]);
  const auto got = Quantise(cb, desc, 2);
  ASSERT_EQ(got.size(), 500u);
  for (int i = 0; i < 500; ++i) {
    int best = -1;
    double bd = 1e300;
    for (int w = 0; w < 300; ++w) {
      double s = 0;
      for (int d = 0; d < 128; ++d)
        s += std::pow(double(desc[i * 128 + d]) - cb.words.row(w)[d], 2);
      if (s < bd) bd = s, best = w;
    }
    EXPECT_EQ(got[i], best) << "feature " << i;
  }
  EXPECT_EQ(Quantiser(cb).Nearest(desc, 1), got);
  EXPECT_TRUE(Quantise(cb, {}, 1).empty());
}

TEST(Codebook, KMeansFindsSeparatedClusters) {
  const auto desc = SiftLike(6, 30, 3.0, 2);
  const FloatRows pts = FloatRows::FromBytes(desc, 128);
  const KMeansResult km = KMeans(pts, 6, {.max_iterations = 50, .seed = 3, .jobs = 2});
  EXPECT_TRUE(km.converged);
  // Points of one prototype (i % 6) share a label, and labels differ across prototypes.
  for (int i = 6; i < 180; ++i) EXPECT_EQ(km.labels[i], km.labels[i % 6]);
  std::set<int> distinct(km.labels.begin(), km.labels.begin() + 6);
  EXPECT_EQ(distinct.size(), 6u);
  const KMeansResult again = KMeans(pts, 6, {.max_iterations = 50, .seed = 3, .jobs = 1});
  EXPECT_EQ(again.labels, km.labels);
  EXPECT_EQ(again.centres.data, km.centres.data);
}

TEST(Codebook, BuildsByAffinityPropagationAndByKMeans) {
  const auto desc = SiftLike(12, 25, 4.0, 8);
  CodebookOptions o{.target_words = 12, .knn = 60, .jobs = 2};
  const Codebook ap = BuildCodebook(desc, o);
  EXPECT_EQ(ap.method, CodebookMethod::kAffinityPropagation);
  EXPECT_EQ(ap.size(), 12);
  EXPECT_EQ(ap.dims(), 128);
  EXPECT_EQ(ap.stats.training_features, 300u);
  EXPECT_TRUE(ap.stats.converged);
  EXPECT_LT(ap.stats.preference, 0);
  EXPECT_NE(ap.parameters_json.find("\"knn\":60"), std::string::npos);
  // Each word is the mean of one prototype's features: quantising recovers the prototypes.
  const auto words = Quantise(ap, desc, 2);
  for (int i = 12; i < 300; ++i) EXPECT_EQ(words[i], words[i % 12]);

  o.method = CodebookMethod::kKMeans;
  const Codebook km = BuildCodebook(desc, o);
  EXPECT_EQ(km.size(), 12);
  EXPECT_EQ(km.method, CodebookMethod::kKMeans);
  EXPECT_THROW(BuildCodebook(std::vector<std::uint8_t>(128 * 5), o), Error);  // too few
  EXPECT_THROW((CodebookOptions{.knn = 0}).Validate(), Error);
}

TEST(Codebook, TrainsOnASeededDrawBeyondItsBudget) {
  const auto desc = SiftLike(12, 25, 4.0, 8);  // 300 features
  CodebookOptions o{.target_words = 12, .knn = 40, .jobs = 2};
  o.max_training_features = 120;
  const Codebook a = BuildCodebook(desc, o);
  EXPECT_EQ(a.stats.training_features, 120u);
  EXPECT_NE(a.parameters_json.find("\"max_training_features\":120"), std::string::npos);
  const Codebook b = BuildCodebook(desc, o);
  EXPECT_EQ(a.words.data, b.words.data);  // the draw is seeded
  // A draw of 120 of 12 prototypes' 300 features still finds the 12 prototypes.
  EXPECT_EQ(a.size(), 12);
  const auto words = Quantise(a, desc, 2);
  for (int i = 12; i < 300; ++i) EXPECT_EQ(words[i], words[i % 12]);
  // Another seed draws other features (the words are other means of the same prototypes).
  o.seed = 2;
  EXPECT_NE(BuildCodebook(desc, o).words.data, a.words.data);
  // Under the budget every feature trains.
  o.max_training_features = 300;
  EXPECT_EQ(BuildCodebook(desc, o).stats.training_features, 300u);
  // Releases recorded before the budget read as "all features".
  std::string old_json = CodebookOptions{}.ToJson();
  const std::string key = "\"max_training_features\":250000,";
  ASSERT_NE(old_json.find(key), std::string::npos);
  old_json.erase(old_json.find(key), key.size());
  EXPECT_EQ(CodebookOptions::FromJson(old_json).max_training_features, 0u);
  EXPECT_EQ(CodebookOptions::FromJson(CodebookOptions{}.ToJson()).max_training_features, 250000u);
}

}  // namespace
}  // namespace capgrasp

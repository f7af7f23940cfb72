// Geometric verification (align/verify.h): a noisy scan of a model re-ranks that model, stored
// at another size, above a wrong model the bag search put first; the models beyond the top K
// keep the bag's order; the fit of the right model is near 0 and of the wrong one far from it;
// the checks on a pool give the same, and the check's pose starts an alignment; bad options
// and inputs are refused naming the field; the hub correction (align/fit_priors.h) on known
// scores: a model that fits every scan loses its first place, its own scans left out; the
// z-scored form.
#include "capgrasp/align/verify.h"

#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "capgrasp/align/aligner.h"
#include "capgrasp/align/fit_priors.h"
#include "capgrasp/geometry/stats.h"
#include "capgrasp/util/error.h"
#include "capgrasp/util/thread_pool.h"
#include "capgrasp/views/sensor.h"

namespace capgrasp::align {
namespace {

// An asymmetric solid: a box with an arm and a knob off-centre.
Mesh LShape() {
  Mesh m = MakeBox({0.12, 0.08, 0.05});
  Mesh arm = MakeBox({0.04, 0.04, 0.09});
  arm.Transform(Eigen::Affine3d(Eigen::Translation3d(0.04, 0.02, 0.06)));
  Mesh knob = MakeBox({0.03, 0.05, 0.02});
  knob.Transform(Eigen::Affine3d(Eigen::Translation3d(-0.07, -0.01, 0.0)));
  m.Append(arm);
  m.Append(knob);
  return m;
}

// Two noisy sensor frames of `mesh` turned and moved, 0.7 m away.
std::vector<DepthFrame> Scan(const Mesh& mesh) {
  Mesh posed = mesh;
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.linear() = Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 1, 0).normalized()).toRotationMatrix();
  pose.translation() = Eigen::Vector3d(0.3, 0.1, 0);
  posed.Transform(Eigen::Affine3d(pose.matrix()));
  const EmbreeScene scene(posed);
  const MeshStats stats = ComputeMeshStats(posed);
  const PinholeIntrinsics k;
  std::vector<DepthFrame> frames;
  int seed = 1;
  for (const Eigen::Vector3d& d : {Eigen::Vector3d(0.2, -1, 0.4), Eigen::Vector3d(0.6, -1, 0.1)}) {
    const Eigen::Isometry3d cam =
        LookAt(stats.sphere_center + 0.7 * d.normalized(), stats.sphere_center);
    SensorNoise noise;
    noise.enabled = true;
    noise.seed = static_cast<std::uint64_t>(seed++);
    frames.push_back({RenderSensorView(scene, k, cam, noise, 1), k, cam});
  }
  return frames;
}

AlignSource SourceOf(const std::vector<DepthFrame>& frames) {
  QueryCap q;  // no codebook: centroid and centre direction only
  std::vector<Eigen::Vector3d> points;
  for (const DepthFrame& f : frames)
    for (const auto& p : BackProject(f, 2)) points.push_back(p);
  for (const auto& p : points) q.centroid += p;
  q.centroid /= static_cast<double>(points.size());
  q.center_direction = (frames[0].camera_to_world.translation() - q.centroid).normalized();
  return ScanSource(frames, q);
}

struct Fixture {
  EmbreeDevice device;
  AlignModel right, wrong;
  VerifySource scan;
  Fixture() {
    Mesh big = LShape();
    big.Scale(2.0);  // stored at twice the scanned size: the scale comes from the scan
    right = PrepareModel(device, big, ComputeMeshStats(big), {}, {});
    const Mesh ball = MakeSphere(0.08);
    wrong = PrepareModel(device, ball, ComputeMeshStats(ball), {}, {});
    scan = MakeVerifySource(SourceOf(Scan(LShape())));
  }
};

TEST(Verify, AScanReRanksItsModelAboveAWrongFirstMatch) {
  const Fixture f;
  const std::vector<CapMatch> matches = {{.model = 7, .distance = 0.3},
                                         {.model = 4, .distance = 0.5}};
  const std::vector<const AlignModel*> models = {&f.wrong, &f.right};
  VerifyOptions fit_only;  // the fit alone (no bag distance, scan -> model only)
  fit_only.bag_weight = 0;
  fit_only.visibility_pixels = 0;
  const std::vector<VerifiedMatch> out = Rerank(f.scan, matches, models, fit_only);
  ASSERT_EQ(out.size(), 2u);
  EXPECT_EQ(out[0].match.model, 4);  // the right shape first
  EXPECT_EQ(out[1].match.model, 7);
  // Fit: the mean capped distance over the inlier radius. The true shape's points lie on it up
  // to the sensor's noise (measured 0.35 here: millimetres against a 1 cm cap); few of them
  // lie on the sphere (0.92).
  EXPECT_LT(out[0].fit, 0.45);
  EXPECT_GT(out[1].fit, 0.8);
  EXPECT_DOUBLE_EQ(out[0].score, out[0].fit);  // bag weight 0
  // With the reverse fit (the model surface the cameras would see must be near scan points).
  VerifyOptions both = fit_only;
  both.visibility_pixels = 32;
  const auto with_vis = Rerank(f.scan, matches, models, both);
  EXPECT_EQ(with_vis[0].match.model, 4);
  EXPECT_LT(with_vis[0].fit, 0.45);
  EXPECT_GT(with_vis[1].fit, 0.6);
  const FitCheck c = CheckFit(f.scan, f.right, fit_only);
  EXPECT_NEAR(c.scale, 2.0, 0.3);  // scan radius to the stored model's
  EXPECT_DOUBLE_EQ(c.fit, out[0].fit);
}

// The checks on a pool give the same re-ranking; the pose of the right model, carried to the
// stored model's scale (PoseAtScale, the pipeline's align_seed), starts an alignment that fits
// as the full one does.
TEST(Verify, OnAPoolTheSameAndItsPoseStartsTheAlignment) {
  const Fixture f;
  const std::vector<CapMatch> matches = {{.model = 7, .distance = 0.3},
                                         {.model = 4, .distance = 0.5}};
  const std::vector<const AlignModel*> models = {&f.wrong, &f.right};
  const std::vector<VerifiedMatch> one = Rerank(f.scan, matches, models, {});
  ThreadPool pool(2);
  const std::vector<VerifiedMatch> two = Rerank(f.scan, matches, models, {}, &pool);
  ASSERT_EQ(one.size(), two.size());
  for (std::size_t i = 0; i < one.size(); ++i) {
    EXPECT_EQ(one[i].match.model, two[i].match.model);
    EXPECT_EQ(one[i].fit, two[i].fit);
    EXPECT_EQ(one[i].scale, two[i].scale);
    EXPECT_TRUE(one[i].pose.isApprox(two[i].pose, 0));
  }
  ASSERT_EQ(one[0].match.model, 4);
  const AlignSource full = SourceOf(Scan(LShape()));
  const AlignSource at2 = ScaledSource(full, 2.0);  // the stored model's size
  const Eigen::Isometry3d start = PoseAtScale(one[0].pose, full.centroid, one[0].scale, 2.0);
  const AlignResult seeded = AlignFromStarts(at2, f.right, std::vector<Eigen::Isometry3d>{start});
  const AlignResult aligned = Align(at2, f.right);
  EXPECT_LT(seeded.icp.robust_cost_m, 1.1 * aligned.icp.robust_cost_m);
  EXPECT_GT(seeded.icp.inlier_fraction, 0.95 * aligned.icp.inlier_fraction);
  EXPECT_GT(seeded.icp.inlier_fraction, 0.5);  // not a stray pose
}

TEST(Verify, BagWeightAndTopKDecideWhatMoves) {
  const Fixture f;
  const std::vector<CapMatch> matches = {{.model = 7, .distance = 0.0},
                                         {.model = 4, .distance = 1.0}};
  const std::vector<const AlignModel*> models = {&f.wrong, &f.right};
  // The fit alone moves the right shape up; the default bag weight (1) keeps a bag gap of 1.0
  // over a fit gap under 1 (the bag's first stays).
  VerifyOptions no_bag;
  no_bag.bag_weight = 0;
  EXPECT_EQ(Rerank(f.scan, matches, models, no_bag)[0].match.model, 4);
  EXPECT_EQ(Rerank(f.scan, matches, models, {})[0].match.model, 7);
  // Only the top 1 is checked: nothing moves, the second is not fitted.
  VerifyOptions one;
  one.top_k = 1;
  const std::vector<const AlignModel*> first_only = {&f.wrong};
  const auto out = Rerank(f.scan, matches, first_only, one);
  EXPECT_EQ(out[0].match.model, 7);
  EXPECT_EQ(out[1].match.model, 4);
  EXPECT_TRUE(std::isnan(out[1].fit));
}

// The terms at the true pose of one view (ScoreFit, no search) against a pose turned by 30
// degrees: both far higher off the pose. The reverse distance to the nearest scan sample has a
// floor on a noise-free view (the samples lie a few millimetres apart): at the true pose it
// is above the forward term.
TEST(Verify, AtTheTruePoseBothTermsAreLowAndTurnedTheyAreNot) {
  EmbreeDevice device;
  const Mesh m = LShape();
  const MeshStats stats = ComputeMeshStats(m);
  const AlignModel model = PrepareModel(device, m, stats, {}, {});
  const EmbreeScene scene(m);
  const PinholeIntrinsics k;
  const Eigen::Isometry3d cam = LookAt(
      stats.sphere_center + 0.7 * Eigen::Vector3d(0.2, -1, 0.4).normalized(), stats.sphere_center);
  SensorNoise clean;
  clean.enabled = false;
  const std::vector<DepthFrame> frames = {{RenderSensorView(scene, k, cam, clean, 1), k, cam}};
  const VerifySource scan = MakeVerifySource(SourceOf(frames));
  const VerifyOptions o;
  const Eigen::Isometry3d truth = Eigen::Isometry3d::Identity();
  const FitCheck at = ScoreFit(scan, model, truth, 1.0, o);
  // Measured: forward 0.192, reverse 0.329.
  EXPECT_LT(at.forward, 0.25);
  EXPECT_GT(at.reverse, 0.25);
  EXPECT_LT(at.reverse, 0.4);
  EXPECT_NEAR(at.fit, (at.forward + at.reverse) / 2, 1e-12);
  Eigen::Isometry3d turned = Eigen::Isometry3d::Identity();
  turned.linear() = Eigen::AngleAxisd(0.52, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  turned.translation() = stats.sphere_center - turned.linear() * stats.sphere_center;
  const FitCheck off = ScoreFit(scan, model, turned, 1.0, o);
  EXPECT_GT(off.forward, 3 * at.forward);
  EXPECT_GT(off.reverse, 1.5 * at.reverse);
  // The scan -> model term alone without the reverse.
  VerifyOptions forward_only;
  forward_only.visibility_pixels = 0;
  const FitCheck alone = ScoreFit(scan, model, truth, 1.0, forward_only);
  EXPECT_DOUBLE_EQ(alone.fit, at.forward);
  EXPECT_TRUE(std::isnan(alone.reverse));
}

// One view of the L shape against the same shape with a block floating in front of its top
// face, where the camera saw empty space: every scan point lies on both surfaces, so the scan
// -> model cost cannot tell them apart; the reverse fit (the block's pixels far from every
// scan point) re-ranks the true shape above the bag's first, 0.01 ahead of it.
TEST(Verify, OneViewReRanksItsShapeAboveOneWithSurfaceWhereTheCameraSawNone) {
  EmbreeDevice device;
  const Mesh m = LShape();
  Mesh floating = LShape();
  Mesh block = MakeBox({0.05, 0.03, 0.02});
  block.Transform(Eigen::Affine3d(Eigen::Translation3d(-0.03, -0.01, 0.07)));
  floating.Append(block);
  const AlignModel right = PrepareModel(device, m, ComputeMeshStats(m), {}, {});
  const AlignModel wrong = PrepareModel(device, floating, ComputeMeshStats(floating), {}, {});
  const EmbreeScene scene(m);
  const MeshStats stats = ComputeMeshStats(m);
  const PinholeIntrinsics k;
  const Eigen::Isometry3d cam = LookAt(
      stats.sphere_center + 0.7 * Eigen::Vector3d(0.2, -1, 0.4).normalized(), stats.sphere_center);
  SensorNoise noise;
  noise.enabled = true;
  noise.seed = 5;
  const std::vector<DepthFrame> frames = {{RenderSensorView(scene, k, cam, noise, 1), k, cam}};
  const VerifySource scan = MakeVerifySource(SourceOf(frames));
  const std::vector<CapMatch> matches = {{.model = 1, .distance = 0.30},
                                         {.model = 0, .distance = 0.31}};
  const std::vector<const AlignModel*> models = {&wrong, &right};
  // At the true pose: the same scan -> model cost, the block's pixels cost the reverse.
  const VerifyOptions o;
  const Eigen::Isometry3d truth = Eigen::Isometry3d::Identity();
  const FitCheck r = ScoreFit(scan, right, truth, 1.0, o);
  const FitCheck w = ScoreFit(scan, wrong, truth, 1.0, o);
  EXPECT_NEAR(w.forward, r.forward, 0.05);
  // Measured: forward 0.303 / 0.299, reverse 0.487 / 0.449.
  EXPECT_GT(w.reverse, r.reverse + 0.02);
  const auto out = Rerank(scan, matches, models, o);
  ASSERT_EQ(out.size(), 2u);
  EXPECT_EQ(out[0].match.model, 0);
}

TEST(Verify, BadOptionsAndInputsAreRefusedNamingTheField) {
  auto message = [](auto&& call) {
    try {
      call();
    } catch (const Error& e) {
      EXPECT_EQ(e.kind(), ErrorKind::kInvalidInput);
      return std::string(e.what());
    }
    return std::string("no error");
  };
  VerifyOptions o;
  o.top_k = 0;
  EXPECT_NE(message([&] { o.Validate(); }).find("top_k"), std::string::npos);
  o = {};
  o.bag_weight = -1;
  EXPECT_NE(message([&] { o.Validate(); }).find("bag_weight"), std::string::npos);
  o = {};
  o.symmetry_turns = 5;
  EXPECT_NE(message([&] { o.Validate(); }).find("symmetry_turns"), std::string::npos);
  o = {};
  o.fit_points = 3;
  EXPECT_NE(message([&] { o.Validate(); }).find("fit_points"), std::string::npos);
  o = {};
  o.visibility_pixels = -1;
  EXPECT_NE(message([&] { o.Validate(); }).find("visibility_pixels"), std::string::npos);
  o = {};
  o.reverse_weight = -0.5;
  EXPECT_NE(message([&] { o.Validate(); }).find("reverse_weight"), std::string::npos);
  o = {};
  o.forward_weight = 0;
  EXPECT_NE(message([&] { o.Validate(); }).find("forward_weight"), std::string::npos);

  EXPECT_NE(message([&] { MakeVerifySource(AlignSource{}); }).find("at least 10"),
            std::string::npos);
  const Fixture f;
  const std::vector<CapMatch> matches = {{.model = 7, .distance = 0.3},
                                         {.model = 4, .distance = 0.5}};
  const std::vector<const AlignModel*> with_null = {&f.wrong, nullptr};
  EXPECT_NE(message([&] { Rerank(f.scan, matches, with_null, {}); }).find("model 4"),
            std::string::npos);
  const std::vector<const AlignModel*> too_few = {&f.wrong};
  EXPECT_NE(message([&] { Rerank(f.scan, matches, too_few, {}); }).find("1 models for the top 2"),
            std::string::npos);
}

// A verified entry of a ranking (finite fit) or one beyond the top K (NaN fit).
VerifiedMatch Entry(int model, double score, bool verified = true) {
  VerifiedMatch v;
  v.match = {.model = model, .distance = 0.5};
  v.score = score;
  if (verified) v.fit = score - 0.5;
  return v;
}

TEST(FitPriors, AHubLosesItsFirstPlaceAndOwnScansAreLeftOut) {
  // Model 5 fits every scan fairly well (0.30); model 6 fits only its own kind (0.70 on the
  // others). Scans of models 0, 1 and 2 give the priors; model 6's own scan (0.20 on it) too.
  FitPriors priors;
  for (int scan = 0; scan < 3; ++scan)
    priors.Add(scan,
               std::vector<VerifiedMatch>{Entry(5, 0.30), Entry(6, 0.70), Entry(9, 0.9, false)});
  priors.Add(6, std::vector<VerifiedMatch>{Entry(5, 0.30)});
  priors.Add(7, std::vector<VerifiedMatch>{Entry(6, 0.20), Entry(5, 0.30)});
  EXPECT_NEAR(priors.Mean(5), 0.30, 1e-12);
  EXPECT_NEAR(priors.Mean(6), (3 * 0.70 + 0.20) / 4, 1e-12);
  EXPECT_NEAR(priors.Mean(6, 7), 0.70, 1e-12);     // model 7's scan left out
  EXPECT_TRUE(std::isnan(priors.Mean(9)));         // never verified: no prior
  EXPECT_TRUE(std::isnan(priors.Mean(6, -1, 5)));  // 4 scores, 5 asked
  // A scan of model 7: the hub first by 0.05; corrected by the priors without model 7's own
  // scan, model 6 wins (0.40 - 0.70 against 0.35 - 0.30); the unverified entry stays last.
  std::vector<VerifiedMatch> ranking = {Entry(5, 0.35), Entry(6, 0.40), Entry(8, 0.6, false)};
  std::vector<VerifiedMatch> unchanged = ranking;
  HubCorrect(unchanged, priors, 7, 0.0);
  EXPECT_EQ(unchanged[0].match.model, 5);
  HubCorrect(ranking, priors, 7, 1.0);
  EXPECT_EQ(ranking[0].match.model, 6);
  EXPECT_NEAR(ranking[0].score, 0.40 - 0.70, 1e-12);
  EXPECT_EQ(ranking[1].match.model, 5);
  EXPECT_EQ(ranking[2].match.model, 8);
  EXPECT_NEAR(ranking[2].score, 0.6, 1e-12);
  // The z-scored form: model 1 fits other scans at 0.2 / 0.3 / 0.4, model 2 at 0.5 / 0.6 / 0.7;
  // a scan that model 1 fits worse than usual (0.45) and model 2 better (0.50) goes to model 2.
  FitPriors spread;
  for (int scan = 0; scan < 3; ++scan)
    spread.Add(scan,
               std::vector<VerifiedMatch>{Entry(1, 0.2 + 0.1 * scan), Entry(2, 0.5 + 0.1 * scan)});
  const double sd = std::sqrt(2.0 / 3) * 0.1;
  EXPECT_NEAR(spread.StdDev(1), sd, 1e-12);
  EXPECT_NEAR(spread.StdDev(1, 2, 2), 0.05, 1e-12);  // 0.2 and 0.3 remain
  EXPECT_TRUE(std::isnan(spread.StdDev(1, 2)));      // 2 scores, 3 asked
  std::vector<VerifiedMatch> z = {Entry(1, 0.45), Entry(2, 0.50)};
  HubCorrect(z, spread, -1, 0.1, HubForm::kZScore);
  EXPECT_EQ(z[0].match.model, 2);
  EXPECT_NEAR(z[0].score, 0.50 + 0.1 * (0.50 - 0.6) / sd, 1e-12);
  EXPECT_NEAR(z[1].score, 0.45 + 0.1 * (0.45 - 0.3) / sd, 1e-12);
  // No spread (model 5 fit every scan at 0.30): the z-score is undefined, the score kept.
  std::vector<VerifiedMatch> flat = {Entry(5, 0.35)};
  HubCorrect(flat, priors, -1, 0.1, HubForm::kZScore);
  EXPECT_NEAR(flat[0].score, 0.35, 1e-12);
  std::vector<VerifiedMatch> one = {Entry(5, 0.35)};
  EXPECT_THROW(HubCorrect(one, priors, -1, -1.0), Error);
  EXPECT_THROW(HubCorrect(one, priors, -1, std::nan("")), Error);
}

TEST(FitPriors, StoredSumsAnswerAsTheScoresTheySum) {
  // A release stores per (scan model, model) the sums of the scores; added back they answer as
  // the scores themselves, the leave-out included.
  FitPriors scores, sums;
  const std::vector<std::pair<int, std::vector<double>>> scans = {
      {0, {0.3, 0.5}}, {1, {0.4}}, {2, {0.9, 0.2, 0.6}}};
  for (const auto& [scan, values] : scans) {
    FitPriors::Sums s;
    for (double v : values) {
      scores.Add(scan, std::vector<VerifiedMatch>{Entry(4, v)});
      s.sum += v, s.sum2 += v * v, ++s.count;
    }
    sums.AddSums(scan, 4, s);
  }
  EXPECT_FALSE(sums.empty());
  EXPECT_TRUE(FitPriors().empty());
  for (int leave_out : {-1, 0, 1, 2}) {
    EXPECT_NEAR(sums.Mean(4, leave_out), scores.Mean(4, leave_out), 1e-12) << leave_out;
    EXPECT_NEAR(sums.StdDev(4, leave_out), scores.StdDev(4, leave_out), 1e-12) << leave_out;
  }
  EXPECT_NEAR(sums.Mean(4, 2), (0.3 + 0.5 + 0.4) / 3, 1e-12);
  EXPECT_THROW(sums.AddSums(0, 4, {.sum = 1, .sum2 = 1, .count = 0}), Error);
  EXPECT_THROW(sums.AddSums(0, 4, {.sum = std::nan(""), .sum2 = 1, .count = 1}), Error);
}

}  // namespace
}  // namespace capgrasp::align

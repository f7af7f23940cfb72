// The one read side of a release: the parameters the builder writes are the parameters every
// reader gets back (GraspDatabase, the query options, the evaluation and render tools), and a
// missing or unknown parameter key is an error naming it.
#include <gtest/gtest.h>

#include <fstream>
#include <functional>
#include <nlohmann/json.hpp>

#include "capgrasp/release/builder.h"
#include "capgrasp/store/grasp_database.h"
#include "capgrasp/store/release_parameters.h"
#include "capgrasp/util/error.h"
#include "test_support.h"

namespace capgrasp {
namespace {

std::string Binary(const char* rel) { return (testing::BinaryDir() / rel).string(); }

std::string ErrorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::kInvalidInput) << e.what();
    return e.what();
  }
  ADD_FAILURE() << "no error";
  return "";
}

// The builder's parameters of default options, as every complete release records them:
// a reader must keep parsing these and the builder must keep writing them byte for byte (a
// resumed build compares the text).
TEST(ReleaseParameters, DefaultBuildWritesTheRecordedText) {
  release::BuildOptions options;
  const std::string text = release::ParametersJson(options);
  EXPECT_EQ(text,
            "{\"scales\":[0.75,1.0,1.25,1.5],\"view_resolution\":256,\"views\":60,\"toy_reference_r"
            "adius_m\":0.085,\"distance_factor\":3.0,\"directory_units\":\"unitless\",\"classes\":n"
            "ull,\"framing\":\"sphere\",\"view_rotation_seed\":null,\"canonical\":{\"size\":256,\"f"
            "ill\":0.45,\"depth_levels_per_pixel\":1.0,\"min_pixels\":30},\"sift\":{\"contrast_thre"
            "shold\":0.04,\"descriptor\":\"opencv_sift_uint8\",\"edge_threshold\":10.0,\"max_featur"
            "es\":0,\"octave_layers\":3,\"sampling\":\"detector\",\"sigma\":1.6},\"codebook\":{\"co"
            "nvergence_iterations\":100,\"damping\":0.9,\"dims\":128,\"knn\":500,\"knn_search\":\"e"
            "xact\",\"max_iterations\":1000,\"max_preference_runs\":10,\"max_training_featu"
            "res\":250000,\"method\":\"affinity_propag"
            "ation\",\"preference_subsample\":0.25,\"probe_window\":50,\"seed\":1,\"target_words\":"
            "1500,\"tolerance\":0.02,\"training\":\"obb_faces\",\"warm_start\":true},\"grasps\":{\""
            "hand\":\"barrett\",\"mu\":0.5,\"grasps_per_instance\":15,\"seed\":1,\"trials\":800},\""
            "neighbours\":{\"count\":20,\"omega_sr\":12.566370614359172,\"distance\":\"paper\",\"al"
            "ignment\":\"whole model, view 0, aligner defaults\"},\"crosstests\":{\"neighbours\":10"
            ",\"transfer\":\"approach-to-contact\",\"backoff_m\":0.03,\"max_travel_m\":0.08,\"appro"
            "ach_gap_m\":0.00015}}");
  const store::ReleaseParameters p = store::ReleaseParameters::FromJson(text);
  EXPECT_EQ(p.ToJson(), text);
}

TEST(ReleaseParameters, NonDefaultOptionsRoundTrip) {
  store::ReleaseParameters p;
  p.scales = {1.0, 2.0};
  p.view_resolution = 64;
  p.distance_factor = 2.5;
  p.directory_units = LengthUnit::kMillimetre;
  p.classes = store::ClassesFile{"/x/y.cla", std::string(64, 'a')};
  p.neighbours = {.count = 5, .omega_sr = 3.0, .distance = "idf", .alignment = "whole model"};
  p.crosstests.neighbours = 3;
  p.crosstests.backoff_m = 0.02;
  p.framing = Framing::kSilhouette;
  p.view_rotation_seed = 7;
  p.canonical = {.size = 64, .fill = 0.4, .depth_levels_per_pixel = 2.0, .min_pixels = 12};
  p.sift.sampling = SiftSampling::kDense;
  p.sift.dense_step_px = 5;
  p.sift.dense_size_px = 11.0;
  p.codebook.method = CodebookMethod::kKMeans;
  p.codebook.target_words = 33;
  p.codebook.max_iterations = 77;
  p.grasps = {.hand = "parallel_jaw", .mu = 0.3, .grasps_per_instance = 4, .seed = 9, .trials = 50};
  const store::ReleaseParameters q = store::ReleaseParameters::FromJson(p.ToJson());
  EXPECT_EQ(q, p);
  EXPECT_EQ(q.sift.sampling, SiftSampling::kDense);
  EXPECT_EQ(q.sift.dense_step_px, 5);
  EXPECT_EQ(q.codebook.method, CodebookMethod::kKMeans);
  EXPECT_EQ(q.codebook.max_iterations, 77);
  EXPECT_EQ(q.grasps.hand, "parallel_jaw");
  const QueryCapOptions o = q.QueryOptions();
  EXPECT_EQ(o.framing, Framing::kSilhouette);
  EXPECT_EQ(o.canonical.size, 64);
  EXPECT_DOUBLE_EQ(o.canonical.fill, 0.4);
  EXPECT_DOUBLE_EQ(o.sphere_distance_factor, 2.5);
  EXPECT_EQ(o.sift.sampling, SiftSampling::kDense);
  EXPECT_DOUBLE_EQ(o.sift.dense_size_px, 11.0);
}

TEST(ReleaseParameters, MissingUnknownAndMistypedKeysAreNamed) {
  nlohmann::json j = nlohmann::json::parse(store::ReleaseParameters{}.ToJson());
  auto without = j;
  without["sift"].erase("contrast_threshold");
  EXPECT_NE(ErrorOf([&] {
              store::ReleaseParameters::FromJson(without.dump());
            }).find("release parameters.sift.contrast_threshold: missing"),
            std::string::npos);
  // The key an old reader looked for and the builder never wrote.
  auto unknown = j;
  unknown["model_view_distance_factor"] = 3.0;
  EXPECT_NE(ErrorOf([&] {
              store::ReleaseParameters::FromJson(unknown.dump());
            }).find("release parameters.model_view_distance_factor: unknown key"),
            std::string::npos);
  auto mistyped = j;
  mistyped["canonical"]["size"] = 64.5;
  EXPECT_NE(ErrorOf([&] {
              store::ReleaseParameters::FromJson(mistyped.dump());
            }).find("release parameters.canonical.size: expected an integer"),
            std::string::npos);
  auto bad = j;
  bad["codebook"]["damping"] = 1.5;  // parsed, then validated
  EXPECT_NE(ErrorOf([&] { store::ReleaseParameters::FromJson(bad.dump()); }).find("damping"),
            std::string::npos);
  EXPECT_NE(
      ErrorOf([&] { store::ReleaseParameters::FromJson("[1, 2]"); }).find("not a JSON object"),
      std::string::npos);
}

// A release built with non-default options: the database, its query options, and the tools
// reading through it all get them back.
TEST(GraspDatabase, ReleaseWithNonDefaultOptionsIsReadBackByEveryReader) {
  const auto dir = testing::ScratchDir("in");
  testing::WriteOff(MakeBox({0.1, 0.05, 0.02}), dir / "box.off");
  testing::WriteOff(MakeCylinder(0.03, 0.1, 24), dir / "cylinder.off");
  Mesh l = MakeBox({0.1, 0.02, 0.02});
  Mesh arm = MakeBox({0.02, 0.08, 0.02});
  arm.Transform(Eigen::Affine3d(Eigen::Translation3d(0.04, 0.03, 0)));
  l.Append(arm);
  testing::WriteOff(l, dir / "ell.off");
  const auto db_path = testing::ScratchDir("out") / "r.db";
  std::string out;
  ASSERT_EQ(testing::RunCommand(Binary("builder/capgrasp-build") + " --input " + dir.string() +
                                    " --out " + db_path.string() +
                                    " --units m --view-size 96 --framing silhouette"
                                    " --sift-contrast 0.03 --scales 1,2 --codebook-method kmeans"
                                    " --codebook-words 16 --hand parallel_jaw"
                                    " --grasps-per-instance 2 --grasp-trials 40 --mu 0.7"
                                    " --grasp-seed 5 --jobs 2 --quiet",
                                &out),
            0)
      << out;
  const store::GraspDatabase db = store::GraspDatabase::Load(db_path);
  const store::ReleaseParameters& p = db.parameters();
  EXPECT_EQ(p.view_resolution, 96);
  EXPECT_EQ(p.framing, Framing::kSilhouette);
  EXPECT_DOUBLE_EQ(p.sift.contrast_threshold, 0.03);
  EXPECT_EQ(p.scales, (std::vector<double>{1.0, 2.0}));
  EXPECT_EQ(p.codebook.method, CodebookMethod::kKMeans);
  EXPECT_EQ(p.codebook.target_words, 16);
  EXPECT_EQ(
      p.grasps,
      (store::GraspParameters{
          .hand = "parallel_jaw", .mu = 0.7, .grasps_per_instance = 2, .seed = 5, .trials = 40}));
  const QueryCapOptions& q = db.query_options();
  EXPECT_EQ(q.framing, Framing::kSilhouette);
  EXPECT_EQ(q.canonical.size, 96);
  EXPECT_DOUBLE_EQ(q.sift.contrast_threshold, 0.03);
  EXPECT_DOUBLE_EQ(q.sphere_distance_factor, p.distance_factor);

  // Everything else is loaded once, by id.
  ASSERT_EQ(db.models().size(), 3u);
  EXPECT_EQ(db.quantiser().size(), 16);
  for (const auto& m : db.models()) {
    EXPECT_EQ(db.instances(m.model_id).size(), 2u);
    EXPECT_EQ(db.views(m.model_id).size(), 60u);
    EXPECT_TRUE(db.views(m.model_id).front().image_png.empty());  // not asked for
    EXPECT_EQ(db.bags(m.model_id).size(), 60u);
    EXPECT_GT(db.mesh(m.model_id).triangles.size(), 0u);
    for (const auto& inst : db.instances(m.model_id))
      EXPECT_LE(db.grasps(inst.instance_id).size(), 2u);
    EXPECT_EQ(db.FindModel(m.name), &m);
    EXPECT_EQ(db.FindModel(std::to_string(m.model_id)), &m);
  }
  EXPECT_EQ(db.FindModel("no such model"), nullptr);
  EXPECT_NE(ErrorOf([&] { db.model(999); }).find("no model with id 999"), std::string::npos);

  // The alignment evaluation reads its query options through the database (it once read a key
  // the builder never wrote): it records them in its output.
  const auto json = testing::ScratchDir("eval") / "align.json";
  ASSERT_EQ(testing::RunCommand(Binary("eval/capgrasp-eval") + " alignment --db " +
                                    db_path.string() + " --json " + json.string() +
                                    " --scans 1 --omega pi --models 1 --methods ours --jobs 2"
                                    " --quiet",
                                &out),
            0)
      << out;
  std::ifstream in(json);
  const nlohmann::json result = nlohmann::json::parse(in);
  ASSERT_TRUE(result.contains("query_options")) << result.dump().substr(0, 400);
  EXPECT_EQ(result["query_options"]["framing"], "silhouette");
  EXPECT_EQ(result["query_options"]["canonical"]["size"], 96);
  EXPECT_EQ(result["query_options"]["sift"]["contrast_threshold"], 0.03);
}

}  // namespace
}  // namespace capgrasp

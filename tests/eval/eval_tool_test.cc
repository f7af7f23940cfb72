// End-to-end checks of capgrasp-eval retrieval (skipped when it has not been built): argument
// errors, a release without bags, the baselines and CapSet modes on a tiny release made here.
#include <gtest/gtest.h>

#include <cstdlib>
#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <sstream>
#include <string>

#include "capgrasp/eval/psb_matrix.h"
#include "capgrasp/eval/retrieval_measures.h"
#include "capgrasp/features/bag.h"
#include "capgrasp/features/codebook.h"
#include "capgrasp/geometry/mesh.h"
#include "capgrasp/geometry/stats.h"
#include "capgrasp/store/features_store.h"
#include "capgrasp/store/fit_priors_store.h"
#include "capgrasp/store/release_parameters.h"
#include "capgrasp/store/release_store.h"
#include "capgrasp/views/viewpoints.h"
#include "test_support.h"

namespace capgrasp {
namespace {

namespace fs = std::filesystem;

fs::path Tool() { return testing::BinaryDir() / "eval" / "capgrasp-eval"; }

int RunTool(const std::string& args,
            const fs::path& dir,
            std::string* err = nullptr,
            std::string* out = nullptr) {
  const std::string command = Tool().string() + " " + args + " > " + (dir / "stdout.txt").string() +
                              " 2> " + (dir / "stderr.txt").string();
  const int status = std::system(command.c_str());
  auto slurp = [](const fs::path& p) {
    std::ifstream f(p);
    std::stringstream s;
    s << f.rdbuf();
    return s.str();
  };
  if (err) *err = slurp(dir / "stderr.txt");
  if (out) *out = slurp(dir / "stdout.txt");
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

// Three classes of three models (boxes, spheres, cylinders of slightly different sizes), ids
// 1..9 named m1..m9 in the release (the CAPOD naming), and the .cla naming them by number.
// With `bags`, each model gets 60 view bags that share class-specific codewords.
void MakeRelease(const fs::path& dir, bool bags) {
  auto release = store::ReleaseStore::OpenForWriting(dir / "r.db");
  store::ReleaseParameters parameters;  // what capgrasp-eval reads back (GraspDatabase)
  parameters.framing = Framing::kSilhouette;
  release.InitRelease(parameters.ToJson(), "[]");
  if (bags) {  // a codebook of 128 arbitrary words (scan mode quantises with it)
    Codebook codebook;
    codebook.method = CodebookMethod::kKMeans;
    codebook.parameters_json = "{}";
    codebook.words = FloatRows(128, kSiftDims);
    for (std::size_t i = 0; i < codebook.words.data.size(); ++i)
      codebook.words.data[i] = static_cast<float>((i * 2654435761u) % 97);
    store::SaveCodebook(release.db(), codebook);
  }
  std::ofstream cla(dir / "c.cla");
  cla << "PSB 1\n3 9\n\n";
  const char* classes[3] = {"box", "sphere", "cylinder"};
  for (int c = 0; c < 3; ++c) {
    cla << classes[c] << " 0 3\n";
    for (int k = 0; k < 3; ++k) {
      const double s = 0.1 * (1 + 0.15 * k);
      const Mesh mesh = c == 0   ? MakeBox({s, 0.6 * s, 0.3 * s})
                        : c == 1 ? MakeSphere(s / 2, 32, 16)
                                 : MakeCylinder(s / 4, s);
      store::ModelRecord model;
      const int id = 3 * c + k + 1;
      model.name = std::string("m").append(std::to_string(id));
      model.class_name = classes[c];
      model.source_path = (fs::path("/x") / model.name).replace_extension(".obj").string();
      model.stats = ComputeMeshStats(mesh);
      const auto model_id = release.InsertModel(model, mesh, {1.0}, 0.0);
      cla << id << "\n";
      if (!bags) continue;
      std::vector<store::ViewRecord> views;
      std::vector<store::ViewBag> vb;
      for (int v = 0; v < kNumViews; ++v) {
        store::ViewRecord r;
        r.model_id = model_id;
        r.view_index = v;
        r.direction = ViewDirections()[v];
        r.width = r.height = 8;
        r.camera_distance_m = 1;
        r.fov_rad = 0.5;
        r.pixels = 1;
        r.image_png = {0};
        views.push_back(r);
        Bag bag(128);
        for (int w = 0; w < 6; ++w) bag.Set(20 * c + w);  // the class's words
        bag.Set(60 + (id * 7 + v) % 60);                  // a per-model, per-view word
        vb.push_back({v, bag});
      }
      release.EnsureViewpoints(
          std::vector<Eigen::Vector3d>(ViewDirections().begin(), ViewDirections().end()));
      release.InsertViews(model_id, views, 0.0);
      store::InsertViewBags(release.db(), model_id, vb, 0.0);
    }
    cla << "\n";
  }
}

class EvalTool : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!fs::exists(Tool())) GTEST_SKIP() << "capgrasp-eval not built at " << Tool();
  }
};

TEST_F(EvalTool, HelpAndArgumentErrors) {
  const auto dir = testing::ScratchDir("eval_args");
  std::string err, out;
  EXPECT_EQ(RunTool("--help", dir, nullptr, &out), 0);
  EXPECT_NE(out.find("--keep-own-model"), std::string::npos);
  EXPECT_EQ(RunTool("", dir, &err), 2);
  EXPECT_EQ(RunTool("frobnicate", dir, &err), 2);
  EXPECT_NE(err.find("unknown command"), std::string::npos);
  const std::string base = "retrieval --db " + (dir / "none.db").string() + " --classes " +
                           (dir / "c.cla").string() + " --json " + (dir / "o.json").string() +
                           " --plot " + (dir / "o.png").string();
  EXPECT_EQ(RunTool(base, dir, &err), 2);  // no --mode
  EXPECT_NE(err.find("--mode is required"), std::string::npos);
  EXPECT_EQ(RunTool(base + " --mode sideways", dir, &err), 2);
  EXPECT_NE(err.find("--mode"), std::string::npos);
  EXPECT_EQ(RunTool(base + " --mode capset --omega pi/2", dir, &err), 2);
  EXPECT_EQ(RunTool(base + " --mode capset --baselines sh", dir, &err), 2);
  EXPECT_NE(err.find("unknown baseline"), std::string::npos);
  EXPECT_EQ(RunTool(base + " --mode capset --jobs -3", dir, &err), 2);
  EXPECT_EQ(RunTool(base + " --mode capset --bogus", dir, &err), 2);
  EXPECT_EQ(RunTool(base + " --mode capset --variants frob", dir, &err), 2);
  EXPECT_NE(err.find("unknown token 'frob'"), std::string::npos);
  EXPECT_EQ(RunTool(base + " --mode capset --variants minf2", dir, &err), 2);
  EXPECT_EQ(RunTool(base + " --mode scan --variants vbag1", dir, &err), 2);
  EXPECT_NE(err.find("need verifyK"), std::string::npos) << err;
  EXPECT_EQ(RunTool(base + " --mode scan --variants vhub1", dir, &err), 2);
  EXPECT_NE(err.find("need verifyK"), std::string::npos) << err;
  EXPECT_EQ(RunTool(base + " --mode scan --variants verify20+vhub-1", dir, &err), 2);
  EXPECT_NE(err.find("vhub-1: L in [0, 10]"), std::string::npos) << err;
  EXPECT_EQ(RunTool(base + " --mode scan --variants verify20+vhubz11", dir, &err), 2);
  EXPECT_NE(err.find("vhubz11: L in [0, 10]"), std::string::npos) << err;
  EXPECT_EQ(RunTool(base + " --mode scan --variants verify0", dir, &err), 2);
  EXPECT_EQ(RunTool(base + " --mode scan --scan-pose tilted", dir, &err), 2);
  EXPECT_NE(err.find("--scan-pose"), std::string::npos) << err;
  EXPECT_EQ(RunTool(base + " --mode capset", dir, &err), 2);  // missing release
  EXPECT_NE(err.find("no such release file"), std::string::npos);
}

TEST_F(EvalTool, ReleaseWithoutBagsSaysWhatToRun) {
  const auto dir = testing::ScratchDir("eval_nobags");
  MakeRelease(dir, false);
  std::string err;
  const std::string cmd = "retrieval --db " + (dir / "r.db").string() + " --classes " +
                          (dir / "c.cla").string() + " --mode capset --quiet --json " +
                          (dir / "o.json").string() + " --plot " + (dir / "o.png").string();
  EXPECT_EQ(RunTool(cmd, dir, &err), 2);
  EXPECT_NE(err.find("capgrasp-build --stages features,codebook,bags"), std::string::npos) << err;
}

TEST_F(EvalTool, BaselinesOnTinyRelease) {
  const auto dir = testing::ScratchDir("eval_baselines");
  MakeRelease(dir, false);
  std::string err, out;
  const std::string cmd = "retrieval --db " + (dir / "r.db").string() + " --classes " +
                          (dir / "c.cla").string() + " --mode baselines --quiet --jobs 2 --json " +
                          (dir / "o.json").string() + " --plot " + (dir / "o.png").string();
  ASSERT_EQ(RunTool(cmd, dir, &err, &out), 0) << err;
  std::ifstream f(dir / "o.json");
  const nlohmann::json j = nlohmann::json::parse(f);
  ASSERT_EQ(j["records"].size(), 2u);
  for (const auto& r : j["records"]) {
    EXPECT_EQ(r["omega"], "4pi");
    EXPECT_EQ(r["precision_at_recall"].size(), 20u);
    EXPECT_EQ(r["queries"], 9);
    EXPECT_GE(r["nn"].get<double>(), 0.0);
  }
  // Boxes, spheres and cylinders are told apart by D2.
  EXPECT_EQ(j["records"][1]["method"], "d2");
  EXPECT_GT(j["records"][1]["nn"].get<double>(), 0.6);
  const cv::Mat png = cv::imread((dir / "o.png").string());
  EXPECT_EQ(png.cols, 960);
  EXPECT_EQ(png.rows, 720);
}

TEST_F(EvalTool, CapSetModeOnSyntheticBags) {
  const auto dir = testing::ScratchDir("eval_capset");
  MakeRelease(dir, true);
  std::string err, out;
  const std::string cmd = "retrieval --db " + (dir / "r.db").string() + " --classes " +
                          (dir / "c.cla").string() +
                          " --mode capset --baselines none --quiet --json " +
                          (dir / "o.json").string() + " --plot " + (dir / "o.png").string();
  ASSERT_EQ(RunTool(cmd, dir, &err, &out), 0) << err;
  std::ifstream f(dir / "o.json");
  const nlohmann::json j = nlohmann::json::parse(f);
  ASSERT_EQ(j["records"].size(), 5u);
  const char* omegas[5] = {"0", "pi/3", "pi", "2pi", "4pi"};
  for (int i = 0; i < 5; ++i) {
    const auto& r = j["records"][i];
    EXPECT_EQ(r["method"], "capset");
    EXPECT_EQ(r["mode"], "capset");
    EXPECT_EQ(r["omega"], omegas[i]);
    EXPECT_EQ(r["own_model"], "left_out");
    // Class words dominate every bag: retrieval is perfect.
    EXPECT_DOUBLE_EQ(r["nn"].get<double>(), 1.0);
    EXPECT_DOUBLE_EQ(r["first_tier"].get<double>(), 1.0);
    EXPECT_DOUBLE_EQ(r["dcg"].get<double>(), 1.0);
  }
  EXPECT_NE(out.find("capset"), std::string::npos);
}

TEST_F(EvalTool, VariantsAreMeasuredBesideThePaper) {
  // Every view has its class's 6 words and one word of its own: a cap keeping only words seen
  // in >= 2 of its views (minv2) holds just the class words, so it retrieves perfectly at
  // every Omega.
  const auto dir = testing::ScratchDir("eval_variants");
  MakeRelease(dir, true);
  std::string err, out;
  const std::string cmd = "retrieval --db " + (dir / "r.db").string() + " --classes " +
                          (dir / "c.cla").string() +
                          " --mode capset --omega pi,4pi --baselines none --quiet"
                          " --variants minv2,paper,idf --json " +
                          (dir / "o.json").string() + " --plot " + (dir / "o.png").string();
  ASSERT_EQ(RunTool(cmd, dir, &err, &out), 0) << err;
  std::ifstream f(dir / "o.json");
  const nlohmann::json j = nlohmann::json::parse(f);
  ASSERT_EQ(j["records"].size(), 6u);  // paper once, first
  // idf: the class words are shared by a third of the caps, each view's own word by few, so
  // class-mates still rank first under the weighted distance.
  const char* variants[3] = {"paper", "minv2", "idf"};
  for (int i = 0; i < 6; ++i) {
    const auto& r = j["records"][i];
    EXPECT_EQ(r["variant"], variants[i / 2]);
    EXPECT_EQ(r["omega"], i % 2 ? "4pi" : "pi");
    EXPECT_DOUBLE_EQ(r["nn"].get<double>(), 1.0);
    EXPECT_DOUBLE_EQ(r["first_tier"].get<double>(), 1.0);
  }
  // The minv2 4pi cap: the 6 class words only; the paper's: 6 + all 60 per-view words.
  EXPECT_NE(j["records"][3]["note"].get<std::string>().find("6.0 words per database cap"),
            std::string::npos);
  EXPECT_NE(j["records"][1]["note"].get<std::string>().find("66.0 words per database cap"),
            std::string::npos);
  EXPECT_NE(j["records"][5]["note"].get<std::string>().find("distance: idf-weighted Jaccard"),
            std::string::npos);
}

TEST_F(EvalTool, ScanModeRunsEndToEnd) {
  // Real sensor renders, SIFT and quantisation against arbitrary words: checks the plumbing
  // (records, query counts, own model left out), not the figures.
  const auto dir = testing::ScratchDir("eval_scan");
  MakeRelease(dir, true);
  std::string err, out;
  const std::string cmd = "retrieval --db " + (dir / "r.db").string() + " --classes " +
                          (dir / "c.cla").string() +
                          " --mode scan --omega 0,pi --scan-centres 1 --baselines none --quiet"
                          " --variants idf,minv2 --jobs 2 --json " +
                          (dir / "o.json").string() + " --plot " + (dir / "o.png").string();
  ASSERT_EQ(RunTool(cmd, dir, &err, &out), 0) << err;
  std::ifstream f(dir / "o.json");
  const nlohmann::json j = nlohmann::json::parse(f);
  ASSERT_EQ(j["records"].size(), 6u);  // per Omega: paper, then the variants
  EXPECT_EQ(j["records"][0]["mode"], "scan");
  EXPECT_EQ(j["records"][3]["omega"], "pi");
  EXPECT_EQ(j["records"][0]["queries"], 9);
  EXPECT_EQ(j["records"][0]["precision_at_recall"].size(), 20u);
  EXPECT_EQ(j["records"][0]["query"], "scan sensor ring noise structured-light");  // the default
  // The variant's search really used its own distance: the same queries get other distances
  // to their own models, and the note names it.
  auto own_distance = [](const nlohmann::json& r) {
    const std::string note = r["note"].get<std::string>();
    const std::string key = "distance to the own model's CapSet ";
    const auto at = note.find(key);
    return at == std::string::npos ? std::string() : note.substr(at + key.size(), 5);
  };
  for (int omega = 0; omega < 2; ++omega) {
    const auto& paper = j["records"][3 * omega];
    const auto& variant = j["records"][3 * omega + 1];
    EXPECT_EQ(j["records"][3 * omega + 2]["variant"], "minv2");
    EXPECT_EQ(j["records"][3 * omega + 2]["queries"], 9);
    EXPECT_EQ(paper["variant"], "paper");
    EXPECT_EQ(variant["variant"], "idf");
    EXPECT_FALSE(own_distance(paper).empty());
    EXPECT_NE(own_distance(paper), own_distance(variant)) << variant["note"];
    EXPECT_NE(variant["note"].get<std::string>().find("distance: idf-weighted Jaccard"),
              std::string::npos)
        << variant["note"];
  }
}

TEST_F(EvalTool, VerificationRanksByTheScansFitAndMatricesAreWritten) {
  // The codebook's words are arbitrary, so the bag distance knows little; the fit tells boxes,
  // spheres and cylinders apart (every other model verified, the bag given no weight), with
  // the objects in random poses. Each record's PSB matrix scores as the record does.
  const auto dir = testing::ScratchDir("eval_verify");
  MakeRelease(dir, true);
  std::string err, out;
  const std::string cmd = "retrieval --db " + (dir / "r.db").string() + " --classes " +
                          (dir / "c.cla").string() +
                          " --mode scan --omega pi --scan-centres 1 --scan-pose random"
                          " --baselines none --quiet --variants verify8+vbag0,verify8+vbag0+vhub1"
                          " --hub-priors scans --jobs 2"
                          " --distances " +
                          (dir / "d").string() + " --json " + (dir / "o.json").string() +
                          " --plot " + (dir / "o.png").string();
  ASSERT_EQ(RunTool(cmd, dir, &err, &out), 0) << err;
  std::ifstream f(dir / "o.json");
  const nlohmann::json j = nlohmann::json::parse(f);
  ASSERT_EQ(j["records"].size(), 3u);
  const auto& paper = j["records"][0];
  const auto& verified = j["records"][1];
  // The hub correction runs and says so (its effect on known scores: FitPriors.* tests).
  EXPECT_EQ(j["records"][2]["variant"], "verify8+vbag0+vhub1");
  EXPECT_NE(j["records"][2]["note"].get<std::string>().find(
                "hub correction 1.00 (priors from this run's scans)"),
            std::string::npos)
      << j["records"][2]["note"];
  EXPECT_EQ(verified["variant"], "verify8+vbag0");
  EXPECT_NE(verified["query"].get<std::string>().find("random pose"), std::string::npos);
  EXPECT_NE(verified["note"].get<std::string>().find("verified 9 queries: top 8"),
            std::string::npos)
      << verified["note"];
  RecordProperty("paper_nn", std::to_string(paper["nn"].get<double>()));
  RecordProperty("verified_nn", std::to_string(verified["nn"].get<double>()));
  EXPECT_GE(verified["nn"].get<double>(), 7.0 / 9 - 1e-9) << out;
  EXPECT_GE(verified["first_tier"].get<double>(), paper["first_tier"].get<double>()) << out;
  for (const auto& r : j["records"]) {
    ASSERT_EQ(r["distances"].size(), 1u);
    const std::string file = r["distances"][0];
    EXPECT_NE(file.find("d.scan.pi." + r["variant"].get<std::string>() + ".matrix"),
              std::string::npos);
    std::size_t n = 0;
    const std::vector<double> m = eval::ReadPsbMatrix(file, &n);
    ASSERT_EQ(n, 9u);
    std::vector<std::string> names;
    for (const char* c : {"box", "sphere", "cylinder"})
      for (int k = 0; k < 3; ++k) names.push_back(c);
    const eval::RetrievalResult scored = eval::EvaluateMatrix(eval::MakeLabels(names), m);
    EXPECT_NEAR(scored.micro.nn, r["nn"].get<double>(), 1e-9);
    EXPECT_NEAR(scored.micro.first_tier, r["first_tier"].get<double>(), 1e-9);
    EXPECT_NEAR(scored.micro.second_tier, r["second_tier"].get<double>(), 1e-9);
  }
}

TEST_F(EvalTool, TheHubCorrectionReadsTheReleasesFitPriorsByDefault) {
  // Stored priors make m1 (a box) a model every scan fits badly on average (mean score 5, from
  // m9's scans): corrected, it comes first for every query but its own and m9's, whose own
  // scans are left out. A release without priors is refused, saying what to run.
  const auto dir = testing::ScratchDir("eval_priors");
  MakeRelease(dir, true);
  std::string err, out;
  const std::string cmd = "retrieval --db " + (dir / "r.db").string() + " --classes " +
                          (dir / "c.cla").string() +
                          " --mode scan --omega pi --scan-centres 1 --scan-pose random"
                          " --baselines none --quiet --variants verify8+vbag0+vhub1 --jobs 2"
                          " --distances " +
                          (dir / "d").string() + " --json " + (dir / "o.json").string() +
                          " --plot " + (dir / "o.png").string();
  EXPECT_NE(RunTool(cmd, dir, &err, &out), 0);
  EXPECT_NE(err.find("stores no fit priors"), std::string::npos) << err;
  EXPECT_NE(err.find("--stages priors"), std::string::npos) << err;
  {
    auto release = store::ReleaseStore::OpenForWriting(dir / "r.db");
    std::vector<store::FitPriorRecord> rows;
    for (SolidAngle omega : kStandardSolidAngles) rows.push_back({9, omega, 1, 10, 50.0, 260.0});
    store::InsertFitPriors(release.db(), 9, rows, 0.0);
  }
  ASSERT_EQ(RunTool(cmd, dir, &err, &out), 0) << err;
  std::ifstream f(dir / "o.json");
  const nlohmann::json j = nlohmann::json::parse(f);
  ASSERT_EQ(j["records"].size(), 2u);
  const auto& hub = j["records"][1];
  EXPECT_NE(hub["note"].get<std::string>().find("hub correction 1.00 (the release's priors)"),
            std::string::npos)
      << hub["note"];
  std::size_t n = 0;
  const std::vector<double> m = eval::ReadPsbMatrix(hub["distances"][0].get<std::string>(), &n);
  ASSERT_EQ(n, 9u);
  auto nearest = [&](std::size_t row) {
    std::size_t best = row == 0 ? 1 : 0;
    for (std::size_t c = 0; c < n; ++c)
      if (c != row && m[row * n + c] < m[row * n + best]) best = c;
    return best;
  };
  for (std::size_t row = 1; row < 8; ++row) EXPECT_EQ(nearest(row), 0u) << "query m" << row + 1;
  EXPECT_NE(nearest(8), 0u) << "m9's own scans gave m1's prior: left out for m9's query";
}

TEST_F(EvalTool, ScanLadderDiagnosticsAreRecordedAsSuch) {
  // The steps between mode (a) and mode (b): one stored cap as the query (eq. 1), the
  // builder's camera at the model's own lattice, and the re-rendered scan variant beside the
  // paper's; each record says what its query was.
  const auto dir = testing::ScratchDir("eval_ladder");
  MakeRelease(dir, true);
  const std::string base = "retrieval --db " + (dir / "r.db").string() + " --classes " +
                           (dir / "c.cla").string() +
                           " --omega pi/3 --baselines none --quiet --jobs 2 --json " +
                           (dir / "o.json").string() + " --plot " + (dir / "o.png").string();
  std::string err, out;
  ASSERT_EQ(RunTool(base + " --mode capset --query single-cap --scan-centres 2", dir, &err, &out),
            0)
      << err;
  {
    std::ifstream f(dir / "o.json");
    const nlohmann::json j = nlohmann::json::parse(f);
    ASSERT_EQ(j["records"].size(), 1u);
    EXPECT_EQ(j["records"][0]["mode"], "capset");
    EXPECT_EQ(j["records"][0]["query"], "single-cap");
    EXPECT_EQ(j["records"][0]["queries"], 18);
    EXPECT_DOUBLE_EQ(j["records"][0]["nn"].get<double>(), 1.0);  // class words dominate
  }
  ASSERT_EQ(
      RunTool(base +
                  " --mode scan --scan-centres 1 --scan-camera database --scan-cameras lattice"
                  " --scan-noise off --variants idf,minv2 --scan-pictures " +
                  dir.string(),
              dir,
              &err,
              &out),
      0)
      << err;
  {
    std::ifstream f(dir / "o.json");
    const nlohmann::json j = nlohmann::json::parse(f);
    ASSERT_EQ(j["records"].size(), 3u);
    EXPECT_EQ(j["records"][0]["variant"], "paper");
    EXPECT_EQ(j["records"][1]["variant"], "idf");
    EXPECT_EQ(j["records"][2]["variant"], "minv2");
    for (const auto& r : j["records"]) {
      EXPECT_EQ(r["mode"], "scan");
      EXPECT_EQ(r["query"], "scan database lattice noise off");
      EXPECT_EQ(r["queries"], 9);
    }
    // The pictures: model 0's canonical views, one file per view.
    EXPECT_TRUE(fs::exists(dir / "m0_pi_3_v0.png"));
  }
  // The query options that lost are gone (docs/results.md keeps what they measured).
  for (const char* gone : {"tsdf",
                           "tsdf48",
                           "rerender",
                           "median5",
                           "smooth1",
                           "ma2",
                           "sift24",
                           "stop0.1",
                           "tversky0.5",
                           "multicap0",
                           "cons3",
                           "dbomega0.5",
                           "verify20+vdep1",
                           "verify20+vplane"}) {
    EXPECT_EQ(RunTool(base + " --mode scan --variants " + gone, dir, &err), 2) << gone;
    EXPECT_NE(err.find("unknown token"), std::string::npos) << err;
  }
  EXPECT_EQ(RunTool(base + " --mode capset --scan-pictures " + dir.string(), dir, &err), 2);
  EXPECT_EQ(
      RunTool(base + " --mode scan --scan-camera builder-views --scan-pictures " + dir.string(),
              dir,
              &err),
      2);
  EXPECT_NE(err.find("needs frames"), std::string::npos) << err;
  EXPECT_EQ(RunTool(base + " --mode scan --query single-cap", dir, &err), 2);
  EXPECT_EQ(RunTool(base + " --mode scan --scan-camera kinect", dir, &err), 2);
  EXPECT_EQ(RunTool(base + " --mode scan --scan-cameras grid", dir, &err), 2);
  EXPECT_EQ(RunTool(base + " --mode scan --scan-noise kinect", dir, &err), 2);
  EXPECT_NE(err.find("--scan-noise: 'kinect' is not a sensor model"), std::string::npos) << err;
  EXPECT_EQ(RunTool(base + " --mode scan --scan-radius-m 0", dir, &err), 2);
  EXPECT_NE(err.find("--scan-radius-m"), std::string::npos) << err;
}

}  // namespace
}  // namespace capgrasp

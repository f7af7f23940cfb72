// Work-directory builds (release/cluster.h) against a plain build of the same generated inputs
// (8 meshes and one unreadable file, so the plan's ids have a gap the merge must close): K = 2
// and K = 3 shards run one after another in scrambled orders, two ranks under mpirun, and a
// shard killed midway and rerun alone all give the plain build's digest over every table and
// its rows; the launcher environments give the shard; bad plans and steps are refused.
#include "capgrasp/release/cluster.h"

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <fstream>
#include <map>
#include <thread>

#include "builder_process.h"
#include "capgrasp/geometry/mesh.h"
#include "capgrasp/release/digest.h"
#include "capgrasp/store/sqlite.h"
#include "capgrasp/util/error.h"
#include "release_content.h"
#include "test_support.h"

namespace capgrasp {
namespace {

namespace fs = std::filesystem;

using testing::BuildBinary;
using testing::CountRows;

// 4 boxes, 4 cylinders and a file assimp cannot read, which sorts first (plan id 1 rejected).
fs::path WriteInputs(const fs::path& dir) {
  const fs::path in = dir / "meshes";
  fs::create_directories(in);
  for (int k = 0; k < 4; ++k) {
    const double s = 1.0 + 0.1 * k;
    testing::WriteOff(MakeBox({0.08 * s, 0.05, 0.03 * s}),
                      in / ("box" + std::to_string(k) + ".off"));
    testing::WriteOff(MakeCylinder(0.025 * s, 0.1, 24), in / ("can" + std::to_string(k) + ".off"));
  }
  testing::WriteBytes(in / "aaa_broken.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n");
  return in;
}

std::string Options(const fs::path& in) {
  return " --input " + in.string() +
         " --units m --view-size 64 --codebook-method kmeans --codebook-words 16 --scales 1,1.5"
         " --grasp-trials 20 --grasps-per-instance 3 --neighbours 3 --crosstest-neighbours 2";
}

std::string Build(const std::string& args, int want = 0) {
  std::string out;
  const int rc = testing::RunCommand(BuildBinary() + " " + args, &out);
  EXPECT_EQ(rc, want) << args << "\n" << out;
  return out;
}

fs::path PlainBuild(const fs::path& dir, const fs::path& in) {
  const fs::path plain = dir / "plain.db";
  Build(Options(in) + " --jobs 2 --quiet --out " + plain.string());
  return plain;
}

// The steps one after another, the shards of each in `order`.
void RunSteps(const fs::path& work,
              const fs::path& local,
              const std::vector<int>& order,
              const fs::path& out) {
  const int k = static_cast<int>(order.size());
  const std::string common =
      " --work " + work.string() + " --local-dir " + local.string() + " --jobs 2 --quiet";
  auto shards = [&](const char* step) {
    for (int s : order)
      Build("shard --step " + std::string(step) + " --shard " + std::to_string(s) + "/" +
            std::to_string(k) + common);
  };
  shards("models");
  Build("codebook" + common);
  shards("bags");
  shards("pairs");
  Build("merge" + common + " --out " + out.string());
}

void ExpectSameRelease(const fs::path& a, const fs::path& b) {
  const auto da = release::DigestRelease(a), db = release::DigestRelease(b);
  ASSERT_EQ(da.tables.size(), db.tables.size());
  for (std::size_t i = 0; i < da.tables.size(); ++i) {
    EXPECT_EQ(da.tables[i].table, db.tables[i].table);
    EXPECT_EQ(da.tables[i].rows, db.tables[i].rows) << da.tables[i].table;
    EXPECT_EQ(da.tables[i].sha256, db.tables[i].sha256) << da.tables[i].table << " differs";
  }
  EXPECT_EQ(da.sha256, db.sha256);
  // The existing builder tests' dump agrees (another way of reading the same rows).
  EXPECT_TRUE(testing::ReleaseContent(a) == testing::ReleaseContent(b));
  std::string out;
  EXPECT_EQ(testing::RunCommand(BuildBinary() + " verify " + b.string(), &out), 0) << out;
}

TEST(Cluster, PlainAndTwoAndThreeShardsGiveTheSameRelease) {
  const auto dir = testing::ScratchDir("k23");
  const auto in = WriteInputs(dir);
  const auto plain = PlainBuild(dir, in);
  // The release the others must equal: 8 models numbered 1 to 8, 2 instances each, with every
  // stage's rows.
  EXPECT_EQ(CountRows(plain, "SELECT COUNT(*) FROM models WHERE model_id BETWEEN 1 AND 8"), 8);
  EXPECT_EQ(CountRows(plain, "SELECT COUNT(*) FROM rejects"), 1);
  EXPECT_EQ(CountRows(plain, "SELECT COUNT(*) FROM neighbours"), 8 * 3);
  EXPECT_GT(CountRows(plain, "SELECT COUNT(*) FROM crosstests"), 0);
  for (const auto& order : std::vector<std::vector<int>>{{1, 0}, {2, 0, 1}}) {
    const std::string k = std::to_string(order.size());
    const fs::path work = dir / ("work" + k), out = dir / ("k" + k + ".db");
    Build("plan --shards " + k + " --work " + work.string() + Options(in));
    RunSteps(work, dir / "local", order, out);
    ExpectSameRelease(plain, out);
    // Rerunning a finished step changes nothing; the local directory is left empty.
    Build("shard --step models --shard 0/" + k + " --work " + work.string() + " --quiet");
    EXPECT_TRUE(fs::is_empty(dir / "local"));
  }
  // The digest sees content: one epsilon changed in a copy, and its table's digest differs.
  const fs::path changed = dir / "changed.db";
  fs::copy_file(plain, changed);
  {
    store::Database db(changed, store::Database::Mode::kReadWrite);
    db.Exec(
        "UPDATE crosstests SET epsilon = epsilon + 1e-12 WHERE (instance_id, rank, "
        "target_instance_id) = (SELECT instance_id, rank, target_instance_id FROM crosstests "
        "ORDER BY 1, 2, 3 LIMIT 1)");
  }
  const auto a = release::DigestRelease(plain), b = release::DigestRelease(changed);
  EXPECT_NE(a.sha256, b.sha256);
  for (std::size_t i = 0; i < a.tables.size(); ++i)
    EXPECT_EQ(a.tables[i].sha256 == b.tables[i].sha256, a.tables[i].table != "crosstests")
        << a.tables[i].table;
}

TEST(Cluster, TwoRanksUnderMpirunGiveTheSameRelease) {
  std::string mpirun;
  if (testing::RunCommand("command -v mpirun", &mpirun) != 0)
    GTEST_SKIP() << "mpirun not found (Debian's openmpi-bin, installed by make deps)";
  const auto dir = testing::ScratchDir("mpi");
  const auto in = WriteInputs(dir);
  const auto plain = PlainBuild(dir, in);
  const fs::path work = dir / "work", out = dir / "mpi.db";
  Build("plan --shards 2 --work " + work.string() + Options(in));
  // Root needs Open MPI's documented switches; --oversubscribe: more ranks than free cores.
  std::string log;
  const int rc = testing::RunCommand(
      "OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 mpirun -np 2 --oversubscribe " +
          BuildBinary() + " run --work " + work.string() + " --local-dir " +
          (dir / "local").string() + " --jobs 1 --quiet --out " + out.string(),
      &log);
  ASSERT_EQ(rc, 0) << log;
  // Both ranks did their share: one models file per rank.
  EXPECT_TRUE(fs::exists(work / "shards/models.0-of-2.db"));
  EXPECT_TRUE(fs::exists(work / "shards/models.1-of-2.db"));
  ExpectSameRelease(plain, out);
}

using testing::KillWhen;

TEST(Cluster, AKilledShardRerunAloneCompletesTheSameRelease) {
  const auto dir = testing::ScratchDir("kill");
  const auto in = WriteInputs(dir);
  const auto plain = PlainBuild(dir, in);
  const fs::path work = dir / "work", local = dir / "local", out = dir / "k2.db";
  Build("plan --shards 2 --work " + work.string() + Options(in));
  const std::vector<std::string> step = {
      "--work", work.string(), "--local-dir", local.string(), "--jobs", "1", "--quiet"};
  auto with = [&](std::vector<std::string> head) {
    head.insert(head.end(), step.begin(), step.end());
    return head;
  };
  Build("shard --step models --shard 0/2 --work " + work.string() + " --local-dir " +
        local.string() + " --quiet");
  // Shard 1 killed in its grasps stage: its 4 models rendered and with features (one batch),
  // their grasps being planned.
  const auto plan = release::ReadPlan(work);
  const fs::path models_local =
      local / ("capgrasp-" + plan.plan_id.substr(0, 12) + "-models.1-of-2.db");
  const int featured = KillWhen(with({"shard", "--step", "models", "--shard", "1/2"}),
                                models_local,
                                "SELECT COUNT(*) FROM model_stages WHERE stage = 'features'");
  ASSERT_GE(featured, 0) << "the shard finished before it could be killed";
  EXPECT_LT(CountRows(models_local, "SELECT COUNT(*) FROM model_stages WHERE stage = 'grasps'"), 4)
      << "killed too late";
  EXPECT_FALSE(fs::exists(work / "shards/models.1-of-2.db")) << "a killed shard published";
  // The codebook needs every shard's models: refused, naming the missing file.
  const std::string refused = Build("codebook" + std::string(" --work ") + work.string() +
                                        " --local-dir " + local.string() + " --quiet",
                                    1);
  EXPECT_NE(refused.find("models.1-of-2.db is missing"), std::string::npos) << refused;
  // Rerun alone: it resumes its local file (nothing ingested again).
  const std::string resumed = Build("shard --step models --shard 1/2 --work " + work.string() +
                                    " --local-dir " + local.string() + " --jobs 1");
  EXPECT_NE(resumed.find("(0 added this run)"), std::string::npos) << resumed;
  Build("codebook --work " + work.string() + " --local-dir " + local.string() + " --quiet");
  for (const char* k : {"0/2", "1/2"})
    Build("shard --step bags --shard " + std::string(k) + " --work " + work.string() +
          " --local-dir " + local.string() + " --quiet");
  // Shard 0 killed in its pairs step once it has gathered every shard's bags (its local file
  // appears whole), while it prepares and aligns its neighbours; then rerun alone.
  const fs::path pairs_local =
      local / ("capgrasp-" + plan.plan_id.substr(0, 12) + "-pairs.0-of-2.db");
  const int gathered = KillWhen(with({"shard", "--step", "pairs", "--shard", "0/2"}),
                                pairs_local,
                                "SELECT COUNT(*) FROM models");
  ASSERT_GE(gathered, 0) << "the pairs step finished before it could be killed";
  EXPECT_EQ(gathered, 8) << "the gathered file holds every shard's models";
  EXPECT_LT(CountRows(pairs_local, "SELECT COUNT(*) FROM model_stages WHERE stage = 'crosstests'"),
            4)
      << "killed too late";
  ASSERT_FALSE(fs::exists(work / "shards/pairs.0-of-2.db")) << "killed too late";
  Build("shard --step pairs --shard 1/2 --work " + work.string() + " --local-dir " +
        local.string() + " --quiet");
  Build("shard --step pairs --shard 0/2 --work " + work.string() + " --local-dir " +
        local.string() + " --quiet");
  Build("merge --work " + work.string() + " --local-dir " + local.string() + " --quiet --out " +
        out.string());
  ExpectSameRelease(plain, out);
}

TEST(Cluster, LaunchersGiveTheShard) {
  auto env = [](std::map<std::string, std::string> vars) {
    return [vars](const char* name) -> const char* {
      const auto it = vars.find(name);
      return it == vars.end() ? nullptr : it->second.c_str();
    };
  };
  using release::ShardFromEnvironment;
  EXPECT_FALSE(ShardFromEnvironment(env({}), 4));
  auto shard = ShardFromEnvironment(env({{"OMPI_COMM_WORLD_RANK", "3"},
                                         {"OMPI_COMM_WORLD_SIZE", "4"},
                                         {"SLURM_ARRAY_TASK_ID", "1"}}),
                                    4);
  ASSERT_TRUE(shard);
  EXPECT_EQ(shard->shard, (release::ShardSpec{3, 4}));
  EXPECT_EQ(shard->source, "OMPI_COMM_WORLD_RANK");
  // Slurm arrays may start at any index (--array=1-4).
  shard = ShardFromEnvironment(env({{"SLURM_ARRAY_TASK_ID", "4"},
                                    {"SLURM_ARRAY_TASK_MIN", "1"},
                                    {"SLURM_ARRAY_TASK_COUNT", "4"}}),
                               4);
  ASSERT_TRUE(shard);
  EXPECT_EQ(shard->shard, (release::ShardSpec{3, 4}));
  shard = ShardFromEnvironment(env({{"JOB_COMPLETION_INDEX", "2"}}), 3);
  ASSERT_TRUE(shard);
  EXPECT_EQ(shard->shard, (release::ShardSpec{2, 3}));
  shard = ShardFromEnvironment(env({{"AWS_BATCH_JOB_ARRAY_INDEX", "0"}}), 5);
  ASSERT_TRUE(shard);
  EXPECT_EQ(shard->shard, (release::ShardSpec{0, 5}));
  auto message = [&](std::map<std::string, std::string> vars, int count) {
    try {
      ShardFromEnvironment(env(vars), count);
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(message({{"OMPI_COMM_WORLD_RANK", "0"}, {"OMPI_COMM_WORLD_SIZE", "3"}}, 2)
                .find("runs 3 tasks but the plan has 2 shards"),
            std::string::npos);
  EXPECT_NE(message({{"JOB_COMPLETION_INDEX", "5"}}, 5).find("outside the plan's 5 shards"),
            std::string::npos);
  EXPECT_NE(message({{"SLURM_ARRAY_TASK_ID", "x1"}}, 5).find("SLURM_ARRAY_TASK_ID = 'x1'"),
            std::string::npos);
  EXPECT_EQ(release::ParseShardSpec("2/3"), (release::ShardSpec{2, 3}));
  for (const char* bad : {"3/3", "-1/3", "1", "1/0", "a/b", "1/2/3"})
    EXPECT_THROW(release::ParseShardSpec(bad), Error) << bad;
  EXPECT_TRUE((release::ShardSpec{1, 3}).Owns(2));
  EXPECT_TRUE((release::ShardSpec{1, 3}).Owns(5));
  EXPECT_FALSE((release::ShardSpec{1, 3}).Owns(3));
}

TEST(Cluster, PlansAndStepsRefuseWhatWouldMixReleases) {
  const auto dir = testing::ScratchDir("refuse");
  const auto in = WriteInputs(dir);
  const fs::path work = dir / "work";
  const std::string out = Build("plan --shards 2 --work " + work.string() + Options(in));
  EXPECT_NE(out.find("9 models in 2 shards"), std::string::npos) << out;
  // The same plan again is kept; another one in the same directory is refused.
  Build("plan --shards 2 --work " + work.string() + Options(in));
  std::string refused = Build("plan --shards 3 --work " + work.string() + Options(in), 1);
  EXPECT_NE(refused.find("holds another plan"), std::string::npos) << refused;
  refused = Build("plan --shards 2 --out x.db --work " + work.string() + Options(in), 2);
  EXPECT_NE(refused.find("--out is not a plan option"), std::string::npos) << refused;
  // No shard and no launcher: a usage error naming the ways to give one.
  refused = Build("shard --step models --work " + work.string(), 2);
  EXPECT_NE(refused.find("give --shard k/K"), std::string::npos) << refused;
  refused = Build("shard --step models --shard 0/3 --work " + work.string(), 1);
  EXPECT_NE(refused.find("the plan has 2 shards"), std::string::npos) << refused;
  refused = Build("shard --step merge --shard 0/2 --work " + work.string(), 2);
  EXPECT_NE(refused.find("codebook and merge run once"), std::string::npos) << refused;
  refused = Build("shard --step models --shard 0/2 --out x.db --work " + work.string(), 2);
  EXPECT_NE(refused.find("--out is for merge and run"), std::string::npos) << refused;
  // A later step before its inputs: refused naming the missing file.
  refused = Build("shard --step bags --shard 0/2 --work " + work.string(), 1);
  EXPECT_NE(refused.find("models.0-of-2.db is missing"), std::string::npos) << refused;
  // Inputs changed after the plan: the models step refuses.
  testing::WriteOff(MakeBox({0.1, 0.1, 0.1}), in / "cube.off");
  refused = Build("shard --step models --shard 0/2 --work " + work.string() + " --local-dir " +
                      (dir / "local").string(),
                  1);
  EXPECT_NE(refused.find("the inputs changed since the plan (9 models then, 10 now"),
            std::string::npos)
      << refused;
  // An edited plan is refused.
  {
    std::ifstream f(work / "plan.json");
    std::stringstream text;
    text << f.rdbuf();
    std::string s = text.str();
    s.replace(s.find("\"shards\": 2"), 11, "\"shards\": 4");
    std::ofstream(work / "plan.json") << s;
  }
  EXPECT_THROW(
      {
        try {
          release::ReadPlan(work);
        } catch (const Error& e) {
          EXPECT_NE(std::string(e.what()).find("does not match"), std::string::npos) << e.what();
          throw;
        }
      },
      Error);
}

}  // namespace
}  // namespace capgrasp

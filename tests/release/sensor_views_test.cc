// capgrasp-build --db-views: the views' bags from the simulated sensor through the query-cap
// function differ from the clean ones, come out the same from two builds, and OR-ed (both)
// hold exactly the clean and the sensor bags; the option is recorded in the release's
// parameters and the stages before bags do not change.
#include "capgrasp/release/sensor_views.h"

#include <gtest/gtest.h>

#include <map>
#include <string>
#include <vector>

#include "builder_process.h"
#include "capgrasp/store/features_store.h"
#include "capgrasp/store/release_parameters.h"
#include "capgrasp/store/release_store.h"
#include "capgrasp/util/error.h"
#include "test_support.h"

namespace capgrasp {
namespace {

namespace fs = std::filesystem;
using Bags = std::map<std::int64_t, std::vector<store::ViewBag>>;

struct Built {
  Bags bags;
  std::vector<float> codebook;
  std::string parameters;
};

// A box and a can (metres) through ingest ... bags with `views` ("" = the default).
Built BuildWith(const fs::path& in, const std::string& name, const std::string& views) {
  const fs::path db = testing::ScratchDir(name) / "r.db";
  std::string out;
  EXPECT_EQ(testing::RunCommand(testing::BuildBinary() + " --input " + in.string() + " --out " +
                                    db.string() +
                                    " --units m --view-size 96 --codebook-method kmeans"
                                    " --codebook-words 24 --jobs 2 --quiet"
                                    " --stages ingest,render,features,codebook,bags" +
                                    (views.empty() ? "" : " --db-views " + views),
                                &out),
            0)
      << out;
  auto release = store::ReleaseStore::OpenReadOnly(db);
  Built b;
  b.bags = store::LoadAllViewBags(release.db());
  const auto codebook = store::LoadCodebook(release.db());
  EXPECT_TRUE(codebook.has_value());
  if (codebook) b.codebook = codebook->words.data;
  b.parameters = *release.ParametersJson();
  return b;
}

TEST(SensorViews, SensorBagsDifferAreDeterministicAndBothIsTheirUnion) {
  const fs::path in = testing::ScratchDir("dbviews_in");
  testing::WriteOff(MakeBox({0.10, 0.06, 0.04}), in / "box.off");
  testing::WriteOff(MakeCylinder(0.03, 0.10, 24), in / "can.off");
  const Built clean = BuildWith(in, "dbviews_clean", "");
  const Built sensor = BuildWith(in, "dbviews_sensor", "sensor");
  const Built again = BuildWith(in, "dbviews_sensor2", "sensor");
  const Built both = BuildWith(in, "dbviews_both", "both");
  ASSERT_EQ(clean.bags.size(), 2u);
  ASSERT_EQ(sensor.bags.size(), 2u);
  ASSERT_EQ(both.bags.size(), 2u);

  // The codebook is trained on the clean views' features whatever the bags.
  EXPECT_EQ(sensor.codebook, clean.codebook);
  EXPECT_EQ(both.codebook, clean.codebook);
  // Recorded only when not clean (releases from before the option keep their parameters).
  EXPECT_EQ(clean.parameters.find("db_views"), std::string::npos) << clean.parameters;
  EXPECT_NE(sensor.parameters.find("\"db_views\":\"sensor\""), std::string::npos);
  EXPECT_EQ(store::ReleaseParameters::FromJson(both.parameters).db_views, "both");

  int differ = 0, seen = 0, views = 0;
  for (const auto& [id, c] : clean.bags) {
    const auto& s = sensor.bags.at(id);
    const auto& s2 = again.bags.at(id);
    const auto& b = both.bags.at(id);
    ASSERT_EQ(c.size(), 60u);
    ASSERT_EQ(s.size(), 60u);
    ASSERT_EQ(b.size(), 60u);
    for (std::size_t v = 0; v < c.size(); ++v) {
      ASSERT_EQ(s[v].view_index, c[v].view_index);
      EXPECT_EQ(s2[v].bag, s[v].bag) << "model " << id << " view " << v << ": not deterministic";
      Bag either = c[v].bag;
      either |= s[v].bag;
      EXPECT_EQ(b[v].bag, either) << "model " << id << " view " << v;
      differ += !(s[v].bag == c[v].bag);
      seen += !s[v].bag.Empty();
      ++views;
    }
  }
  // The sensor finds words in nearly every view of these solids (a flat face seen square on
  // may give none), and sees them otherwise than the clean render.
  EXPECT_GE(seen, views * 9 / 10);
  EXPECT_GT(differ, views * 3 / 4);
}

TEST(SensorViews, BadValuesAreRefusedNamingTheFlag) {
  EXPECT_EQ(release::ParseDbViews("both", "--db-views"), release::DbViews::kBoth);
  EXPECT_EQ(release::DbViewsName(release::DbViews::kSensor), "sensor");
  try {
    release::ParseDbViews("noisy", "--db-views");
    FAIL() << "accepted";
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::kInvalidInput);
    EXPECT_NE(std::string(e.what()).find("--db-views: 'noisy'"), std::string::npos) << e.what();
  }
  // The same seed for the same view, another for another view or model.
  EXPECT_EQ(release::SensorViewSeed(3, 7), release::SensorViewSeed(3, 7));
  EXPECT_NE(release::SensorViewSeed(3, 7), release::SensorViewSeed(3, 8));
  EXPECT_NE(release::SensorViewSeed(3, 7), release::SensorViewSeed(4, 7));
  std::string out;
  EXPECT_EQ(testing::RunCommand(testing::BuildBinary() + " --out " +
                                    (testing::ScratchDir("dbviews_bad") / "r.db").string() +
                                    " --stages bags --db-views noisy --quiet",
                                &out),
            2)
      << out;
  EXPECT_NE(out.find("--db-views"), std::string::npos) << out;
}

}  // namespace
}  // namespace capgrasp
